//! The store: SQLite through sqlx (bundled SQLite), schema in `migrations/`
//! applied at open, WAL mode. The only module that knows SQL.
//!
//! sqlx is async; the store owns a current-thread tokio runtime and exposes a
//! blocking API, so compute stays in rayon outside any runtime. One writer: the
//! executor's main thread.

mod checkpoint;
mod merge;
mod schema;

pub use checkpoint::{Checkpoint, Progress};
pub use merge::{MergeSummary, SourceRun};
pub use schema::binary_version as schema_version;

use crate::methods::RunOutput;
use crate::plan::Plan;
use sha2::{Digest, Sha256};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, SqlitePool};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path} is not an SQLite database (expected a store made by mmicrl-bench, or a path where a new one can be created)")]
    NotSqlite { path: PathBuf },
    #[error("cannot create the store's folder {path}: {source}")]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("store {path}: {source}")]
    Sql { path: PathBuf, source: sqlx::Error },
    #[error("cannot start the store's runtime: {0}")]
    Runtime(std::io::Error),
    #[error("store {path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("store {path} is in use by another `mmicrl-bench run` or `merge` (it holds {lock}); one process writes a store's runs at a time: wait for it, or give this sweep its own --db")]
    Busy { path: PathBuf, lock: PathBuf },
    #[error("store {path} has schema version {store}, written by a newer mmicrl-bench; this binary knows versions up to {binary} (use the newer build for this store)")]
    NewerSchema {
        path: PathBuf,
        store: i64,
        binary: i64,
    },
    #[error("store {path} has schema version {store}, older than this binary's version {binary}, and a reading command never migrates: a command that writes to it (`run`, `experts`, or `merge` into it) migrates it in place after a backup copy ({path}.bak-{store})")]
    OlderSchema {
        path: PathBuf,
        store: i64,
        binary: i64,
    },
    #[error(
        "store {path}: cannot write the backup copy {backup} before migrating its schema: {source}"
    )]
    Backup {
        path: PathBuf,
        backup: PathBuf,
        source: sqlx::Error,
    },
    #[error("no store at {path} (expected the file of an existing store)")]
    Missing { path: PathBuf },
    #[error("cannot lock the store {path} ({lock}): {source}")]
    Lock {
        path: PathBuf,
        lock: PathBuf,
        source: std::io::Error,
    },
}

/// Held while a process runs a store's runs (see [`Store::lock_for_runs`]);
/// dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
}

/// Where a stored run stands.
#[derive(Debug, Clone, PartialEq)]
pub struct RunState {
    pub status: String,
    pub git_commit: Option<String>,
    pub error: Option<String>,
    pub attempts: i64,
    pub wall_seconds: Option<f64>,
    /// The run's last checkpoint, if one is kept: (iteration, binary).
    pub checkpoint: Option<(i64, String)>,
}

/// Provenance recorded when a run starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    pub git_commit: String,
    pub git_dirty: bool,
    pub crate_version: String,
    pub host: String,
}

impl Provenance {
    /// This binary's provenance (commit captured at build time by build.rs).
    pub fn current() -> Provenance {
        Provenance {
            git_commit: env!("MMICRL_GIT_COMMIT").to_string(),
            git_dirty: env!("MMICRL_GIT_DIRTY") == "1",
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            host: hostname(),
        }
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// UTC time as RFC 3339 (no dependency for one format).
pub fn now_rfc3339() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        d.subsec_millis()
    )
}

pub fn sha256_hex(b: &[u8]) -> String {
    hex::encode(Sha256::digest(b))
}

/// A run of an experiment as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRun {
    pub run_id: String,
    pub env: String,
    pub method: String,
    pub seed: i64,
    pub status: String,
    pub position: i64,
    pub config_json: String,
}

