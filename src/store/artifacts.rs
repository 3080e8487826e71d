//! Content-addressed artifacts: keyed and per-run blobs.

use super::*;
use sqlx::Row;

impl Store {
    /// The artifact stored under `key`, if any.
    pub fn keyed_artifact(&self, key: &str) -> Result<Option<Vec<u8>>, StoreError> {
        self.rt
            .block_on(sqlx::query("SELECT a.data FROM artifact_keys k JOIN artifacts a USING (hash) WHERE k.key = ?").bind(key).fetch_optional(&self.pool))
            .map(|r| r.map(|r| r.get(0)))
            .map_err(|e| self.sql(e))
    }

    /// Stores `bytes` content-addressed and points `key` at it (first writer wins).
    pub fn put_keyed_artifact(
        &self,
        key: &str,
        kind: &str,
        bytes: &[u8],
        config_json: &str,
    ) -> Result<String, StoreError> {
        let hash = sha256_hex(bytes);
        let now = now_rfc3339();
        self.rt
            .block_on(async {
                let mut tx = self.pool.begin().await?;
                insert_artifact(&mut tx, &hash, kind, bytes, &now).await?;
                sqlx::query("INSERT OR IGNORE INTO artifact_keys (key, hash, config_json, created_at) VALUES (?, ?, ?, ?)").bind(key).bind(&hash).bind(config_json).bind(&now).execute(&mut *tx).await?;
                tx.commit().await
            })
            .map_err(|e| self.sql(e))?;
        Ok(hash)
    }

    /// The bytes of run `run_id`'s artifact `name`, if it has one.
    pub fn run_artifact(&self, run_id: &str, name: &str) -> Result<Option<Vec<u8>>, StoreError> {
        self.rt
            .block_on(sqlx::query("SELECT a.data FROM run_artifacts r JOIN artifacts a USING (hash) WHERE r.run_id = ? AND r.name = ?").bind(run_id).bind(name).fetch_optional(&self.pool))
            .map(|r| r.map(|r| r.get(0)))
            .map_err(|e| self.sql(e))
    }
}

pub(super) async fn insert_artifact(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    hash: &str,
    kind: &str,
    bytes: &[u8],
    now: &str,
) -> Result<(), sqlx::Error> {
    sqlx::query("INSERT OR IGNORE INTO artifacts (hash, kind, format, size, data, created_at) VALUES (?, ?, 'json', ?, ?, ?)")
        .bind(hash)
        .bind(kind)
        .bind(bytes.len() as i64)
        .bind(bytes)
        .bind(now)
        .execute(&mut **tx)
        .await
        .map(|_| ())
}
