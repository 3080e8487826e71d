//! The numbers a refactor must not move: the runs of every shipped spec's
//! `plan --json`, and every stored metric of short runs of all six methods on the
//! Gridworld (two and three agent types), Blocked Point, Half-Cheetah and the
//! driving environment, each as a SHA-256 digest beside its run id.
//!
//! A change that moves any of them fails here. When the change is meant to
//! move them (a new default, a fixed bug), review the new digests with
//! `cargo insta review` and say why in the commit.

mod common;

use common::{all_metrics, random_demos, run, shipped_specs, text, write_spec};
use mmicrl_bench::plan::RunConfig;
use mmicrl_bench::store::Store;
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::Path;

fn sha(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .take(8)
        .fold(String::new(), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// One line per run of `experiment`: environment, method, seed, run id, the
/// id the run had under config schema 1 (the mapping of the one deliberate
/// change of ids), and the digest of its metrics (name, iteration and the
/// value's bits).
fn digests(db: &Path, experiment: &str) -> String {
    let s = Store::open_read_only(db).unwrap();
    let mut runs = s.experiment_runs(experiment).unwrap();
    runs.sort_by(|a, b| (&a.env, &a.method, a.seed).cmp(&(&b.env, &b.method, b.seed)));
    let metrics = all_metrics(db, experiment);
    let mut out = String::new();
    for r in runs {
        assert_eq!(r.status, "done", "{r:?}");
        let m = &metrics[&r.run_id];
        assert!(!m.is_empty(), "{r:?} stored no metrics");
        let bytes: Vec<u8> = m
            .iter()
            .flat_map(|(i, n, v)| format!("{i} {n} {v:016x}\n").into_bytes())
            .collect();
        let config: RunConfig = serde_json::from_str(&r.config_json).unwrap();
        assert_eq!(config.id(), r.run_id, "{r:?}");
        let _ = writeln!(
            out,
            "{} {} {} {} (schema 1: {}) {} metrics {}",
            r.env,
            r.method,
            r.seed,
            r.run_id,
            config.schema1_id(),
            m.len(),
            sha(&bytes)
        );
    }
    out
}

fn run_ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

#[test]
fn every_shipped_spec_plans_to_the_same_runs() {
    let d = tempfile::tempdir().unwrap();
    let specs = shipped_specs(d.path());
    let mut out = String::new();
    for (rel, p) in specs {
        let plan = run_ok(&["plan", p.to_str().unwrap(), "--json"]);
        // The runs, not the spec file's own hash (the driving copy's text
        // names a temporary folder).
        let mut plan: serde_json::Value = serde_json::from_str(&plan).unwrap();
        plan.as_object_mut().unwrap().remove("spec_hash");
        let plan = plan.to_string();
        let _ = writeln!(out, "{rel} {}", sha(plan.as_bytes()));
    }
    insta::assert_snapshot!("plans", out);
}

#[test]
fn the_gridworld_methods_store_the_same_numbers() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "name: grid\nseeds: [123]\nprofile: quick\nexpert_rollouts: 20\neval_episodes: 4\nenvironments:\n  - gridworld: {setting: 1}\n  - gridworld: {setting: 4}\nmethods:\n  - {method: mmicrl, iterations: 3}\n  - {method: mmicrl-ld, iterations: 3}\n  - {method: infogail-icrl, iterations: 3}\n  - {method: meicrl, iterations: 3}\n  - {method: b2cl, iterations: 3}\n  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2, iterations: 3}\n  - {method: mmicrl, label: mmicrl-known-types, known_types: true, iterations: 3}\n  - {method: meicrl, label: meicrl-per-type, per_type: true, iterations: 3}\n  - {method: mmicrl, label: one-hot, identifier_encoding: one_hot, iterations: 3}\n",
    );
    let db = d.path().join("grid.db");
    run_ok(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    insta::assert_snapshot!("gridworld", digests(&db, "grid"));
}

#[test]
fn the_continuous_methods_store_the_same_numbers() {
    let d = tempfile::tempdir().unwrap();
    let mut envs = String::new();
    for t in ["blocked-point", "blocked-half-cheetah"] {
        let npz = random_demos(d.path(), t, 3, 30);
        envs.push_str(&format!(
            "  - mujoco: {{task: {t}, horizon: 30, demos: {}}}\n",
            npz.display()
        ));
    }
    let data = d.path().join("driving");
    run_ok(&[
        "driving-data",
        data.to_str().unwrap(),
        "--pairs-per-type",
        "3",
    ]);
    envs.push_str(&format!(
        "  - driving: {{data: {}, horizon: 30}}\n",
        data.display()
    ));
    let tiny = "iterations: 2, forward_steps: 120, forward_rollout: 30, forward_envs: 2, sample_rollouts: 4, epochs: 2";
    let spec = write_spec(
        d.path(),
        &format!(
            "name: cont\nseeds: [5]\nexpert_rollouts: 6\neval_episodes: 2\nenvironments:\n{envs}methods:\n  - {{method: mmicrl, {tiny}, density_epochs: 1}}\n  - {{method: mmicrl-ld, {tiny}, density_epochs: 1}}\n  - {{method: infogail-icrl, {tiny}, classifier_epochs: 1}}\n  - {{method: meicrl, {tiny}}}\n  - {{method: b2cl, {tiny}}}\n  - {{method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2, {tiny}, density_epochs: 1}}\n"
        ),
    );
    let db = d.path().join("cont.db");
    run_ok(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    // The demonstration files' paths differ between runs of this test; the
    // run ids do not depend on them.
    insta::assert_snapshot!("continuous", digests(&db, "cont"));
}