/// One row of the `run_eval` view.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEvalRow {
    pub run_id: String,
    pub env: String,
    pub method: String,
    pub seed: i64,
    pub agent_type: i64,
    pub episodes: i64,
    pub feasible_reward: f64,
    pub violation_rate: f64,
    pub reach_rate: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MetricRow {
    pub run_id: String,
    pub env: String,
    pub method: String,
    pub seed: i64,
    pub iteration: i64,
    pub name: String,
    pub value: f64,
}

pub struct Store {
    rt: tokio::runtime::Runtime,
    pool: SqlitePool,
    path: PathBuf,
    /// Opened with [`Store::open_read_only`]: nothing may be written.
    read_only: ReadOnly,
}

/// How a store was opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ReadOnly {
    No,
    /// `mode=ro`: SQLite reads the write-ahead log but never writes the file.
    Yes,
    /// `immutable=1`: for a store whose folder cannot even hold SQLite's
    /// shared-memory file; the log is not read, so a store in such a folder
    /// must have been closed (its log folded in, as `merge` and `run` leave it).
    Immutable,
}

impl Store {
    /// Opens (creating if needed) the store at `path` and applies the migrations.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| StoreError::Folder {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(StoreError::Runtime)?;
        let p = path.to_path_buf();
        let sql = |source| StoreError::Sql {
            path: p.clone(),
            source,
        };
        let opts = SqliteConnectOptions::from_str("sqlite://")
            .map_err(sql)?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(std::time::Duration::from_secs(30));
        // SQLite gives the migrator no lock of its own, so two processes
        // creating one store would both apply migration 1; a file lock makes
        // them take turns (the second then finds everything applied). The
        // connection is made under it too: switching a new file to WAL takes
        // a lock that SQLite may refuse at once (SQLITE_BUSY, no busy wait)
        // while another connection is creating the same file.
        let mut name = path.as_os_str().to_owned();
        name.push(".migrate-lock");
        let lock = PathBuf::from(name);
        let lock_err = |source| StoreError::Lock {
            path: p.clone(),
            lock: lock.clone(),
            source,
        };
        let guard = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock)
            .map_err(lock_err)?;
        guard.lock().map_err(lock_err)?;
        let pool = rt
            .block_on(
                SqlitePoolOptions::new()
                    .max_connections(1)
                    .connect_with(opts),
            )
            .map_err(|e| classify(path, e))?;
        rt.block_on(schema::migrate(&pool, path))?;
        drop(guard);
        Ok(Store {
            rt,
            pool,
            path: p,
            read_only: ReadOnly::No,
        })
    }

    /// Opens an existing store for reading only (`plan`, `report`, and the
    /// sources of `merge` and `experts --from`): no file is created beside it,
    /// no migration is applied, its write-ahead log is never written, and it
    /// works in a folder this process cannot write. A store at another schema
    /// version is refused, naming both versions.
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        Store::open_reading(path, false, false)
    }

    /// As [`Store::open_read_only`], for a store that is only a source of
    /// runs or experts (`merge`, `experts --from`): one of an older schema
    /// version is read as it is, since what a source gives is in every
    /// version (the committed sweep stores stay mergeable).
    pub fn open_source(path: &Path) -> Result<Store, StoreError> {
        Store::open_reading(path, false, true)
    }

    /// As [`Store::open_source`], and `immutable` from the start: no lock,
    /// no `-wal` or `-shm` file made or read. Only for a store nobody writes
    /// (a committed one): an immutable read of a store being written can tear.
    pub fn open_snapshot(path: &Path) -> Result<Store, StoreError> {
        Store::open_reading(path, true, true)
    }

    fn open_reading(path: &Path, immutable: bool, older_ok: bool) -> Result<Store, StoreError> {
        if !path.is_file() {
            return Err(StoreError::Missing {
                path: path.to_path_buf(),
            });
        }
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(StoreError::Runtime)?;
        let connect = |mode: ReadOnly| {
            let opts = SqliteConnectOptions::new()
                .filename(path)
                .read_only(true)
                .immutable(mode == ReadOnly::Immutable)
                .create_if_missing(false)
                .foreign_keys(true)
                .busy_timeout(std::time::Duration::from_secs(30));
            rt.block_on(async {
                let pool = SqlitePoolOptions::new()
                    .max_connections(1)
                    .connect_with(opts)
                    .await?;
                let applied = schema::applied(&pool).await?;
                Ok::<_, sqlx::Error>((pool, applied))
            })
        };
        // SQLite needs the store's `-shm` file to read a WAL-mode store; in
        // a folder where it cannot be created, read the file as immutable.
        let first = if immutable {
            ReadOnly::Immutable
        } else {
            ReadOnly::Yes
        };
        let (pool, applied, mode) = match connect(first) {
            Ok((pool, a)) => (pool, a, first),
            Err(e) if is_cant_open(&e) => {
                let (pool, a) = connect(ReadOnly::Immutable).map_err(|e| classify(path, e))?;
                (pool, a, ReadOnly::Immutable)
            }
            Err(e) => return Err(classify(path, e)),
        };
        if older_ok {
            schema::check_readable(path, &applied)?;
        } else {
            schema::check_current(path, &applied)?;
        }
        Ok(Store {
            rt,
            pool,
            path: path.to_path_buf(),
            read_only: mode,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn sql(&self, source: sqlx::Error) -> StoreError {
        classify(&self.path, source)
    }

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

    pub fn run_artifact(&self, run_id: &str, name: &str) -> Result<Option<Vec<u8>>, StoreError> {
        self.rt
            .block_on(sqlx::query("SELECT a.data FROM run_artifacts r JOIN artifacts a USING (hash) WHERE r.run_id = ? AND r.name = ?").bind(run_id).bind(name).fetch_optional(&self.pool))
            .map(|r| r.map(|r| r.get(0)))
            .map_err(|e| self.sql(e))
    }

    pub fn experiment_runs(&self, experiment: &str) -> Result<Vec<StoredRun>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT r.run_id, r.env, r.method, r.seed, r.status, x.position, r.config_json FROM experiment_runs x JOIN runs r USING (run_id) WHERE x.experiment = ? ORDER BY x.position")
                    .bind(experiment)
                    .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| StoredRun { run_id: r.get(0), env: r.get(1), method: r.get(2), seed: r.get(3), status: r.get(4), position: r.get(5), config_json: r.get(6) })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Per run and type, the means of its last evaluation (the `run_eval` view).
    pub fn final_evals(&self, experiment: &str) -> Result<Vec<RunEvalRow>, StoreError> {
        self.rt
            .block_on(
                sqlx::query(
                    "SELECT v.run_id, v.env, v.method, v.seed, v.agent_type, v.episodes, v.feasible_reward, v.violation_rate, v.reach_rate
                     FROM run_eval v JOIN experiment_runs x USING (run_id)
                     WHERE x.experiment = ? AND v.iteration = (SELECT MAX(iteration) FROM evaluations e WHERE e.run_id = v.run_id)
                     ORDER BY x.position, v.agent_type",
                )
                .bind(experiment)
                .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| RunEvalRow {
                        run_id: r.get(0),
                        env: r.get(1),
                        method: r.get(2),
                        seed: r.get(3),
                        agent_type: r.get(4),
                        episodes: r.get(5),
                        feasible_reward: r.get(6),
                        violation_rate: r.get(7),
                        reach_rate: r.get(8),
                    })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Metrics of an experiment's done runs whose name starts with `prefix`.
    pub fn metrics(&self, experiment: &str, prefix: &str) -> Result<Vec<MetricRow>, StoreError> {
        self.rt
            .block_on(
                sqlx::query(
                    "SELECT m.run_id, r.env, r.method, r.seed, m.iteration, m.name, m.value
                     FROM metrics m JOIN runs r USING (run_id) JOIN experiment_runs x USING (run_id)
                     WHERE x.experiment = ? AND r.status = 'done' AND substr(m.name, 1, length(?)) = ?
                     ORDER BY x.position, m.name, m.iteration",
                )
                .bind(experiment)
                .bind(prefix)
                .bind(prefix)
                .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| MetricRow { run_id: r.get(0), env: r.get(1), method: r.get(2), seed: r.get(3), iteration: r.get(4), name: r.get(5), value: r.get::<Option<f64>, _>(6).unwrap_or(f64::NAN) })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// All metrics of one run, in (iteration, name) order: for determinism checks.
    pub fn run_metrics(&self, run_id: &str) -> Result<Vec<(i64, String, f64)>, StoreError> {
        self.rt
            .block_on(sqlx::query("SELECT iteration, name, value FROM metrics WHERE run_id = ? ORDER BY iteration, name").bind(run_id).fetch_all(&self.pool))
            .map(|rows| rows.into_iter().map(|r| (r.get(0), r.get(1), r.get::<Option<f64>, _>(2).unwrap_or(f64::NAN))).collect())
            .map_err(|e| self.sql(e))
    }
}

async fn insert_artifact(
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

/// SQLITE_CANTOPEN (14) or SQLITE_READONLY (8): what a read-only folder gives.
fn is_cant_open(e: &sqlx::Error) -> bool {
    match e {
        sqlx::Error::Database(db) => {
            let code = db.code();
            let primary = code
                .as_deref()
                .and_then(|c| c.parse::<i64>().ok())
                .map(|c| c & 0xff);
            matches!(primary, Some(14) | Some(8))
        }
        _ => false,
    }
}

/// SQLite's "file is not a database" (code 26) gets its own clear message.
fn classify(path: &Path, e: sqlx::Error) -> StoreError {
    if let sqlx::Error::Database(db) = &e {
        if db.code().as_deref() == Some("26") || db.message().contains("file is not a database") {
            return StoreError::NotSqlite {
                path: path.to_path_buf(),
            };
        }
    }
    StoreError::Sql {
        path: path.to_path_buf(),
        source: e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_an_sqlite_file_gets_a_clear_error() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("notes.db");
        std::fs::write(&p, "these are my notes, not a database\n".repeat(200)).unwrap();
        let e = Store::open(&p)
            .err()
            .expect("opening a text file must fail");
        assert!(matches!(e, StoreError::NotSqlite { .. }), "{e}");
        assert!(e.to_string().contains("is not an SQLite database"), "{e}");
        // The user's file is untouched.
        assert!(std::fs::read_to_string(&p)
            .unwrap()
            .starts_with("these are my notes"));
    }

    /// A migrator of only the first `n` of this binary's migrations: what an
    /// older build applied.
    fn older_migrator(n: usize) -> sqlx::migrate::Migrator {
        sqlx::migrate::Migrator {
            migrations: std::borrow::Cow::Owned(schema::MIGRATOR.iter().take(n).cloned().collect()),
            ..sqlx::migrate::Migrator::DEFAULT
        }
    }

    /// A store at schema version 1 with one experiment row, as an older build left it.
    fn version_1_store(p: &Path) {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let opts = SqliteConnectOptions::new()
                .filename(p)
                .create_if_missing(true)
                .journal_mode(SqliteJournalMode::Wal);
            let pool = SqlitePoolOptions::new()
                .max_connections(1)
                .connect_with(opts)
                .await
                .unwrap();
            older_migrator(1).run(&pool).await.unwrap();
            sqlx::query(
                "INSERT INTO experiments VALUES ('old', 's.yaml', 'name: old', 'h', 't', 't')",
            )
            .execute(&pool)
            .await
            .unwrap();
            sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
                .execute(&pool)
                .await
                .unwrap();
            pool.close().await;
        });
    }

    fn version_of(s: &Store) -> i64 {
        s.rt.block_on(schema::applied(&s.pool)).unwrap().version()
    }

    fn has_table(s: &Store, t: &str) -> bool {
        s.rt.block_on(
            sqlx::query_scalar::<_, i64>(
                "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = ?",
            )
            .bind(t)
            .fetch_one(&s.pool),
        )
        .unwrap()
            == 1
    }

    #[test]
    fn a_committed_store_of_an_older_version_is_a_source_but_not_a_store_to_read_as_current() {
        // The committed sweep stores predate the newest migration: `merge` and
        // `experts --from` must still read them, `plan` and `report` refuse.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("results/sweeps/mujoco/seed123.db");
        let before = std::fs::read(&path).unwrap();
        let src = Store::open_source(&path).unwrap();
        assert_eq!(src.experiment_runs("mujoco").unwrap().len(), 24);
        drop(src);
        assert!(matches!(
            Store::open_read_only(&path),
            Err(StoreError::OlderSchema { .. })
        ));
        assert_eq!(
            std::fs::read(&path).unwrap(),
            before,
            "a read changed the store"
        );
    }

    #[test]
    fn a_store_of_a_newer_binary_is_refused_naming_both_versions() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("new.db");
        let s = Store::open(&p).unwrap();
        // What a build with a third migration would have recorded.
        s.rt.block_on(
            sqlx::query("INSERT INTO _sqlx_migrations (version, description, success, checksum, execution_time) VALUES (99, 'future', TRUE, x'00', 0)")
                .execute(&s.pool),
        )
        .unwrap();
        s.close().unwrap();
        let ours = schema::binary_version();
        for e in [
            Store::open(&p)
                .err()
                .expect("a newer store must be refused"),
            Store::open_read_only(&p).err().expect("also read-only"),
        ] {
            assert!(
                matches!(e, StoreError::NewerSchema { store: 99, .. }),
                "{e}"
            );
            let m = e.to_string();
            assert!(
                m.contains("schema version 99") && m.contains(&format!("versions up to {ours}")),
                "{m}"
            );
        }
    }

    #[test]
    fn an_older_store_is_backed_up_then_migrated_in_place() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("old.db");
        version_1_store(&p);
        // Reading commands do not migrate: they name both versions.
        let e = Store::open_read_only(&p)
            .err()
            .expect("read-only open of an old store");
        assert!(matches!(e, StoreError::OlderSchema { store: 1, .. }), "{e}");
        assert!(!d.path().join("old.db.bak-1").exists());
        let s = Store::open(&p).unwrap();
        assert_eq!(version_of(&s), schema::binary_version());
        assert!(has_table(&s, "checkpoints"));
        let names: Vec<String> =
            s.rt.block_on(sqlx::query_scalar("SELECT name FROM experiments").fetch_all(&s.pool))
                .unwrap();
        assert_eq!(names, vec!["old".to_string()]);
        // The backup is the store as it was: version 1, its data, no checkpoints.
        let b = d.path().join("old.db.bak-1");
        assert!(b.is_file());
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let (v, tables): (i64, Vec<String>) = rt.block_on(async {
            let pool = SqlitePoolOptions::new()
                .connect_with(SqliteConnectOptions::new().filename(&b).read_only(true))
                .await
                .unwrap();
            let v = schema::applied(&pool).await.unwrap().version();
            let t = sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'")
                .fetch_all(&pool)
                .await
                .unwrap();
            (v, t)
        });
        assert_eq!(v, 1);
        assert!(
            tables.contains(&"experiments".to_string())
                && !tables.contains(&"checkpoints".to_string())
        );
        // Opening again neither migrates nor backs up again.
        drop(s);
        let _ = Store::open(&p).unwrap();
        assert!(!d.path().join("old.db.bak-1.1").exists());
    }

    #[test]
    fn a_migration_that_fails_leaves_the_store_at_its_version() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("half.db");
        version_1_store(&p);
        // This binary's migration 2, then a broken 3: all of it or nothing.
        let mut ms: Vec<sqlx::migrate::Migration> = schema::MIGRATOR.iter().cloned().collect();
        ms.push(sqlx::migrate::Migration::new(
            3,
            "broken".into(),
            sqlx::migrate::MigrationType::Simple,
            "CREATE TABLE later (x INTEGER); INSERT INTO no_such_table VALUES (1);".into(),
            false,
        ));
        let m = sqlx::migrate::Migrator {
            migrations: std::borrow::Cow::Owned(ms),
            ..sqlx::migrate::Migrator::DEFAULT
        };
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let pool = rt
            .block_on(
                SqlitePoolOptions::new()
                    .max_connections(1)
                    .connect_with(SqliteConnectOptions::new().filename(&p)),
            )
            .unwrap();
        let e = rt.block_on(schema::migrate_with(&pool, &p, &m));
        assert!(e.is_err());
        let a = rt.block_on(schema::applied(&pool)).unwrap();
        assert_eq!(a.version(), 1, "{a:?}");
        let t: Vec<String> = rt
            .block_on(
                sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'")
                    .fetch_all(&pool),
            )
            .unwrap();
        assert!(
            !t.contains(&"checkpoints".to_string()) && !t.contains(&"later".to_string()),
            "{t:?}"
        );
    }

    #[test]
    fn processes_opening_a_new_store_at_once_all_succeed() {
        // Two processes creating one store at once (a `run` and a `status`, or
        // a test polling the store its child is creating) used to race on the
        // migrations: both saw none applied, and the second failed on
        // "table already exists". Threads open separate connections, as
        // processes do.
        for round in 0..8 {
            let d = tempfile::tempdir().unwrap();
            let p = d.path().join(format!("race{round}.db"));
            let opened: Vec<_> = (0..4)
                .map(|_| {
                    let p = p.clone();
                    std::thread::spawn(move || Store::open(&p).map(|_| ()))
                })
                .collect();
            for h in opened {
                let r = h.join().unwrap();
                assert!(r.is_ok(), "round {round}: {}", r.unwrap_err());
            }
            // Exactly one of them applied the migrations.
            let migrated = schema::MIGRATED
                .lock()
                .unwrap()
                .iter()
                .filter(|m| **m == p)
                .count();
            assert_eq!(migrated, 1, "round {round}");
            let s = Store::open(&p).unwrap();
            assert_eq!(version_of(&s), schema::binary_version());
        }
    }

    #[test]
    fn a_second_runner_of_a_store_is_refused_until_the_first_lets_go() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.db");
        let a = Store::open(&p).unwrap();
        let b = Store::open(&p).unwrap();
        let held = a.lock_for_runs().unwrap();
        let e = b.lock_for_runs().unwrap_err();
        assert!(matches!(e, StoreError::Busy { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("in use by another `mmicrl-bench run`")
                && e.to_string().contains("x.db.run-lock"),
            "{e}"
        );
        drop(held);
        assert!(b.lock_for_runs().is_ok());
    }

    #[test]
    fn keyed_artifacts_are_content_addressed() {
        let d = tempfile::tempdir().unwrap();
        let s = Store::open(&d.path().join("sub/x.db")).unwrap();
        assert_eq!(s.keyed_artifact("k").unwrap(), None);
        let h = s.put_keyed_artifact("k", "experts", b"abc", "{}").unwrap();
        assert_eq!(h, sha256_hex(b"abc"));
        assert_eq!(s.keyed_artifact("k").unwrap().as_deref(), Some(&b"abc"[..]));
        // Reopening applies no migration twice.
        drop(s);
        let s = Store::open(&d.path().join("sub/x.db")).unwrap();
        assert_eq!(s.keyed_artifact("k").unwrap().as_deref(), Some(&b"abc"[..]));
    }

    #[test]
    fn rfc3339_shape() {
        let t = now_rfc3339();
        assert_eq!(t.len(), 24, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z'));
    }
}
