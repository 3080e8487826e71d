//! Registering runs and recording their lifecycle: the run lock, running, ended and finished runs.

use super::*;
use crate::methods::RunOutput;
use crate::plan::Plan;
use sqlx::Row;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

impl Store {
    /// Records the experiment and its runs (new runs as `queued`; existing ones untouched).
    pub fn register(
        &self,
        plan: &Plan,
        spec_path: &Path,
        spec_text: &str,
    ) -> Result<(), StoreError> {
        let now = now_rfc3339();
        self.rt.block_on(async {
            let mut tx = self.pool.begin().await?;
            sqlx::query(
                "INSERT INTO experiments (name, spec_path, spec_text, spec_hash, created_at, updated_at) VALUES (?, ?, ?, ?, ?, ?)
                 ON CONFLICT(name) DO UPDATE SET spec_path = excluded.spec_path, spec_text = excluded.spec_text, spec_hash = excluded.spec_hash, updated_at = excluded.updated_at",
            )
            .bind(&plan.experiment)
            .bind(spec_path.display().to_string())
            .bind(spec_text)
            .bind(&plan.spec_hash)
            .bind(&now)
            .bind(&now)
            .execute(&mut *tx)
            .await?;
            // The plan is the experiment's membership now: drop runs no longer in it.
            sqlx::query("DELETE FROM experiment_runs WHERE experiment = ?").bind(&plan.experiment).execute(&mut *tx).await?;
            for (i, r) in plan.runs.iter().enumerate() {
                sqlx::query("INSERT OR IGNORE INTO runs (run_id, config_json, env, method, seed, status) VALUES (?, ?, ?, ?, ?, 'queued')")
                    .bind(&r.id)
                    .bind(r.config.canonical_json())
                    .bind(&r.env)
                    .bind(&r.method)
                    .bind(r.seed as i64)
                    .execute(&mut *tx)
                    .await?;
                sqlx::query("INSERT INTO experiment_runs (experiment, run_id, position) VALUES (?, ?, ?)")
                    .bind(&plan.experiment)
                    .bind(&r.id)
                    .bind(i as i64)
                    .execute(&mut *tx)
                    .await?;
            }
            tx.commit().await
        })
        .map_err(|e| self.sql(e))
    }

    /// The state of every stored run, by run id.
    pub fn run_states(&self) -> Result<BTreeMap<String, RunState>, StoreError> {
        self.rt
            .block_on(async {
                let rows = sqlx::query(
                    "SELECT r.run_id, r.status, r.git_commit, r.error, r.attempts, r.wall_seconds, \
                     c.iteration, c.binary FROM runs r LEFT JOIN checkpoints c ON c.run_id = r.run_id",
                )
                .fetch_all(&self.pool)
                .await?;
                Ok::<_, sqlx::Error>(
                    rows.into_iter()
                        .map(|r| {
                            (
                                r.get::<String, _>(0),
                                RunState {
                                    status: r.get(1),
                                    git_commit: r.get(2),
                                    error: r.get(3),
                                    attempts: r.get(4),
                                    wall_seconds: r.get(5),
                                    checkpoint: r
                                        .get::<Option<i64>, _>(6)
                                        .zip(r.get::<Option<String>, _>(7)),
                                },
                            )
                        })
                        .collect(),
                )
            })
            .map_err(|e| self.sql(e))
    }

