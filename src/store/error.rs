//! What can go wrong with the store, and how an SQLite error is classified.

use std::path::{Path, PathBuf};

/// Why the store cannot be opened, read or written.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The file exists but is not an SQLite database.
    #[error("{path} is not an SQLite database (expected a store made by mmicrl-bench, or a path where a new one can be created)")]
    NotSqlite {
        /// The store's path.
        path: PathBuf,
    },
    /// The store's parent folder could not be created.
    #[error("cannot create the store's folder {path}: {source}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An SQLite operation failed.
    #[error("store {path}: {source}")]
    Sql {
        /// The store's path.
        path: PathBuf,
        /// The driver's error.
        source: sqlx::Error,
    },
    /// The async runtime the store runs on could not start.
    #[error("cannot start the store's runtime: {0}")]
    Runtime(std::io::Error),
    /// The store cannot be used: its schema records are missing, half-applied or
    /// foreign, or a merge would read and write the same file.
    #[error("store {path}: {message}")]
    Corrupt {
        /// The store's path.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Another process holds the store's write lock.
    #[error("store {path} is in use by another `mmicrl-bench run` or `merge` (it holds {lock}); one process writes a store's runs at a time: wait for it, or give this sweep its own --db")]
    Busy {
        /// The store's path.
        path: PathBuf,
        /// The lock file.
        lock: PathBuf,
    },
    /// The store was written by a newer schema than this binary knows.
    #[error("store {path} has schema version {store}, written by a newer mmicrl-bench; this binary knows versions up to {binary} (use the newer build for this store)")]
    NewerSchema {
        /// The store's path.
        path: PathBuf,
        /// The store's schema version.
        store: i64,
        /// The newest schema version this binary knows.
        binary: i64,
    },
    /// The store has an older schema and this command does not migrate.
    #[error("store {path} has schema version {store}, older than this binary's version {binary}, and a reading command never migrates: a command that writes to it (`run`, `experts`, or `merge` into it) migrates it in place after a backup copy ({path}.bak-{store})")]
    OlderSchema {
        /// The store's path.
        path: PathBuf,
        /// The store's schema version.
        store: i64,
        /// This binary's schema version.
        binary: i64,
    },
    /// The backup copy made before a schema migration could not be written.
    #[error(
        "store {path}: cannot write the backup copy {backup} before migrating its schema: {source}"
    )]
    Backup {
        /// The store's path.
        path: PathBuf,
        /// The backup's path.
        backup: PathBuf,
        /// The driver's error.
        source: sqlx::Error,
    },
    /// A command that reads an existing store found no file.
    #[error("no store at {path} (expected the file of an existing store)")]
    Missing {
        /// The path given.
        path: PathBuf,
    },
    /// The store's lock file could not be created or locked.
    #[error("cannot lock the store {path} ({lock}): {source}")]
    Lock {
        /// The store's path.
        path: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// SQLITE_CANTOPEN (14) or SQLITE_READONLY (8): what a read-only folder gives.
pub(super) fn is_cant_open(e: &sqlx::Error) -> bool {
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
pub(super) fn classify(path: &Path, e: sqlx::Error) -> StoreError {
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
