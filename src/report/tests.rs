//! Fixtures for the MuJoCo report, and the end-to-end test: hand-made runs written
//! to a real store the way `exec` writes them, then collected and rendered.

use std::path::Path;

use super::collect::{collect_report, CollectError, ReportOptions};
use super::model::{
    BoundaryRow, ContinuousReport, ContinuousRow, Interval, IqmRow, MujocoEnv, Report, Stat,
};
use super::{render_report, table2, table_experts};
use crate::eval::Episode;
use crate::experts::ExpertQuality;
use crate::methods::{ArtifactOut, Metric, RunOutput};
use crate::plan::{self, Plan};
use crate::spec::Spec;
use crate::store::{Provenance, Store};

/// The trimmed cells of a Markdown table line.
pub(crate) fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split(" | ").map(|c| c.trim().to_string()).collect()
}

fn st(mean: f64, std: f64) -> Stat {
    Stat { mean, std, n: 3 }
}

fn row(env: &str, method: &str, k: usize, fr: Stat, vr: Stat) -> ContinuousRow {
    ContinuousRow {
        env: env.into(),
        method: method.into(),
        agent_type: k,
        feasible_reward: fr,
        violation_rate: vr,
    }
}

const HC: &str = "blocked-half-cheetah";
const ANT: &str = "blocked-ant";

/// Two envs × {b2cl, meicrl, mmicrl} (meicrl not on Ant) with known values.
pub(crate) fn sample_continuous() -> ContinuousReport {
    let env = |label: &str, title: &str| MujocoEnv {
        label: label.into(),
        title: title.into(),
        threshold: 3.0,
        n_types: 2,
    };
    let na = Stat::from_values(&[]);
    let rows = vec![
        row(HC, "b2cl", 0, st(50.3, 1.0), st(1.0, 0.0)),
        row(HC, "b2cl", 1, st(3450.0, 10.0), st(0.67, 0.24)),
        row(HC, "meicrl", 0, st(48.5, 2.0), st(1.0, 0.0)),
        row(HC, "meicrl", 1, st(2120.0, 5.0), st(0.5, 0.25)),
        row(HC, "mmicrl", 0, st(6120.0, 100.0), st(0.0, 0.0)),
        row(HC, "mmicrl", 1, st(3060.0, 200.0), st(0.0, 0.0)),
        row(ANT, "b2cl", 0, st(13300.0, 500.0), st(0.33, 0.24)),
        row(ANT, "b2cl", 1, st(3110.0, 100.0), st(0.004, 0.001)),
        row(ANT, "mmicrl", 0, st(21300.0, 1000.0), st(0.0, 0.0)),
        row(ANT, "mmicrl", 1, na, st(0.0, 0.0)),
    ];
    let iv = |iqm: f64, low: f64, high: f64| Some(Interval { iqm, low, high });
    let iqm = vec![
        IqmRow {
            method: "mmicrl".into(),
            env: Some(HC.into()),
            agent_type: Some(0),
            feasible_reward: iv(6120.0, 6000.0, 6200.0),
            violation_rate: iv(0.1, 0.0, 0.25),
            n: 4,
        },
        IqmRow {
            method: "mmicrl".into(),
            env: None,
            agent_type: None,
            feasible_reward: None,
            violation_rate: iv(0.05, 0.0, 0.1),
            n: 8,
        },
    ];
    let boundaries = vec![
        BoundaryRow {
            env: HC.into(),
            method: "mmicrl".into(),
            agent_type: 0,
            truth: -3.0,
            x: Stat::from_values(&[-2.5, -3.5]),
            error: Stat::from_values(&[0.5, 0.5]),
            found: 2,
            seeds: 3,
            identification: Stat {
                mean: 0.9,
                std: 0.05,
                n: 3,
            },
        },
        BoundaryRow {
            env: HC.into(),
            method: "b2cl".into(),
            agent_type: 0,
            truth: -3.0,
            x: na,
            error: na,
            found: 0,
            seeds: 3,
            identification: na,
        },
    ];
    ContinuousReport {
        envs: vec![env(HC, "Blocked Half-Cheetah"), env(ANT, "Blocked Ant")],
        methods: vec!["b2cl".into(), "meicrl".into(), "mmicrl".into()],
        rows,
        iqm,
        boundaries,
        ..ContinuousReport::default()
    }
}

