//! Stores opened for reading only, with no migration: the store must exist.
//!
//! - [`Store::open_read_only`] for a store another process may be writing
//!   (a Slurm task's shard, read by `status`): SQLite's own locking and WAL
//!   index, so the view is consistent, and this connection never writes the
//!   database or checkpoints its WAL. SQLite's WAL needs every connection on
//!   one host, so on a network filesystem a reader on another host than the
//!   writer can see wrong pages or an error (it cannot change the file).
//! - [`Store::open_snapshot`] for a store nobody writes (a committed one):
//!   `immutable`, so no lock, no `-wal` or `-shm` file is made or read.

use super::{classify, Store, StoreError};
use sqlx::sqlite::{SqliteConnectOptions, SqlitePoolOptions};
use std::path::Path;
use std::str::FromStr;

impl Store {
    /// Opens `path` read-only, beside any process writing it.
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        Store::open_with(path, false)
    }

    /// Opens `path` read-only and immutable: only for a file nobody writes.
    pub fn open_snapshot(path: &Path) -> Result<Store, StoreError> {
        Store::open_with(path, true)
    }

    fn open_with(path: &Path, immutable: bool) -> Result<Store, StoreError> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(StoreError::Runtime)?;
        let opts = SqliteConnectOptions::from_str("sqlite://")
            .map_err(|e| classify(path, e))?
            .filename(path)
            .read_only(true)
            .immutable(immutable)
            .busy_timeout(std::time::Duration::from_secs(30));
        let pool = rt
            .block_on(
                SqlitePoolOptions::new()
                    .max_connections(1)
                    .connect_with(opts),
            )
            .map_err(|e| classify(path, e))?;
        Ok(Store {
            rt,
            pool,
            path: path.to_path_buf(),
        })
    }
}
