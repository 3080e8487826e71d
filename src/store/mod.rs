//! The store: SQLite through sqlx (bundled SQLite), schema in `migrations/`
//! applied at open, WAL mode. The only module that knows SQL.
//!
//! sqlx is async; the store owns a current-thread tokio runtime and exposes a
//! blocking API, so compute stays in rayon outside any runtime. One writer: the
//! executor's main thread.

use sqlx::SqlitePool;
use std::path::{Path, PathBuf};

mod checkpoint;
mod expert_checkpoint;
mod merge;
mod schema;
pub use checkpoint::{Checkpoint, Progress};
pub use merge::{MergeSummary, SourceRun};
pub use schema::binary_version as schema_version;
mod error;
pub use error::*;
mod rows;
pub use rows::*;
mod provenance;
pub use provenance::*;
mod artifacts;
mod open;
mod rekey;
mod runs;
use artifacts::*;
mod queries;
#[cfg(test)]
mod rekey_tests;
#[cfg(test)]
mod tests;

/// An open store: an SQLite file, its connection pool and the runtime that drives it.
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
    /// The store's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn sql(&self, source: sqlx::Error) -> StoreError {
        classify(&self.path, source)
    }
}
