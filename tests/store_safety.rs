//! The store under concurrent and hostile use on the real binary: a merge
//! into a store that a sweep is writing, stores that may only be read, and a
//! storm of SIGKILLs in the middle of a sweep.

mod common;

use common::{all_metrics, bin, run, text, write_spec};
use mmicrl_bench::store::Store;
use rand::{Rng as _, SeedableRng as _};
use std::collections::BTreeMap;
use std::path::Path;

const SMALL: &str = "name: small\nseeds: [1, 2]\nexpert_rollouts: 10\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 1}\nmethods: [b2cl]\noverrides:\n  b2cl: {iterations: 2, epochs: 5, sample_rollouts: 4}\n";

fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    text(&o)
}

#[test]
fn a_merge_into_a_store_that_a_run_holds_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), SMALL);
    let src = d.path().join("src.db");
    ok(&["--db", src.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    let dst = d.path().join("dst.db");
    let held = Store::open(&dst).unwrap();
    let lock = held.lock_for_runs().unwrap();
    let o = run(&[
        "--db",
        dst.to_str().unwrap(),
        "merge",
        src.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("is in use by another `mmicrl-bench run` or `merge`")
            && text(&o).contains("dst.db.run-lock"),
        "{}",
        text(&o)
    );
    assert!(held.run_states().unwrap().is_empty(), "nothing was merged");
    // A second `run` gets the same message.
    let o = run(&["--db", dst.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("is in use by another `mmicrl-bench run` or `merge`"));
    drop(lock);
    let t = ok(&[
        "--db",
        dst.to_str().unwrap(),
        "merge",
        src.to_str().unwrap(),
    ]);
    assert!(t.contains("2 copied"), "{t}");
}

/// Every file of `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap_or_default(),
            )
        })
        .collect()
}

#[test]
fn reading_commands_never_write_to_the_store_they_read() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), SMALL);
    let ro = d.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    let src = ro.join("src.db");
    ok(&["--db", src.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    // Its lock files are left from the run; what matters is what reading adds.
    let before = snapshot(&ro);
    // Where this process may not write (not as root), the folder is made read-only too.
    use std::os::unix::fs::PermissionsExt as _;
    let mode = std::fs::metadata(&ro).unwrap().permissions().mode();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let s = src.to_str().unwrap();
    let t = ok(&["--db", s, "plan", spec.to_str().unwrap()]);
    assert!(t.contains("2 runs: 2 done"), "{t}");
    ok(&["--db", s, "plan", "--json", spec.to_str().unwrap()]);
    let out = d.path().join("report");
    ok(&[
        "--db",
        s,
        "report",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let dst = d.path().join("dst.db");
    let t = ok(&["--db", dst.to_str().unwrap(), "merge", s]);
    assert!(t.contains("2 copied"), "{t}");
    let exp = d.path().join("exp.db");
    let t = ok(&[
        "--db",
        exp.to_str().unwrap(),
        "experts",
        spec.to_str().unwrap(),
        "--from",
        s,
    ]);
    assert!(t.contains("copied 1 dataset(s)"), "{t}");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(mode)).unwrap();
    let after = snapshot(&ro);
    // SQLite's shared-memory index of the log may appear, and an empty log
    // where the store had none; nothing else.
    let mut added: Vec<&String> = after.keys().filter(|k| !before.contains_key(*k)).collect();
    added.retain(|k| !(k.ends_with("-shm") || (k.ends_with("-wal") && after[*k].is_empty())));
    assert!(added.is_empty(), "reading created {added:?}");
    for (name, bytes) in &before {
        if !name.ends_with("-shm") {
            assert!(after.get(name) == Some(bytes), "reading changed {name}");
        }
    }
}

#[test]
fn a_storm_of_kills_loses_and_duplicates_nothing() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "name: storm\nseeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]\nexpert_rollouts: 10\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 2}\nmethods: [b2cl]\noverrides:\n  b2cl: {iterations: 10, epochs: 100, sample_rollouts: 10}\n",
    );
    let spec_s = spec.to_str().unwrap();
    let calm = d.path().join("calm.db");
    let t0 = std::time::Instant::now();
    ok(&["--db", calm.to_str().unwrap(), "run", spec_s, "--jobs", "2"]);
    // Each kill lands within a third of an uninterrupted sweep's time, so
    // that a dozen come before the sweep can finish, most of them mid-run.
    let whole = t0.elapsed().as_millis().max(200) as u64;
    let db = d.path().join("storm.db");
    let db_s = db.to_str().unwrap();
    // Random moments, from a fixed seed so that a failure can be replayed.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20231210);
    let mut kills = 0;
    // A sweep that finished before its kill took a share of the work with
    // it; the waits shorten so that the storm does not run out of work
    // before a dozen kills have landed (the load on the machine varies).
    let mut window = whole;
    for _ in 0..60 {
        let mut child = bin()
            .args(["--db", db_s, "run", spec_s, "--jobs", "2"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let wait = rng.gen_range(window / 20..window / 3 + 1);
        std::thread::sleep(std::time::Duration::from_millis(wait));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL: no chance to clean up
            kills += 1;
        } else {
            window = (window / 2).max(40);
        }
        child.wait().unwrap();
        if kills >= 12 {
            break;
        }
    }
    assert!(kills >= 10, "only {kills} kills landed");
    let s = Store::open_read_only(&db).unwrap();
    let states = s.run_states().unwrap();
    let done_before = states.values().filter(|r| r.status == "done").count();
    let restarted = states.values().filter(|r| r.attempts > 1).count();
    eprintln!("{kills} kills: {done_before} runs done, {restarted} started more than once");
    assert!(restarted > 0, "no kill landed mid-run");
    drop(s);
    let t = ok(&["--db", db_s, "run", spec_s]);
    assert!(!t.contains("failed") || t.contains("0 failed"), "{t}");
    let s = Store::open_read_only(&db).unwrap();
    let runs = s.experiment_runs("storm").unwrap();
    assert_eq!(runs.len(), 12);
    assert!(runs.iter().all(|r| r.status == "done"), "{runs:?}");
    // Each run's final evaluation written exactly once: 2 types × 2 episodes.
    let evals = s.final_evals("storm").unwrap();
    assert_eq!(evals.len(), 12 * 2);
    assert!(evals.iter().all(|e| e.episodes == 2), "{evals:?}");
    drop(s);
    let (a, b) = (all_metrics(&calm, "storm"), all_metrics(&db, "storm"));
    assert_eq!(a.len(), 12);
    assert!(a.values().all(|m| !m.is_empty()));
    assert_eq!(
        a, b,
        "the killed sweep's numbers differ from the uninterrupted one's"
    );
}
