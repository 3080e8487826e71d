//! The same binary, config and seed give identical numbers, whatever the
//! pool's size: MuJoCo expert generation and runs under `--jobs 1` and
//! `--jobs 2` (the Gridworld's case is in `cli.rs`).

mod common;

use common::{all_metrics, run, text, write_spec};
use mmicrl_bench::store::Store;
use std::collections::BTreeMap;
use std::path::Path;

/// Every stored metric of every run of `experiment`, as bits; every run done.
fn metrics(db: &Path, experiment: &str) -> BTreeMap<String, Vec<(i64, String, u64)>> {
    let s = Store::open_read_only(db).unwrap();
    let runs = s.experiment_runs(experiment).unwrap();
    assert!(runs.iter().all(|r| r.status == "done"), "{runs:?}");
    all_metrics(db, experiment)
}

#[test]
fn mujoco_experts_and_runs_are_bit_identical_under_one_and_two_jobs() {
    // Blocked Point: both types' PPO-Lagrangian experts (which train in
    // parallel when the pool has room), then MMICRL and B2CL one iteration each.
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "name: pt\nseeds: [1]\neval_episodes: 2\nenvironments:\n  - mujoco: {task: blocked-point, expert_steps: 8192}\nmethods:\n  - {method: mmicrl, iterations: 1, forward_steps: 512, sample_rollouts: 4, density_epochs: 1}\n  - {method: b2cl, iterations: 1, forward_steps: 512, sample_rollouts: 4}\n",
    );
    let spec = spec.to_str().unwrap();
    let mut stores = Vec::new();
    for jobs in ["1", "2"] {
        let db = d.path().join(format!("j{jobs}.db"));
        let export = d.path().join(format!("experts{jobs}"));
        let db_s = db.to_str().unwrap();
        let o = run(&[
            "--db",
            db_s,
            "experts",
            spec,
            "--jobs",
            jobs,
            "--export",
            export.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let o = run(&["--db", db_s, "run", spec, "--jobs", jobs]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("2 done now"), "{}", text(&o));
        stores.push((
            std::fs::read(export.join("blocked-point.npz")).unwrap(),
            metrics(&db, "pt"),
        ));
    }
    assert!(!stores[0].0.is_empty());
    assert!(stores[0].0 == stores[1].0, "the expert datasets differ");
    assert_eq!(stores[0].1.len(), 2);
    assert!(stores[0].1.values().all(|m| m.len() > 10));
    assert_eq!(stores[0].1, stores[1].1, "the runs' numbers differ");
}
