//! Tests of the store: opening, versions and migrations, locking and artifacts.

use super::*;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions};
use std::path::Path;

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
        sqlx::query("INSERT INTO experiments VALUES ('old', 's.yaml', 'name: old', 'h', 't', 't')")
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
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/sweeps/mujoco/seed123.db");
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
        tables.contains(&"experiments".to_string()) && !tables.contains(&"checkpoints".to_string())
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