    /// Takes the store's run lock, an OS file lock on `<store>.run-lock`. A
    /// second process running the same store would otherwise take the first
    /// one's live runs for abandoned ones ([`Store::recover_abandoned`]). The
    /// OS drops the lock with the process, so a killed run never leaves it held.
    pub fn lock_for_runs(&self) -> Result<RunLock, StoreError> {
        let mut name = self.path.as_os_str().to_owned();
        name.push(".run-lock");
        let lock = PathBuf::from(name);
        let err = |source| StoreError::Lock {
            path: self.path.clone(),
            lock: lock.clone(),
            source,
        };
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock)
            .map_err(err)?;
        match file.try_lock() {
            Ok(()) => Ok(RunLock { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(StoreError::Busy {
                path: self.path.clone(),
                lock,
            }),
            Err(std::fs::TryLockError::Error(e)) => Err(err(e)),
        }
    }

    /// Runs left `running` by a process that died are `interrupted`. Returns how many.
    /// Call it only while holding [`Store::lock_for_runs`].
    pub fn recover_abandoned(&self) -> Result<u64, StoreError> {
        self.rt
            .block_on(sqlx::query("UPDATE runs SET status = 'interrupted', error = 'the process running it stopped' WHERE status = 'running'").execute(&self.pool))
            .map(|r| r.rows_affected())
            .map_err(|e| self.sql(e))
    }

    /// Marks a run `running` with this binary's provenance and counts the attempt.
    pub fn mark_running(&self, run_id: &str, p: &Provenance) -> Result<(), StoreError> {
        self.rt
            .block_on(
                sqlx::query("UPDATE runs SET status = 'running', error = NULL, git_commit = ?, git_dirty = ?, crate_version = ?, host = ?, started_at = ?, finished_at = NULL, attempts = attempts + 1 WHERE run_id = ?")
                    .bind(&p.git_commit)
                    .bind(p.git_dirty as i64)
                    .bind(&p.crate_version)
                    .bind(&p.host)
                    .bind(now_rfc3339())
                    .bind(run_id)
                    .execute(&self.pool),
            )
            .map(|_| ())
            .map_err(|e| self.sql(e))
    }

    /// Marks a run failed or interrupted, with its error. Its old results stay removed.
    pub fn mark_ended(
        &self,
        run_id: &str,
        status: &str,
        error: &str,
        wall_seconds: f64,
    ) -> Result<(), StoreError> {
        self.rt
            .block_on(
                sqlx::query("UPDATE runs SET status = ?, error = ?, finished_at = ?, wall_seconds = ? WHERE run_id = ?")
                    .bind(status)
                    .bind(error)
                    .bind(now_rfc3339())
                    .bind(wall_seconds)
                    .bind(run_id)
                    .execute(&self.pool),
            )
            .map(|_| ())
            .map_err(|e| self.sql(e))
    }

    /// Writes a finished run in one transaction: metrics, evaluations, artifacts
    /// and the `done` status together, or nothing.
    pub fn finish_run(
        &self,
        run_id: &str,
        out: &RunOutput,
        wall_seconds: f64,
    ) -> Result<(), StoreError> {
        let now = now_rfc3339();
        self.rt
            .block_on(async {
                let mut tx = self.pool.begin().await?;
                // A finished run needs no checkpoint: it goes in the same transaction.
                for t in ["metrics", "evaluations", "run_artifacts", "checkpoints"] {
                    sqlx::query(&format!("DELETE FROM {t} WHERE run_id = ?")).bind(run_id).execute(&mut *tx).await?;
                }
                for m in &out.metrics {
                    sqlx::query("INSERT INTO metrics (run_id, iteration, name, value) VALUES (?, ?, ?, ?) ON CONFLICT DO UPDATE SET value = excluded.value")
                        .bind(run_id)
                        .bind(m.iteration as i64)
                        .bind(&m.name)
                        .bind(m.value)
                        .execute(&mut *tx)
                        .await?;
                }
                let mut counter: BTreeMap<(u32, usize), i64> = BTreeMap::new();
                for (it, e) in &out.evaluations {
                    let n = counter.entry((*it, e.agent_type)).or_insert(0);
                    sqlx::query("INSERT INTO evaluations (run_id, iteration, agent_type, episode, agent, reward, feasible_reward, violated, reached, length) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)")
                        .bind(run_id)
                        .bind(*it as i64)
                        .bind(e.agent_type as i64)
                        .bind(*n)
                        .bind(e.agent as i64)
                        .bind(e.reward)
                        .bind(e.feasible_reward)
                        .bind(e.violated as i64)
                        .bind(e.reached as i64)
                        .bind(e.length as i64)
                        .execute(&mut *tx)
                        .await?;
                    *n += 1;
                }
                for a in &out.artifacts {
                    let hash = sha256_hex(&a.bytes);
                    insert_artifact(&mut tx, &hash, &a.kind, &a.bytes, &now).await?;
                    sqlx::query("INSERT INTO run_artifacts (run_id, name, hash) VALUES (?, ?, ?)").bind(run_id).bind(&a.name).bind(&hash).execute(&mut *tx).await?;
                }
                sqlx::query("UPDATE runs SET status = 'done', error = NULL, finished_at = ?, wall_seconds = ? WHERE run_id = ?")
                    .bind(&now)
                    .bind(wall_seconds)
                    .bind(run_id)
                    .execute(&mut *tx)
                    .await?;
                tx.commit().await
            })
            .map_err(|e| self.sql(e))
    }
}
