//! Runs stored under an older run-config schema, given their current ids
//! (see [`crate::plan::rekey`]): in place when a store is opened for writing,
//! and on the way in when `merge` copies them from a source.

use super::{now_rfc3339, Store, StoreError};
use crate::plan::{rekey, Rekeyed};
use sqlx::{Connection as _, Row as _};

/// The tables whose rows name a run.
const RUN_TABLES: [&str; 5] = [
    "metrics",
    "evaluations",
    "run_artifacts",
    "checkpoints",
    "experiment_runs",
];

impl Store {
    /// Gives every run of an older config schema its current id, in one
    /// transaction; returns how many. A run whose config this binary cannot
    /// read back to its id keeps its id, with a warning.
    pub(super) fn rekey_runs(&self) -> Result<usize, StoreError> {
        self.rt
            .block_on(async {
                let rows = sqlx::query(
                    "SELECT run_id, config_json FROM runs WHERE config_json NOT LIKE '{\"schema\":%'",
                )
                .fetch_all(&self.pool)
                .await?;
                let todo: Vec<Rekeyed> = rows
                    .iter()
                    .filter_map(|r| {
                        let id: String = r.get(0);
                        match rekey(&id, r.get(1)) {
                            Ok(k) => k,
                            Err(e) => {
                                tracing::warn!("run {id} keeps its id: {e}");
                                None
                            }
                        }
                    })
                    .collect();
                if todo.is_empty() {
                    return Ok(0);
                }
                let mut conn = self.pool.acquire().await?;
                let mut tx = conn.begin().await?;
                sqlx::query("PRAGMA defer_foreign_keys = ON")
                    .execute(&mut *tx)
                    .await?;
                for k in &todo {
                    rekey_in(&mut tx, k).await?;
                }
                tx.commit().await?;
                tracing::info!(
                    "{}: {} run(s) of an older config schema given their current ids (the old ones are in run_rekeys)",
                    self.path.display(),
                    todo.len()
                );
                Ok::<_, sqlx::Error>(todo.len())
            })
            .map_err(|e| self.sql(e))
    }
}

/// Moves one run from its old id to its current one. If the store already
/// holds the current id, the finished one of the two is kept (the current
/// one when both are).
async fn rekey_in(tx: &mut sqlx::SqliteConnection, k: &Rekeyed) -> Result<(), sqlx::Error> {
    let status = |id: &str| {
        sqlx::query_scalar::<_, String>("SELECT status FROM runs WHERE run_id = ?")
            .bind(id.to_string())
    };
    let current: Option<String> = status(&k.id).fetch_optional(&mut *tx).await?;
    let old: String = status(&k.old_id).fetch_one(&mut *tx).await?;
    let keep_current = match current.as_deref() {
        None => false,
        Some("done") => true,
        Some(_) => old != "done",
    };
    let (gone, kept) = if keep_current {
        (&k.old_id, None)
    } else {
        (&k.id, Some(&k.old_id))
    };
    if current.is_some() {
        sqlx::query("INSERT OR IGNORE INTO experiment_runs (experiment, run_id, position) SELECT experiment, ?2, position FROM experiment_runs WHERE run_id = ?1")
            .bind(gone)
            .bind(if keep_current { &k.id } else { &k.old_id })
            .execute(&mut *tx)
            .await?;
        for t in RUN_TABLES {
            sqlx::query(&format!("DELETE FROM {t} WHERE run_id = ?"))
                .bind(gone)
                .execute(&mut *tx)
                .await?;
        }
        sqlx::query("DELETE FROM runs WHERE run_id = ?")
            .bind(gone)
            .execute(&mut *tx)
            .await?;
    }
    if let Some(old) = kept {
        sqlx::query("UPDATE runs SET run_id = ?2, config_json = ?3 WHERE run_id = ?1")
            .bind(old)
            .bind(&k.id)
            .bind(&k.config_json)
            .execute(&mut *tx)
            .await?;
        for t in RUN_TABLES {
            sqlx::query(&format!("UPDATE {t} SET run_id = ?2 WHERE run_id = ?1"))
                .bind(old)
                .bind(&k.id)
                .execute(&mut *tx)
                .await?;
        }
    }
    copy_expert_keys(tx, k).await?;
    sqlx::query("INSERT OR REPLACE INTO run_rekeys (old_id, run_id, schema, rekeyed_at) VALUES (?, ?, ?, ?)")
        .bind(&k.old_id)
        .bind(&k.id)
        .bind(crate::plan::CONFIG_SCHEMA as i64)
        .bind(now_rfc3339())
        .execute(&mut *tx)
        .await?;
    Ok(())
}

/// The run's expert dataset and quality rows, also under their current keys
/// (the old keys stay, for a binary of the old schema).
pub(super) async fn copy_expert_keys(
    tx: &mut sqlx::SqliteConnection,
    k: &Rekeyed,
) -> Result<(), sqlx::Error> {
    let (old, new) = &k.experts;
    if old == new {
        return Ok(());
    }
    for suffix in ["", "/quality"] {
        sqlx::query("INSERT OR IGNORE INTO artifact_keys (key, hash, config_json, created_at) SELECT ?2, hash, config_json, created_at FROM artifact_keys WHERE key = ?1")
            .bind(format!("{old}{suffix}"))
            .bind(format!("{new}{suffix}"))
            .execute(&mut *tx)
            .await?;
    }
    Ok(())
}
