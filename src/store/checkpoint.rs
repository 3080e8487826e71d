//! Checkpoints of unfinished runs (migration 0002): one row per run, replaced
//! after each outer iteration, deleted when the run finishes.

use super::{now_rfc3339, Store, StoreError};
use sqlx::Row as _;

/// A stored checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    pub iteration: i64,
    /// SHA-256 of the executable that wrote it.
    pub binary: String,
    pub state: Vec<u8>,
}

impl Store {
    /// Replaces the run's checkpoint (one transaction: the old one stays
    /// until the new one is complete).
    pub fn put_checkpoint(
        &self,
        run_id: &str,
        iteration: u32,
        binary: &str,
        state: &[u8],
    ) -> Result<(), StoreError> {
        self.rt
            .block_on(
                sqlx::query("INSERT OR REPLACE INTO checkpoints (run_id, iteration, binary, state, written_at) VALUES (?, ?, ?, ?, ?)")
                    .bind(run_id)
                    .bind(iteration as i64)
                    .bind(binary)
                    .bind(state)
                    .bind(now_rfc3339())
                    .execute(&self.pool),
            )
            .map(|_| ())
            .map_err(|e| self.sql(e))
    }

    pub fn checkpoint(&self, run_id: &str) -> Result<Option<Checkpoint>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT iteration, binary, state FROM checkpoints WHERE run_id = ?")
                    .bind(run_id)
                    .fetch_optional(&self.pool),
            )
            .map(|r| {
                r.map(|r| Checkpoint {
                    iteration: r.get(0),
                    binary: r.get(1),
                    state: r.get(2),
                })
            })
            .map_err(|e| self.sql(e))
    }

    pub fn delete_checkpoint(&self, run_id: &str) -> Result<(), StoreError> {
        self.rt
            .block_on(
                sqlx::query("DELETE FROM checkpoints WHERE run_id = ?")
                    .bind(run_id)
                    .execute(&self.pool),
            )
            .map(|_| ())
            .map_err(|e| self.sql(e))
    }
}