// ---------------------------------------------------------------------------
// A real store with hand-made runs
// ---------------------------------------------------------------------------

const SPEC: &str = "name: mujoco-fixture
seeds: [1, 2]
eval_episodes: 4
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-swimmer}
methods:
  - b2cl
  - mmicrl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
";

const ITERATIONS: u32 = 3;

/// A run's hand-made output: every value a fixed function of (env, method, seed).
fn output(e: usize, m: usize, seed: u64, threshold: f64) -> RunOutput {
    let s = seed as f64;
    // Rewards on the env's scale: HC in the thousands, Swimmer in the hundreds.
    let scale = if e == 0 { 1000.0 } else { 100.0 };
    let reward = |k: usize, it: u32| scale * (1.0 + m as f64 + 0.5 * k as f64) * it as f64 + s;
    let mut metrics = Vec::new();
    let mut put = |iteration: u32, name: String, value: f64| {
        metrics.push(Metric {
            iteration,
            name,
            value,
        })
    };
    for it in 1..=ITERATIONS {
        // Seed 2 trains twice as many steps: the curves' x is their mean.
        put(it, "train/env_steps".into(), 1000.0 * it as f64 * s);
        for k in 0..2 {
            put(it, format!("eval/feasible_reward/type{k}"), reward(k, it));
            put(
                it,
                format!("eval/violation_rate/type{k}"),
                0.5 / (it as f64 * (m + 1) as f64),
            );
            // b2cl (m = 0) finds type 0's boundary only at iteration 1 (lost since);
            // the others find both at every iteration, ±0.1·seed off the truth.
            let truth = if k == 0 { -threshold } else { threshold };
            let found = m > 0 || (k == 0 && it == 1);
            put(
                it,
                format!("recovery/boundary_found/type{k}"),
                found as u8 as f64,
            );
            if found {
                let x = truth + 0.1 * threshold * if seed == 1 { 1.0 } else { -1.0 };
                put(it, format!("recovery/boundary_x/type{k}"), x);
                put(
                    it,
                    format!("recovery/boundary_error/type{k}"),
                    (x - truth).abs(),
                );
            }
        }
        if m > 0 {
            put(it, "recovery/ident_accuracy".into(), 0.5 + 0.1 * it as f64);
        }
    }
    // Final evaluation: 4 episodes per type; type 1 of b2cl violates in half of them.
    let mut evaluations = Vec::new();
    for k in 0..2 {
        for ep in 0..4 {
            let violated = m == 0 && k == 1 && ep % 2 == 0;
            let r = reward(k, ITERATIONS) + ep as f64;
            evaluations.push((
                ITERATIONS,
                Episode {
                    agent_type: k,
                    agent: k,
                    reward: r,
                    feasible_reward: if violated { r / 2.0 } else { r },
                    violated,
                    reached: false,
                    length: 100,
                },
            ));
        }
    }
    // Type 0 stays left of 0, type 1 right; 50 states each.
    let positions: Vec<Vec<f64>> = (0..2)
        .map(|k| {
            (0..50)
                .map(|i| {
                    let x = threshold * i as f64 / 50.0 + 0.01 * s;
                    if k == 0 {
                        -x
                    } else {
                        x
                    }
                })
                .collect()
        })
        .collect();
    let artifact = |name: &str, v: serde_json::Value| ArtifactOut {
        name: name.into(),
        kind: name.into(),
        bytes: serde_json::to_vec(&v).unwrap(),
    };
    // The default fills whatever RunOutput grows that this fixture does not set.
    #[allow(clippy::needless_update)]
    RunOutput {
        metrics,
        evaluations,
        artifacts: vec![artifact(
            "positions",
            serde_json::json!({"positions": positions, "agent_for_type": [0, 1], "threshold": threshold}),
        )],
        ..RunOutput::default()
    }
}

