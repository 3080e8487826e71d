//! The store's schema versions: `migrations/NNNN_*.sql`, recorded in
//! sqlx's `_sqlx_migrations` table (the rows sqlx's own migrator writes, so a
//! store stays readable by every build).
//!
//! A store of a newer binary (a version this one does not know) is refused,
//! naming both versions. A store of an older binary is first copied to
//! `<store>.bak-<version>` and then migrated in one transaction: every pending
//! migration or, on an error, none.

use super::StoreError;
use sqlx::migrate::Migration;
use sqlx::{Row as _, SqlitePool};
use std::path::{Path, PathBuf};

pub(super) static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

/// The schema version this binary writes: its newest migration.
pub fn binary_version() -> i64 {
    up_migrations(&MIGRATOR).last().map_or(0, |m| m.version)
}

fn up_migrations(m: &sqlx::migrate::Migrator) -> Vec<&Migration> {
    let mut v: Vec<&Migration> = m
        .iter()
        .filter(|m| !m.migration_type.is_down_migration())
        .collect();
    v.sort_by_key(|m| m.version);
    v
}

/// Where a store's schema stands.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Applied {
    /// (version, checksum) of each applied migration, in order.
    pub versions: Vec<(i64, Vec<u8>)>,
    /// The file holds tables (a store, or some other SQLite database).
    pub has_tables: bool,
}

impl Applied {
    pub fn version(&self) -> i64 {
        self.versions.last().map_or(0, |v| v.0)
    }
}

pub(super) async fn applied(pool: &SqlitePool) -> Result<Applied, sqlx::Error> {
    let tables: Vec<String> =
        sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'")
            .fetch_all(pool)
            .await?;
    let mut versions = Vec::new();
    if tables.iter().any(|t| t == "_sqlx_migrations") {
        let rows =
            sqlx::query("SELECT version, checksum, success FROM _sqlx_migrations ORDER BY version")
                .fetch_all(pool)
                .await?;
        for r in rows {
            if !r.get::<bool, _>(2) {
                // sqlx's migrator leaves such a row after a failed migration;
                // it is reported as a half-applied version.
                versions.push((-r.get::<i64, _>(0), Vec::new()));
                continue;
            }
            versions.push((r.get(0), r.get(1)));
        }
    }
    Ok(Applied {
        versions,
        has_tables: !tables.is_empty(),
    })
}

/// The store's version must be exactly this binary's (for read-only opens,
/// which never migrate).
pub(super) fn check_current(path: &Path, a: &Applied) -> Result<(), StoreError> {
    check_known(path, a, &MIGRATOR)?;
    let (store, binary) = (a.version(), binary_version());
    if store < binary {
        return Err(StoreError::OlderSchema {
            path: path.to_path_buf(),
            store,
            binary,
        });
    }
    Ok(())
}

/// The store's version may be this binary's or an older one (for a store that
/// is only read from as a source: `merge` and `experts --from` read columns
/// that every version has, and a committed store must stay mergeable).
pub(super) fn check_readable(path: &Path, a: &Applied) -> Result<(), StoreError> {
    check_known(path, a, &MIGRATOR)
}

/// Refuses a store whose applied migrations this binary does not have (or
/// has with other contents), or that is not a store at all.
fn check_known(
    path: &Path,
    a: &Applied,
    migrator: &sqlx::migrate::Migrator,
) -> Result<(), StoreError> {
    let corrupt = |message: String| StoreError::Corrupt {
        path: path.to_path_buf(),
        message,
    };
    if a.versions.is_empty() && a.has_tables {
        return Err(corrupt(
            "this SQLite database has tables but no schema version (expected a store made by mmicrl-bench, or a path where a new one can be created)".into(),
        ));
    }
    let ours = up_migrations(migrator);
    let binary = ours.last().map_or(0, |m| m.version);
    for (v, sum) in &a.versions {
        if *v < 0 {
            return Err(corrupt(format!("schema migration {} was left half-applied by an older build; restore the store from a copy", -v)));
        }
        if *v > binary {
            return Err(StoreError::NewerSchema {
                path: path.to_path_buf(),
                store: a.version(),
                binary,
            });
        }
        match ours.iter().find(|m| m.version == *v) {
            Some(m) if m.checksum.as_ref() == sum.as_slice() => {}
            _ => {
                return Err(corrupt(format!(
                "schema version {v} of the store differs from this binary's migration {v} (expected a store made by an official build)"
            )))
            }
        }
    }
    Ok(())
}

