//! A store opened to look at while another process (maybe on another host)
//! writes it: read-only and `immutable`, so this connection takes no lock,
//! never reads or changes the write-ahead log or its shared-memory index and
//! never checkpoints. SQLite's WAL needs every connection on one host; this
//! one stays out of it, and sees the store as of the writer's last WAL
//! checkpoint (at most SQLite's 1000-page auto-checkpoint behind).

use super::{classify, Store, StoreError};
use sqlx::sqlite::{SqliteConnectOptions, SqlitePoolOptions};
use std::path::Path;
use std::str::FromStr;

impl Store {
    /// Opens `path` for reading only, with no migration; the store must exist.
    pub fn open_snapshot(path: &Path) -> Result<Store, StoreError> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(StoreError::Runtime)?;
        let opts = SqliteConnectOptions::from_str("sqlite://")
            .map_err(|e| classify(path, e))?
            .filename(path)
            .read_only(true)
            .immutable(true);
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
