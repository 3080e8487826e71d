//! The decomposition table from a real store: hand-made Gridworld runs of
//! MMICRL, its `known_types` variant, per-type MEICRL and a baseline, written
//! the way `exec` writes them, then collected.

use std::path::Path;

use super::collect::{collect_report, ReportOptions};
use super::model::Stage;
use crate::eval::Episode;
use crate::methods::{Metric, RunOutput};
use crate::plan;
use crate::spec::Spec;
use crate::store::{Provenance, Store};

const SPEC: &str = "name: grid-fixture
seeds: [1, 2]
eval_episodes: 2
environments:
  - gridworld: {setting: 1}
methods:
  - b2cl
  - {method: mmicrl, label: mm-known, known_types: true}
  - mmicrl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
  - {method: meicrl, label: one-type, per_type: true}
";

/// Type 0 clean for every method; type 1: MMICRL violates on seed 2 and
/// misses the goal on seed 1, the known-types variant is clean, one-type
/// MEICRL violates on seed 1.
fn output(method: &str, seed: u64) -> RunOutput {
    let mut evaluations = Vec::new();
    for k in 0..2 {
        for ep in 0..2 {
            let (violated, reached) = match (method, k, seed, ep) {
                ("mmicrl", 1, 2, 0) => (true, true),
                ("mmicrl", 1, 1, 1) => (false, false),
                ("one-type", 1, 1, _) => (true, true),
                _ => (false, true),
            };
            let episode = Episode {
                agent_type: k,
                agent: k,
                reward: 1.0,
                feasible_reward: 1.0,
                violated,
                reached,
                length: 8,
            };
            evaluations.push((20, episode));
        }
    }
    let s = seed as f64;
    let mut metrics = Vec::new();
    let mut put = |iteration: u32, name: String, value: f64| {
        metrics.push(Metric {
            iteration,
            name,
            value,
        })
    };
    for k in 0..2 {
        // An earlier iteration that the table must not read.
        put(19, format!("recovery/iou/type{k}"), 0.9);
        put(
            20,
            format!("recovery/iou/type{k}"),
            0.1 * s + 0.2 * k as f64,
        );
        put(20, format!("recovery/iou_oracle/type{k}"), 0.05 * s);
        put(
            20,
            format!("recovery/oracle_iou/type{k}"),
            0.5 + 0.1 * k as f64,
        );
    }
    if method.starts_with("mm") {
        put(20, "recovery/ident_accuracy".into(), 0.5 * s);
    }
    RunOutput {
        metrics,
        evaluations,
        ..RunOutput::default()
    }
}

#[test]
fn decomposition_rows_from_a_store() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec::parse(Path::new("fixture.yaml"), SPEC.to_string()).unwrap();
    let plan = plan::expand(&spec).unwrap();
    let store = Store::open(&dir.path().join("r.db")).unwrap();
    store
        .register(&plan, Path::new("fixture.yaml"), SPEC)
        .unwrap();
    for r in &plan.runs {
        store.mark_running(&r.id, &Provenance::current()).unwrap();
        store
            .finish_run(&r.id, &output(&r.method, r.seed), 1.0)
            .unwrap();
    }
    let report = collect_report(&store, &plan.experiment, &ReportOptions::default()).unwrap();
    let rows = &report.base.decomposition;
    assert_eq!(rows.len(), 2);
    let (z0, z1) = (&rows[0], &rows[1]);
    assert_eq!((z0.agent_type, z0.stage), (0, Stage::Clean));
    // The variants are found by config: the mislabel run is not "MMICRL as is".
    assert_eq!(z1.mmicrl.method, "mmicrl");
    assert_eq!(z1.known_types.as_ref().unwrap().method, "mm-known");
    assert_eq!(z1.single_type.as_ref().unwrap().method, "one-type");
    assert_eq!(
        (
            z1.mmicrl.seeds,
            z1.mmicrl.clean,
            z1.mmicrl.violating,
            z1.mmicrl.short
        ),
        (2, 0, 1, 1)
    );
    assert_eq!(z1.stage, Stage::Identification);
    let single = z1.single_type.as_ref().unwrap();
    assert_eq!((single.clean, single.violating), (1, 1));
    // Final-iteration metrics, over seeds: IoU 0.1·seed + 0.2.
    assert!(
        (z1.mmicrl.iou.mean - 0.35).abs() < 1e-12,
        "{:?}",
        z1.mmicrl.iou
    );
    assert!((z1.mmicrl.identification.mean - 0.75).abs() < 1e-12);
    assert_eq!(single.identification.n, 0);
    assert!((z1.oracle_iou.mean - 0.6).abs() < 1e-12);

    // Without a diagnostic variant there is no table.
    let plain = SPEC
        .replace(
            "  - {method: mmicrl, label: mm-known, known_types: true}\n",
            "",
        )
        .replace(
            "  - {method: meicrl, label: one-type, per_type: true}\n",
            "",
        )
        .replace("grid-fixture", "grid-plain");
    let spec = Spec::parse(Path::new("plain.yaml"), plain.clone()).unwrap();
    let plan = plan::expand(&spec).unwrap();
    store
        .register(&plan, Path::new("plain.yaml"), &plain)
        .unwrap();
    for r in &plan.runs {
        store.mark_running(&r.id, &Provenance::current()).unwrap();
        store
            .finish_run(&r.id, &output(&r.method, r.seed), 1.0)
            .unwrap();
    }
    let report = collect_report(&store, &plan.experiment, &ReportOptions::default()).unwrap();
    assert!(report.base.decomposition.is_empty());
}