/// Brings the store at `path` to this binary's schema: refuses a newer one,
/// backs an older one up, then applies what is missing in one transaction.
/// The caller holds the store's migrate lock.
pub(super) async fn migrate(pool: &SqlitePool, path: &Path) -> Result<(), StoreError> {
    migrate_with(pool, path, &MIGRATOR).await
}

pub(super) async fn migrate_with(
    pool: &SqlitePool,
    path: &Path,
    migrator: &sqlx::migrate::Migrator,
) -> Result<(), StoreError> {
    let sql = |source| super::classify(path, source);
    let a = applied(pool).await.map_err(sql)?;
    check_known(path, &a, migrator)?;
    let pending: Vec<&Migration> = up_migrations(migrator)
        .into_iter()
        .filter(|m| m.version > a.version())
        .collect();
    if pending.is_empty() {
        return Ok(());
    }
    if a.version() > 0 {
        let backup = backup_path(path, a.version());
        sqlx::query("VACUUM INTO ?")
            .bind(backup.display().to_string())
            .execute(pool)
            .await
            .map_err(|e| StoreError::Backup {
                path: path.to_path_buf(),
                backup: backup.clone(),
                source: e,
            })?;
        tracing::info!(
            "store {}: schema version {} backed up to {}; migrating to version {}",
            path.display(),
            a.version(),
            backup.display(),
            pending.last().map_or(0, |m| m.version)
        );
    }
    apply(pool, &pending).await.map_err(sql)?;
    record_migrated(path);
    Ok(())
}

/// Every store path migrated by this process, for tests that count them.
#[cfg(test)]
pub(super) static MIGRATED: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

#[cfg(test)]
fn record_migrated(path: &Path) {
    if let Ok(mut l) = MIGRATED.lock() {
        l.push(path.to_path_buf());
    }
}

#[cfg(not(test))]
fn record_migrated(_: &Path) {}

/// `<store>.bak-<version>`, or `.bak-<version>.<n>` when that exists already
/// (an earlier backup is never overwritten).
fn backup_path(path: &Path, version: i64) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".bak-{version}"));
    let first = PathBuf::from(name);
    if !first.exists() {
        return first;
    }
    (1..)
        .map(|n| {
            let mut s = first.as_os_str().to_owned();
            s.push(format!(".{n}"));
            PathBuf::from(s)
        })
        .find(|p| !p.exists())
        .unwrap_or(first)
}

/// Applies `pending` and records each in `_sqlx_migrations`, all in one
/// transaction.
async fn apply(pool: &SqlitePool, pending: &[&Migration]) -> Result<(), sqlx::Error> {
    let mut tx = pool.begin().await?;
    sqlx::raw_sql(
        "CREATE TABLE IF NOT EXISTS _sqlx_migrations (
            version BIGINT PRIMARY KEY,
            description TEXT NOT NULL,
            installed_on TIMESTAMP NOT NULL DEFAULT CURRENT_TIMESTAMP,
            success BOOLEAN NOT NULL,
            checksum BLOB NOT NULL,
            execution_time BIGINT NOT NULL
        )",
    )
    .execute(&mut *tx)
    .await?;
    for m in pending {
        let t = std::time::Instant::now();
        sqlx::raw_sql(m.sql.as_ref()).execute(&mut *tx).await?;
        sqlx::query("INSERT INTO _sqlx_migrations (version, description, success, checksum, execution_time) VALUES (?, ?, TRUE, ?, ?)")
            .bind(m.version)
            .bind(m.description.as_ref())
            .bind(m.checksum.as_ref())
            .bind(t.elapsed().as_nanos() as i64)
            .execute(&mut *tx)
            .await?;
    }
    tx.commit().await
}