/// Registers the fixture spec in a new store and finishes every run with `output`.
fn fixture_store(dir: &Path) -> (Store, Plan) {
    fixture_store_with(dir, |_, _, _, _| {})
}

/// [`fixture_store`] with each run's output passed through `edit(env, method, seed, _)`
/// before it is written.
fn fixture_store_with(
    dir: &Path,
    edit: impl Fn(usize, usize, u64, &mut RunOutput),
) -> (Store, Plan) {
    let spec = Spec::parse(Path::new("fixture.yaml"), SPEC.to_string()).unwrap();
    let plan = plan::expand(&spec).unwrap();
    let store = Store::open(&dir.join("r.db")).unwrap();
    store
        .register(&plan, Path::new("fixture.yaml"), SPEC)
        .unwrap();
    let envs = ["blocked-half-cheetah", "blocked-swimmer"];
    let methods = ["b2cl", "mmicrl", "mmicrl-mislabel"];
    for r in &plan.runs {
        let e = envs.iter().position(|x| *x == r.env).unwrap();
        let m = methods.iter().position(|x| *x == r.method).unwrap();
        let threshold = [3.0, 0.01][e];
        let mut out = output(e, m, r.seed, threshold);
        edit(e, m, r.seed, &mut out);
        store.mark_running(&r.id, &Provenance::current()).unwrap();
        store.finish_run(&r.id, &out, 1.0).unwrap();
    }
    (store, plan)
}

fn collected(dir: &Path) -> Report {
    let (store, plan) = fixture_store(dir);
    assert_eq!(plan.runs.len(), 2 * 3 * 2);
    collect_report(&store, &plan.experiment, &ReportOptions::default()).unwrap()
}

#[test]
fn mujoco_table2_from_a_store_matches_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let report = collected(dir.path());
    let c = &report.continuous;
    assert_eq!(
        c.envs.iter().map(|e| e.title.as_str()).collect::<Vec<_>>(),
        ["Blocked Half-Cheetah", "Blocked Swimmer"]
    );
    assert_eq!((c.envs[0].threshold, c.envs[1].threshold), (3.0, 0.01));
    // The mislabel variant is the robustness test, not a row of Table 2.
    assert_eq!(c.methods, ["b2cl", "mmicrl"]);
    assert_eq!(c.rows.len(), 2 * 2 * 2);
    // b2cl z1 on HC: per seed, episodes r, r+1, r+2, r+3 with r = 1000·1.5·3 + seed,
    // those with even ep halved → mean (r/2 + r+1 + (r+2)/2 + r+3)/4 = (3r + 5)/4.
    let b2cl_z1 = &c.rows[1];
    assert_eq!((b2cl_z1.method.as_str(), b2cl_z1.agent_type), ("b2cl", 1));
    let per_seed = |s: f64| (3.0 * (4500.0 + s) + 5.0) / 4.0;
    assert!((b2cl_z1.feasible_reward.mean - (per_seed(1.0) + per_seed(2.0)) / 2.0).abs() < 1e-9);
    assert_eq!(b2cl_z1.violation_rate.mean, 0.5);
    assert_eq!(b2cl_z1.feasible_reward.n, 2);
    // The Gridworld table and robustness figures have no MuJoCo rows.
    assert!(report.base.table.is_empty() && report.base.robustness.is_empty());
    assert!(report.base.maps.is_empty() && !report.base.curves.is_empty());

    let md = table2::markdown(c);
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(
        cells(lines[0]),
        [
            "Method",
            "Blocked Half-Cheetah",
            "Blocked Swimmer",
            "Blocked Half-Cheetah (paper, self-reported)",
            "Blocked Swimmer (paper, self-reported)"
        ]
    );
    // MMICRL has the higher reward on every type, and the lower violation on z1.
    assert!(cells(lines[4])[1].starts_with("**"), "{}", lines[4]);
    insta::assert_snapshot!("mujoco_table2_markdown", md);
}

