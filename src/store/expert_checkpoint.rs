//! Checkpoints of expert training in progress (migration 0005): per dataset
//! key and agent type, one row replaced after each selection round and
//! deleted once the dataset is stored.

use super::{now_rfc3339, Store, StoreError};
use sqlx::Row as _;
use std::collections::BTreeMap;

impl Store {
    /// Replaces the training checkpoint of agent type `agent_type` of the dataset `key`.
    pub fn put_expert_checkpoint(
        &self,
        key: &str,
        agent_type: usize,
        round: usize,
        binary: &str,
        state: &[u8],
    ) -> Result<(), StoreError> {
        self.rt
            .block_on(
                sqlx::query("INSERT OR REPLACE INTO expert_checkpoints (key, agent_type, round, binary, state, written_at) VALUES (?, ?, ?, ?, ?, ?)")
                    .bind(key)
                    .bind(agent_type as i64)
                    .bind(round as i64)
                    .bind(binary)
                    .bind(state)
                    .bind(now_rfc3339())
                    .execute(&self.pool),
            )
            .map(|_| ())
            .map_err(|e| self.sql(e))
    }

    /// The training checkpoints of the dataset `key` that `binary` wrote,
    /// by agent type, with the round each was written after.
    pub fn expert_checkpoints(
        &self,
        key: &str,
        binary: &str,
    ) -> Result<BTreeMap<usize, (usize, Vec<u8>)>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT agent_type, round, state FROM expert_checkpoints WHERE key = ? AND binary = ?")
                    .bind(key)
                    .bind(binary)
                    .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.iter()
                    .map(|r| {
                        let (k, round): (i64, i64) = (r.get(0), r.get(1));
                        (k as usize, (round as usize, r.get(2)))
                    })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Every expert training in progress: (dataset key, agent type, round of
    /// its latest checkpoint), whichever binary wrote it.
    pub fn expert_training_rounds(&self) -> Result<Vec<(String, usize, usize)>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT key, agent_type, round FROM expert_checkpoints ORDER BY key, agent_type")
                    .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.iter()
                    .map(|r| (r.get(0), r.get::<i64, _>(1) as usize, r.get::<i64, _>(2) as usize))
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Forgets the training checkpoints of the dataset `key`.
    pub fn delete_expert_checkpoints(&self, key: &str) -> Result<(), StoreError> {
        self.rt
            .block_on(
                sqlx::query("DELETE FROM expert_checkpoints WHERE key = ?")
                    .bind(key)
                    .execute(&self.pool),
            )
            .map(|_| ())
            .map_err(|e| self.sql(e))
    }
}
