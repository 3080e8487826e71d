//! The Gridworld table from hand-made runs written to a real store the way
//! `exec` writes them: every cell is a known function of the episodes.

use std::path::Path;

use super::collect::{collect_report, ReportOptions};
use super::table;
use super::tests::cells;
use crate::eval::Episode;
use crate::methods::{Metric, RunOutput};
use crate::plan;
use crate::spec::Spec;
use crate::store::{Provenance, Store};

const SPEC: &str = "name: grid-fixture
seeds: [1, 2, 3]
eval_episodes: 4
environments:
  - gridworld: {setting: 1}
methods: [b2cl, mmicrl]
";

/// Seed `s`'s run of method `m`: 4 episodes per type. b2cl's type 1 violates
/// in episode 0 on seeds 1 and 2 (2 of 3 seeds violate); mmicrl's type 0
/// misses the goal in episode 3 on seed 3 (2 of 3 seeds always reach).
/// Feasible rewards are 10·(type + 1) + seed, halved where violated.
fn output(m: usize, seed: u64) -> RunOutput {
    let mut evaluations = Vec::new();
    for k in 0..2 {
        for ep in 0..4 {
            let violated = m == 0 && k == 1 && ep == 0 && seed < 3;
            let reached = !(m == 1 && k == 0 && ep == 3 && seed == 3);
            let r = 10.0 * (k + 1) as f64 + seed as f64;
            evaluations.push((
                2,
                Episode {
                    agent_type: k,
                    agent: k,
                    reward: r,
                    feasible_reward: if violated { r / 2.0 } else { r },
                    violated,
                    reached,
                    length: 12,
                },
            ));
        }
    }
    let mut metrics = Vec::new();
    for k in 0..2 {
        metrics.push(Metric {
            iteration: 2,
            name: format!("recovery/iou/type{k}"),
            value: 0.1 * (m + 1) as f64 + 0.01 * seed as f64,
        });
    }
    if m == 1 {
        metrics.push(Metric {
            iteration: 2,
            name: "recovery/ident_accuracy".into(),
            value: [1.0, 0.9, 0.8][seed as usize - 1],
        });
    }
    #[allow(clippy::needless_update)]
    RunOutput {
        metrics,
        evaluations,
        ..RunOutput::default()
    }
}

#[test]
fn the_gridworld_table_aggregates_hand_made_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec::parse(Path::new("grid.yaml"), SPEC.to_string()).unwrap();
    let plan = plan::expand(&spec).unwrap();
    let store = Store::open(&dir.path().join("g.db")).unwrap();
    store.register(&plan, Path::new("grid.yaml"), SPEC).unwrap();
    for r in &plan.runs {
        let m = ["b2cl", "mmicrl"]
            .iter()
            .position(|x| *x == r.method)
            .unwrap();
        store.mark_running(&r.id, &Provenance::current()).unwrap();
        store.finish_run(&r.id, &output(m, r.seed), 1.0).unwrap();
    }
    let report = collect_report(&store, &plan.experiment, &ReportOptions::default()).unwrap();
    let rows = &report.base.table;
    assert_eq!(rows.len(), 2 * 2);
    let row = |method: &str, k: usize| {
        rows.iter()
            .find(|r| r.method == method && r.agent_type == k)
            .unwrap_or_else(|| panic!("no row {method} z{k}"))
    };
    // b2cl z1: seeds 1 and 2 violate in 1 of 4 episodes, seed 3 in none.
    let b = row("b2cl", 1);
    assert_eq!(b.violation_rate.n, 3);
    assert!((b.violation_rate.mean - (0.25 + 0.25 + 0.0) / 3.0).abs() < 1e-12);
    assert_eq!(b.violating_seeds, 2);
    assert_eq!(b.reaching_seeds, 3);
    // Per seed: (r/2 + 3r)/4 with r = 20 + seed, for seeds 1, 2; r for seed 3.
    let f = |s: f64| 3.5 * (20.0 + s) / 4.0;
    assert!((b.feasible_reward.mean - (f(1.0) + f(2.0) + 23.0) / 3.0).abs() < 1e-12);
    assert!((b.constraint_iou.mean - (0.11 + 0.12 + 0.13) / 3.0).abs() < 1e-12);
    assert_eq!(b.identification.n, 0);
    // mmicrl z0: seed 3 reaches in 3 of 4 episodes.
    let m = row("mmicrl", 0);
    assert!((m.reach_rate.mean - (1.0 + 1.0 + 0.75) / 3.0).abs() < 1e-12);
    assert_eq!((m.violating_seeds, m.reaching_seeds), (0, 2));
    assert!((m.identification.mean - 0.9).abs() < 1e-12);
    assert_eq!(m.identification.n, 3);
    // Rendered with the per-seed counts.
    let md = table::markdown(rows);
    let line = md
        .lines()
        .find(|l| l.contains("| b2cl ") && cells(l)[2] == "z1")
        .unwrap_or_else(|| panic!("{md}"));
    assert!(cells(line).iter().any(|c| c.contains("(2/3)")), "{line}");
    let line = md
        .lines()
        .find(|l| l.contains("| mmicrl ") && cells(l)[2] == "z0")
        .unwrap_or_else(|| panic!("{md}"));
    assert!(cells(line).iter().any(|c| c.contains("(2/3)")), "{line}");
}