#[test]
fn mujoco_recovery_iqm_and_figures_from_a_store() {
    let dir = tempfile::tempdir().unwrap();
    let c = collected(dir.path()).continuous;

    // Boundaries at the final iteration only: b2cl's early crossing is not counted.
    let b = |env: &str, method: &str, k: usize| {
        c.boundaries
            .iter()
            .find(|r| r.env == env && r.method == method && r.agent_type == k)
            .unwrap()
    };
    let lost = b("blocked-half-cheetah", "b2cl", 0);
    assert_eq!((lost.found, lost.seeds, lost.x.n), (0, 2, 0));
    assert_eq!(lost.identification.n, 0);
    let hit = b("blocked-swimmer", "mmicrl", 1);
    assert_eq!((hit.found, hit.seeds, hit.truth), (2, 2, 0.01));
    // Seeds 1 and 2 are +0.001 and −0.001 off: mean on the truth, error 0.001.
    assert!((hit.x.mean - 0.01).abs() < 1e-12 && (hit.error.mean - 0.001).abs() < 1e-12);
    assert!((hit.identification.mean - 0.8).abs() < 1e-12);
    // The mislabel variant has its boundary row too.
    assert_eq!(b("blocked-swimmer", "mmicrl-mislabel", 0).found, 2);

    // IQM rows: every (env, method, type) incl. the variant, then one aggregate per method.
    assert_eq!(c.iqm.len(), 2 * 3 * 2 + 3);
    let agg = c.iqm.last().unwrap();
    assert_eq!(
        (agg.env.as_deref(), agg.agent_type, agg.n),
        (None, None, 2 * 2 * 2)
    );
    assert!(agg.feasible_reward.is_none());
    let one = &c.iqm[0];
    let fr = one.feasible_reward.unwrap();
    assert!(fr.low <= fr.iqm && fr.iqm <= fr.high, "{fr:?}");
    // Deterministic: collecting again gives the same intervals.
    let again = collected(tempfile::tempdir().unwrap().path()).continuous;
    assert_eq!(
        serde_json::to_string(&c.iqm).unwrap(),
        serde_json::to_string(&again.iqm).unwrap()
    );

    // Figure 3: only mmicrl of the default pair is present; both types, 2 seeds pooled.
    assert_eq!(c.positions.len(), 2);
    let p = &c.positions[0];
    assert_eq!(p.truth, [-3.0, 3.0]);
    assert_eq!(p.panels.len(), 1);
    assert_eq!(p.panels[0].method, "mmicrl");
    assert_eq!(
        (p.panels[0].seeds, p.panels[0].states.clone()),
        (2, vec![100, 100])
    );
    assert!(p.edges[0] <= -3.0 && *p.edges.last().unwrap() >= 3.0);
    for d in &p.panels[0].density {
        assert!((d.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }

    // Figure 4: x is the mean over seeds of train/env_steps (1000·it·seed → 1500·it).
    let l = &c.learning[0];
    assert_eq!((l.feasible_reward.len(), l.violation_rate.len()), (2, 2));
    let curve = &l.violation_rate[1].curves[1];
    assert_eq!(curve.method, "mmicrl");
    assert_eq!(curve.colour, 1);
    let xs: Vec<f64> = curve.points.iter().map(|(x, _)| x.0).collect();
    assert_eq!(xs, [1500.0, 3000.0, 4500.0]);
    assert_eq!(l.feasible_reward[0].curves.len(), 2);

    // Figure 5 against environment steps: the variant and the plain reference.
    assert_eq!(c.robustness.len(), 2);
    let r = &c.robustness[0];
    let methods: Vec<&str> = r.violation_rate[0]
        .curves
        .iter()
        .map(|c| c.method.as_str())
        .collect();
    assert_eq!(methods, ["mmicrl", "mmicrl-mislabel"]);
    assert_eq!(r.identification.curves[1].points[2].0 .0, 4500.0);
}

#[test]
fn positions_methods_option_picks_and_checks_labels() {
    let dir = tempfile::tempdir().unwrap();
    let (store, plan) = fixture_store(dir.path());
    let opts = |m: &[&str]| ReportOptions {
        positions_methods: Some(m.iter().map(|s| s.to_string()).collect()),
    };
    let r = collect_report(
        &store,
        &plan.experiment,
        &opts(&["mmicrl-mislabel", "b2cl"]),
    )
    .unwrap();
    let panels: Vec<&str> = r.continuous.positions[0]
        .panels
        .iter()
        .map(|p| p.method.as_str())
        .collect();
    assert_eq!(panels, ["mmicrl-mislabel", "b2cl"]);
    let err = collect_report(&store, &plan.experiment, &opts(&["mmicrl", "infogail"])).unwrap_err();
    assert!(matches!(err, CollectError::UnknownMethod { .. }), "{err}");
    assert!(err.to_string().contains("`infogail`") && err.to_string().contains("b2cl, mmicrl"));
}

#[test]
fn render_report_writes_the_mujoco_parts_and_an_index() {
    let dir = tempfile::tempdir().unwrap();
    let report = collected(dir.path());
    let out = dir.path().join("rep");
    let files = render_report(&report, &out).unwrap();
    let rel: Vec<String> = files
        .iter()
        .map(|p| {
            p.strip_prefix(&out)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/")
        })
        .collect();
    for f in [
        "table2.md",
        "table2.tex",
        "table2.csv",
        "iqm.md",
        "iqm.csv",
        "boundary.md",
        "boundary.csv",
        "experts.md",
        "experts.csv",
        "positions/blocked-half-cheetah.png",
        "positions/blocked-swimmer.svg",
        "learning/blocked-half-cheetah.svg",
        "learning/blocked-swimmer.png",
        "robustness_blocked-half-cheetah.svg",
        "README.md",
        "index.html",
    ] {
        assert!(rel.iter().any(|r| r == f), "missing {f} in {rel:?}");
    }
    // No Gridworld rows: no Gridworld table.
    assert!(!rel.iter().any(|r| r.starts_with("table.")), "{rel:?}");
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    for r in rel
        .iter()
        .filter(|r| !matches!(r.as_str(), "index.html" | "README.md"))
    {
        assert!(
            html.contains(&format!("\"{r}\"")),
            "index.html does not link {r}"
        );
        assert!(
            readme.contains(&format!("({r})")),
            "README does not link {r}"
        );
    }
    assert!(html.contains("<table>") && html.contains("<strong>"));
    assert!(html.contains(">Blocked Half-Cheetah</th>"), "{html}");
    assert!(readme.contains(&table2::markdown(&report.continuous)));
    assert!(readme.contains(&table_experts::markdown(&report.continuous.experts)));
    assert!(
        html.contains("<h2>Experts (beyond the paper)</h2>"),
        "{html}"
    );
}

/// Stores `quality` as the expert quality of `env`'s experts, as `exec` does.
fn put_quality(store: &Store, plan: &Plan, env: &str, quality: &[ExpertQuality]) {
    let cfg = &plan
        .runs
        .iter()
        .find(|r| r.env == env)
        .unwrap()
        .config
        .experts;
    let cfg_json = serde_json::to_string(cfg).unwrap();
    let bytes = serde_json::to_vec(quality).unwrap();
    store
        .put_keyed_artifact(&cfg.quality_key(), "expert_quality", &bytes, &cfg_json)
        .unwrap();
}

fn quality(agent_type: usize, mean_return: f64, final_x: Option<f64>) -> ExpertQuality {
    ExpertQuality {
        agent_type,
        mean_return,
        violation_rate: 0.0,
        reach_rate: 0.0,
        nu: 1.0,
        rounds: 20,
        mean_final_x: final_x,
    }
}

#[test]
fn experts_table_gives_fractions_of_the_expert_return() {
    let dir = tempfile::tempdir().unwrap();
    // mmicrl z0 on HC: feasible reward 50 (seed 1, 2 of 4 episodes violating) and
    // 70 (seed 2, none) against an expert return of 100.
    let (store, plan) = fixture_store_with(dir.path(), |e, m, seed, out| {
        if (e, m) != (0, 1) {
            return;
        }
        let type0 = out
            .evaluations
            .iter_mut()
            .filter(|(_, ep)| ep.agent_type == 0);
        for (i, (_, ep)) in type0.enumerate() {
            ep.feasible_reward = if seed == 1 { 50.0 } else { 70.0 };
            ep.violated = seed == 1 && i % 2 == 0;
        }
    });
    // HC: type 0 returns 100, type 1 a non-positive 0; Swimmer has no quality
    // (as with imported demonstrations).
    put_quality(
        &store,
        &plan,
        HC,
        &[quality(0, 100.0, Some(8.8172)), quality(1, 0.0, None)],
    );
    let c = collect_report(&store, &plan.experiment, &ReportOptions::default())
        .unwrap()
        .continuous;
    let t = &c.experts;
    // Every method, the mislabel variant included, in spec order.
    assert_eq!(t.methods, ["b2cl", "mmicrl", "mmicrl-mislabel"]);
    assert_eq!(t.rows.len(), 2 * 2);
    let hc0 = &t.rows[0];
    assert_eq!((hc0.env.as_str(), hc0.agent_type), (HC, 0));
    let f = hc0.methods[1].fraction;
    // Sample std (n − 1), as every table: |0.5 − 0.7| / √2.
    assert!((f.mean - 0.6).abs() < 1e-12 && (f.std - 0.2 / 2f64.sqrt()).abs() < 1e-12);
    assert_eq!(f.n, 2);
    assert_eq!(hc0.methods[1].violation_rate.mean, 0.25);
    assert!(t.rows[2].expert.is_none() && t.rows[2].methods[0].fraction.n == 0);

    let md = table_experts::markdown(t);
    let lines: Vec<Vec<String>> = md.lines().map(cells).collect();
    assert_eq!(
        lines[0],
        [
            "Environment",
            "Agent type",
            "Expert return",
            "Expert violation",
            "Expert final x",
            "B2CL",
            "MMICRL",
            "mmicrl-mislabel"
        ]
    );
    assert_eq!(lines.len(), 2 + 4, "{md}");
    // b2cl z0: per seed (3000 + seed) + 1.5 over 100 → 30.025, 30.035.
    assert_eq!(
        lines[2],
        [
            "Blocked Half-Cheetah",
            "z0",
            "1.00E+2",
            "0%",
            "8.82",
            "30.03 ± 0.01 (0%)",
            "0.60 ± 0.14 (25%)",
            "90.03 ± 0.01 (0%)"
        ]
    );
    // A non-positive expert return: no fraction, the violation rate still shown.
    assert_eq!(lines[3][2..6], ["0.00E+0", "0%", "–", "– (50%)"]);
    // No stored quality: "–" for the expert and every fraction.
    assert_eq!(
        lines[4][..6],
        ["Blocked Swimmer", "z0", "–", "–", "–", "– (0%)"]
    );

    let csv = table_experts::csv(t).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next(),
        Some("env,agent_type,expert_mean_return,expert_violation_rate,expert_final_x,method,fraction_mean,fraction_std,violation_rate_mean,violation_rate_std,n_seeds")
    );
    assert!(
        csv.contains("\nblocked-half-cheetah,0,100,0,8.8172,mmicrl,0.6,"),
        "{csv}"
    );
    assert!(
        csv.contains("\nblocked-swimmer,1,,,,b2cl,NaN,NaN,0.5,0,2\n"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 1 + 4 * 3);
}
