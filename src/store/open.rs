//! Opening a store: creating or migrating it for writing, or reading it as it is.

use super::*;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use std::path::{Path, PathBuf};
use std::str::FromStr;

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
        let store = Store {
            rt,
            pool,
            path: p,
            read_only: ReadOnly::No,
        };
        store.rekey_runs()?;
        drop(guard);
        Ok(store)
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

    pub(super) fn open_reading(
        path: &Path,
        immutable: bool,
        older_ok: bool,
    ) -> Result<Store, StoreError> {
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
}
