//! Checkpoints of unfinished runs (migration 0002): one row per run, replaced
//! after each outer iteration, deleted when the run finishes.

use super::{now_rfc3339, Store, StoreError};
use sqlx::Row as _;
use std::collections::BTreeMap;

/// A stored checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Outer iterations done when it was written.
    pub iteration: i64,
    /// SHA-256 of the executable that wrote it.
    pub binary: String,
    /// The method's serialised state, opaque to the store.
    pub state: Vec<u8>,
}

/// A checkpointed run's progress.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// The iteration of its latest checkpoint.
    pub iteration: i64,
    /// That iteration's metrics.
    pub metrics: Vec<(String, f64)>,
    /// Checkpoints written for the run over all its attempts.
    pub checkpoints_written: i64,
}

impl Store {
    /// Replaces the run's checkpoint, with the metrics of its iteration, and
    /// counts it in the run's `checkpoints_written` (one transaction: the old
    /// one stays until the new one is complete).
    pub fn put_checkpoint(
        &self,
        run_id: &str,
        iteration: u32,
        binary: &str,
        state: &[u8],
        metrics: &[(String, f64)],
    ) -> Result<(), StoreError> {
        let metrics = serde_json::to_string(metrics).unwrap_or_else(|_| "[]".into());
        self.rt
            .block_on(async {
                let mut tx = self.pool.begin().await?;
                sqlx::query("INSERT OR REPLACE INTO checkpoints (run_id, iteration, binary, state, written_at, metrics) VALUES (?, ?, ?, ?, ?, ?)")
                    .bind(run_id)
                    .bind(iteration as i64)
                    .bind(binary)
                    .bind(state)
                    .bind(now_rfc3339())
                    .bind(&metrics)
                    .execute(&mut *tx)
                    .await?;
                sqlx::query("UPDATE runs SET checkpoints_written = checkpoints_written + 1 WHERE run_id = ?")
                    .bind(run_id)
                    .execute(&mut *tx)
                    .await?;
                tx.commit().await
            })
            .map_err(|e| self.sql(e))
    }

    /// Each checkpointed run's latest iteration and that iteration's metrics
    /// (what `status` shows of a running run).
    pub fn progress(&self) -> Result<BTreeMap<String, Progress>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT c.run_id, c.iteration, c.metrics, r.checkpoints_written FROM checkpoints c JOIN runs r USING (run_id)")
                    .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| {
                        let metrics: Option<String> = r.get(2);
                        let progress = Progress {
                            iteration: r.get(1),
                            metrics: metrics
                                .and_then(|m| serde_json::from_str(&m).ok())
                                .unwrap_or_default(),
                            checkpoints_written: r.get(3),
                        };
                        (r.get(0), progress)
                    })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// How many checkpoints each run's attempts wrote in all.
    pub fn checkpoints_written(&self) -> Result<BTreeMap<String, i64>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT run_id, checkpoints_written FROM runs").fetch_all(&self.pool),
            )
            .map(|rows| rows.into_iter().map(|r| (r.get(0), r.get(1))).collect())
            .map_err(|e| self.sql(e))
    }

    /// The checkpoint kept for `run_id`, if any.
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

    /// Removes the checkpoint of `run_id`, if there is one.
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
