//! What can go wrong with the store, and how an SQLite error is classified.

use std::path::{Path, PathBuf};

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
