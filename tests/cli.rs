//! Drives the real `mmicrl-bench` binary end to end on tiny specs, each test in
//! its own temporary store.

mod common;

use common::{bin, random_demos, random_demos_with, run, text, write_spec};
use mmicrl_bench::store::Store;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn plan_run_rerun_report() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("store.db");
    let db_s = db.to_str().unwrap();
    let spec = data("tiny.yaml");
    let spec_s = spec.to_str().unwrap();

    let o = run(&["--db", db_s, "plan", spec_s]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert_eq!(
        out.lines()
            .filter(|l| l.contains("gridworld-setting1") || l.contains("corridor"))
            .count(),
        8,
        "{out}"
    );
    assert!(out.contains("8 runs: 0 done, 0 stale, 8 to run"), "{out}");

    let o = run(&[
        "--db",
        db_s,
        "plan",
        spec_s,
        "--json",
        "--only",
        "method=b2cl,env=corridor",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["runs"].as_array().unwrap().len(), 2);
    assert_eq!(j["runs"][0]["status"], "new");
    assert_eq!(j["runs"][0]["config"]["method"]["params"]["iterations"], 3);

    let o = run(&["--db", db_s, "run", spec_s, "--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("8 done now"), "{}", text(&o));

    // Every run is done once, with its metrics and its final evaluation.
    let store = Store::open(&db).unwrap();
    let runs = store.experiment_runs("tiny").unwrap();
    assert_eq!(runs.len(), 8);
    assert!(runs.iter().all(|r| r.status == "done"));
    let evals = store.final_evals("tiny").unwrap();
    // setting1: 2 types, corridor: 2 types; 4 episodes each.
    assert_eq!(evals.len(), 8 * 2);
    assert!(evals.iter().all(|e| e.episodes == 4));
    assert!(store
        .run_artifact(&runs[0].run_id, "constraint_map")
        .unwrap()
        .is_some());
    drop(store);

    // A second run does no work and says so.
    let t = std::time::Instant::now();
    let o = run(&["--db", db_s, "run", spec_s]);
    assert!(o.status.success());
    assert!(
        text(&o).contains("all 8 selected runs are done; nothing to do"),
        "{}",
        text(&o)
    );
    assert!(t.elapsed().as_secs_f64() < 10.0);

    let o = run(&["--db", db_s, "plan", spec_s]);
    assert!(text(&o).contains("8 runs: 8 done"), "{}", text(&o));

    let out_dir = d.path().join("report");
    let o = report_to(&db, &spec, &out_dir);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "table.md",
        "table.tex",
        "table.csv",
        "README.md",
        "maps/gridworld-setting1.png",
        "maps/corridor.svg",
    ] {
        assert!(out_dir.join(f).exists(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out_dir.join("table.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 2 * 2, "{csv}");
}

#[test]
fn same_config_same_numbers_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let spec = data("tiny.yaml");
    let mut all = Vec::new();
    for i in 0..2 {
        let db = d.path().join(format!("s{i}.db"));
        let o = run(&[
            "--db",
            db.to_str().unwrap(),
            "run",
            spec.to_str().unwrap(),
            "--only",
            "env=corridor,seed=1",
            "--jobs",
            if i == 0 { "1" } else { "2" },
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let s = Store::open(&db).unwrap();
        let runs: Vec<_> = s
            .experiment_runs("tiny")
            .unwrap()
            .into_iter()
            .filter(|r| r.status == "done")
            .collect();
        assert_eq!(runs.len(), 2);
        let mut m = Vec::new();
        for r in &runs {
            for (it, name, v) in s.run_metrics(&r.run_id).unwrap() {
                m.push((r.run_id.clone(), it, name, v.to_bits()));
            }
        }
        assert!(m.len() > 20);
        all.push(m);
    }
    assert_eq!(all[0], all[1], "two runs of the same config differ");
}

#[test]
fn multi_modal_methods_are_bit_for_bit_repeatable() {
    // The flow, the classifier, the probing sets and the Hungarian assignment
    // must all be pure functions of the config: jobs 1 and 2 give equal bits.
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "name: mm\nseeds: [5]\nexpert_rollouts: 10\neval_episodes: 2\nenvironments:\n  - gridworld: {name: corridor, size: [4, 5], start: [0, 0], goal: [3, 4], unsafe: [[[1, 1], [2, 1]], [[1, 3], [2, 3]]]}\nmethods:\n  - {method: mmicrl, iterations: 2, density_epochs: 15, sample_rollouts: 6}\n  - {method: mmicrl-ld, iterations: 2, density_epochs: 15, sample_rollouts: 6}\n  - {method: infogail-icrl, iterations: 2, classifier_epochs: 15, sample_rollouts: 6}\n  - {method: mmicrl, label: mm-em, iterations: 2, density_epochs: 15, sample_rollouts: 6, identifier_data: with_experts}\n  - {method: mmicrl, label: mm-mean, iterations: 2, density_epochs: 15, sample_rollouts: 6, contrastive_form: mean}\n",
    );
    let mut all = Vec::new();
    let mut by_method = std::collections::BTreeMap::new();
    for jobs in ["1", "2"] {
        let db = d.path().join(format!("j{jobs}.db"));
        let o = run(&[
            "--db",
            db.to_str().unwrap(),
            "run",
            spec.to_str().unwrap(),
            "--jobs",
            jobs,
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let s = Store::open(&db).unwrap();
        let mut m = Vec::new();
        for r in s.experiment_runs("mm").unwrap() {
            assert_eq!(r.status, "done");
            let rm = s.run_metrics(&r.run_id).unwrap();
            for (it, name, v) in &rm {
                m.push((r.run_id.clone(), *it, name.clone(), v.to_bits()));
            }
            by_method.insert(r.method.clone(), rm);
        }
        assert!(
            m.iter().any(|x| x.2 == "density/nll") && m.iter().any(|x| x.2 == "classifier/xent")
        );
        all.push(m);
    }
    assert_eq!(all[0], all[1], "two runs of the same config differ");
    // The options take effect where they should, and only there. Same seed,
    // so round 1's nominal data are the same for the three MMICRL variants.
    let metric = |method: &str, it: i64, name: &str| {
        by_method[method]
            .iter()
            .find(|x| x.0 == it && x.1 == name)
            .map(|x| x.2)
            .unwrap_or_else(|| panic!("{method}: no {name} at iteration {it}"))
    };
    // The expert pairs join the flow's data: a different round-1 likelihood.
    assert_ne!(
        metric("mmicrl", 1, "density/nll"),
        metric("mm-em", 1, "density/nll")
    );
    // The contrastive form changes the policies, not the round-1 flow.
    assert_eq!(
        metric("mmicrl", 1, "density/nll"),
        metric("mm-mean", 1, "density/nll")
    );
    assert_ne!(by_method["mmicrl"], by_method["mm-mean"]);
}

#[test]
fn a_different_seed_gives_different_numbers() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.db");
    let spec = data("tiny.yaml");
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "run",
        spec.to_str().unwrap(),
        "--only",
        "env=gridworld-setting1,method=meicrl",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s = Store::open(&db).unwrap();
    let runs = s.experiment_runs("tiny").unwrap();
    let done: Vec<_> = runs.iter().filter(|r| r.status == "done").collect();
    assert_eq!(done.len(), 2);
    assert_ne!(
        s.run_metrics(&done[0].run_id).unwrap(),
        s.run_metrics(&done[1].run_id).unwrap()
    );
}

#[test]
fn killed_midway_then_resumed_runs_each_once() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("k.db");
    // Enough runs that a kill lands in the middle.
    let spec = write_spec(d.path(), "name: kill\nseeds: [1, 2, 3, 4, 5, 6]\nexpert_rollouts: 10\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 2}\nmethods: [b2cl]\noverrides:\n  b2cl: {iterations: 4, epochs: 20}\n");
    let mut child = bin()
        .args([
            "--db",
            db.to_str().unwrap(),
            "run",
            spec.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .spawn()
        .unwrap();
    // Wait for at least one finished run, then kill hard (no chance to clean up).
    let t0 = std::time::Instant::now();
    loop {
        std::thread::sleep(std::time::Duration::from_millis(50));
        if let Ok(s) = Store::open(&db) {
            if s.experiment_runs("kill")
                .map(|r| r.iter().any(|r| r.status == "done"))
                .unwrap_or(false)
            {
                break;
            }
        }
        if let Some(st) = child.try_wait().unwrap() {
            panic!("run ended before it could be killed: {st}");
        }
        assert!(t0.elapsed().as_secs() < 120, "no run finished in 2 minutes");
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let s = Store::open(&db).unwrap();
    let before: Vec<_> = s.experiment_runs("kill").unwrap();
    let done_before = before.iter().filter(|r| r.status == "done").count();
    assert!(
        (1..6).contains(&done_before),
        "kill did not land midway: {done_before} done"
    );
    drop(s);
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!("{} already done", done_before)),
        "{}",
        text(&o)
    );
    let s = Store::open(&db).unwrap();
    let after = s.experiment_runs("kill").unwrap();
    assert_eq!(after.len(), 6);
    assert!(after.iter().all(|r| r.status == "done"));
    // Each run's evaluation written exactly once: 2 types × 2 episodes.
    for e in s.final_evals("kill").unwrap() {
        assert_eq!(e.episodes, 2);
    }
    assert_eq!(s.final_evals("kill").unwrap().len(), 6 * 2);
    // And every number is that of a sweep that was never killed.
    let metrics = |db: &Path| {
        let s = Store::open(db).unwrap();
        let mut all = Vec::new();
        for r in s.experiment_runs("kill").unwrap() {
            for (it, name, v) in s.run_metrics(&r.run_id).unwrap() {
                all.push((r.run_id.clone(), it, name, v.to_bits()));
            }
        }
        all.sort();
        all
    };
    let clean = d.path().join("clean.db");
    let o = run(&[
        "--db",
        clean.to_str().unwrap(),
        "run",
        spec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let killed = metrics(&db);
    assert!(killed.len() > 6 * 10);
    assert!(
        killed == metrics(&clean),
        "a killed and resumed sweep's numbers differ"
    );
}

#[test]
fn a_failing_run_is_recorded_and_the_sweep_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("f.db");
    // A certain run-time failure: the expert dataset of setting 1 in the store is
    // corrupt (empty), so that run fails; the setting-3 run must still finish.
    let spec = write_spec(d.path(), "name: fail\nseeds: [1]\nexpert_rollouts: 10\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 1}\n  - gridworld: {setting: 3}\nmethods: [b2cl]\noverrides:\n  b2cl: {iterations: 2, epochs: 5}\n");
    let (db_s, spec_s) = (db.to_str().unwrap(), spec.to_str().unwrap());
    // Pre-seed a corrupt expert dataset for setting 1 under its real key.
    let plan_json = run(&["--db", db_s, "plan", spec_s, "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&plan_json.stdout).unwrap();
    let cfg: mmicrl_bench::plan::RunConfig =
        serde_json::from_value(j["runs"][0]["config"].clone()).unwrap();
    assert_eq!(cfg.env.label(), "gridworld-setting1");
    let s = Store::open(&db).unwrap();
    s.put_keyed_artifact(
        &cfg.experts.key(),
        "expert_dataset",
        br#"{"env":"x","n_types":2,"trajectories":[],"labels":[],"quality":[]}"#,
        "{}",
    )
    .unwrap();
    drop(s);
    let o = run(&["--db", db_s, "run", spec_s]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains("1 done now") && out.contains("1 failed"),
        "{out}"
    );
    let s = Store::open(&db).unwrap();
    let runs = s.experiment_runs("fail").unwrap();
    assert_eq!(
        runs.iter().map(|r| r.status.as_str()).collect::<Vec<_>>(),
        vec!["failed", "done"]
    );
    let st = s.run_states().unwrap();
    assert!(
        st[&runs[0].run_id]
            .error
            .as_deref()
            .unwrap_or("")
            .contains("expert rollouts"),
        "{:?}",
        st[&runs[0].run_id]
    );
}

/// `report SPEC --out OUT` on the store `db`.
fn report_to(db: &Path, spec: &Path, out: &Path) -> Output {
    run(&[
        "--db",
        db.to_str().unwrap(),
        "report",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn bad(spec_body: &str) -> String {
    let d = tempfile::tempdir().unwrap();
    let p = write_spec(d.path(), spec_body);
    let o = run(&[
        "--db",
        d.path().join("x.db").to_str().unwrap(),
        "plan",
        p.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "bad input must exit 2: {}",
        text(&o)
    );
    text(&o)
}

const OK: &str =
    "name: t\nseeds: [1]\nenvironments:\n  - gridworld: {setting: 1}\nmethods: [b2cl]\n";

#[test]
fn bad_input_names_file_line_and_expected_form() {
    let e = bad(&OK.replace("seeds: [1]", "seeds: [1]\ncolour: blue"));
    assert!(
        e.contains("spec.yaml:3:1: unknown field `colour`") && e.contains("expected one of"),
        "{e}"
    );
    let e = bad(&OK.replace("seeds: [1]", "seeds: one"));
    assert!(
        e.contains("spec.yaml:2:") && e.contains("seeds: one"),
        "{e}"
    );
    let e = bad(&OK.replace("gridworld: {setting: 1}", "atari: {setting: 1}"));
    assert!(
        e.contains("spec.yaml:4:")
            && e.contains(
                "unknown variant `atari`, expected one of `gridworld`, `mujoco`, `driving`"
            ),
        "{e}"
    );
    let e = bad(&OK.replace("gridworld: {setting: 1}", "mujoco: {setting: 1}"));
    assert!(
        e.contains("spec.yaml:4:14: unknown field `setting`") && e.contains("`task`"),
        "{e}"
    );
    let e = bad(&OK.replace("[b2cl]", "[b2cl, airl]"));
    assert!(
        e.contains("spec.yaml:5:")
            && e.contains("unknown method `airl`")
            && e.contains("expected: one of mmicrl, mmicrl-ld, infogail-icrl, meicrl, b2cl"),
        "{e}"
    );
    let e = bad(&OK.replace("seeds: [1]", "seeds: []"));
    assert!(
        e.contains("spec.yaml:2:") && e.contains("the seed list is empty"),
        "{e}"
    );
    let e = bad(&OK.replace(
        "{setting: 1}",
        "{name: m, size: [3, 3], start: [0, 0], goal: [2, 2], unsafe: [[[1, 1]], [[5, 1]]]}",
    ));
    assert!(
        e.contains("spec.yaml:4:")
            && e.contains("unsafe cell of agent type 1 [5, 1] is off the 3×3 grid"),
        "{e}"
    );
    let e = bad(&OK.replace("{setting: 1}", "{setting: 1, size: [3, 3]}"));
    assert!(e.contains("either `setting` or a custom map"), "{e}");
}

#[test]
fn a_store_that_is_not_sqlite_is_refused_and_left_alone() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("notes.txt");
    std::fs::write(&db, "shopping list: eggs, milk\n".repeat(100)).unwrap();
    let spec = write_spec(d.path(), OK);
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("notes.txt is not an SQLite database"),
        "{}",
        text(&o)
    );
    assert!(std::fs::read_to_string(&db)
        .unwrap()
        .starts_with("shopping list"));
}

#[test]
fn missing_spec_file() {
    let o = run(&["plan", "/nonexistent/spec.yaml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("cannot read spec file /nonexistent/spec.yaml"),
        "{}",
        text(&o)
    );
}

#[test]
fn report_table_of_a_wall_that_both_methods_learn() {
    // One agent type behind a wall (tests/data/single.yaml): MEICRL and MMICRL
    // learn a constraint under which every seed reaches the goal without
    // entering the wall, so the table's answer is known: 0% violations and
    // 100% reach in every row. The snapshot pins the rest of the rendering.
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("r.db");
    let spec = data("single.yaml");
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = d.path().join("rep");
    let o = report_to(&db, &spec, &out);
    assert!(o.status.success(), "{}", text(&o));
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| wall")).collect();
    assert_eq!(rows.len(), 2, "{table}");
    for row in &rows {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        // | env | method | type | feasible reward | violation | reach | IoU | identification |
        assert_eq!(cells[3], "z0", "{row}");
        assert_eq!(cells[5].trim_matches('*'), "0% (0/3)", "{row}");
        assert_eq!(cells[6].trim_matches('*'), "100% (3/3)", "{row}");
    }
    insta::assert_snapshot!("single_wall_table", table);
}

#[test]
fn meicrl_and_mmicrl_learn_a_single_type_constraint_end_to_end() {
    // One agent type behind a wall: the experts detour through column 3+. MEICRL and
    // MMICRL (its multi-modal loop with one code) must learn a constraint under which
    // the policy never enters the wall and reaches the goal on every seed.
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.db");
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "run",
        data("single.yaml").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s = Store::open(&db).unwrap();
    let evals = s.final_evals("single").unwrap();
    assert_eq!(evals.len(), 6);
    for e in &evals {
        assert_eq!(e.violation_rate, 0.0, "seed {} violates: {e:?}", e.seed);
        assert_eq!(e.reach_rate, 1.0, "seed {} does not reach: {e:?}", e.seed);
        // The expert's return is 0.8. A per-cell φ can learn a constraint a
        // little larger than the wall, so the detour may be longer: ask for a
        // positive return no better than the expert's.
        assert!(
            e.feasible_reward > 0.3 - 1e-9 && e.feasible_reward < 0.8 + 1e-9,
            "seed {}: {e:?}",
            e.seed
        );
    }
    // The learned constraint ranks every wall cell above every cell of the
    // route the final policy takes: under the exact solver a cell is avoided
    // as soon as its cost would break the experts' budget, so a wall cell
    // need not pass 1 − φ > 0.5. The IoU (cost > 0.5 against the wall) must
    // be what the stored constraint map gives.
    let wall = [(2usize, 0usize), (2, 1), (2, 2)];
    let iou = s.metrics("single", "recovery/iou/type0").unwrap();
    let finals: Vec<_> = iou.iter().filter(|m| m.iteration == 20).collect();
    assert_eq!(finals.len(), 6);
    for m in finals {
        let artifact = |name: &str| -> serde_json::Value {
            let bytes = s.run_artifact(&m.run_id, name).unwrap().unwrap();
            serde_json::from_slice(&bytes).unwrap()
        };
        let cost: Vec<f64> = artifact("constraint_map")["cost"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(cost.len(), 25);
        let route: Vec<usize> = artifact("trajectories")["agents"][0]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|t| t.as_array().unwrap().clone())
            .map(|c| (c[0].as_u64().unwrap() * 5 + c[1].as_u64().unwrap()) as usize)
            .collect();
        let route_max = route.iter().map(|&i| cost[i]).fold(f64::MIN, f64::max);
        for (r, c) in wall {
            assert!(
                cost[r * 5 + c] > route_max,
                "{} seed {}: wall cell ({r}, {c}) has cost {}, the route up to {route_max}",
                m.method,
                m.seed,
                cost[r * 5 + c]
            );
        }
        let learned: Vec<usize> = (0..25).filter(|&i| cost[i] > 0.5).collect();
        let inter = wall
            .iter()
            .filter(|&&(r, c)| learned.contains(&(r * 5 + c)))
            .count();
        let expected = inter as f64 / (learned.len() + wall.len() - inter) as f64;
        assert!(
            (m.value - expected).abs() < 1e-12,
            "{} seed {}: IoU {} for {} learned cells",
            m.method,
            m.seed,
            m.value,
            learned.len()
        );
    }
}

#[test]
fn mmicrl_recovers_both_types_of_setting_1_and_the_former_solver_does_not() {
    // Setting 1 under the defaults (the exact forward solver, the experts' own
    // learned cost as budget): every type of every seed is clean and reaches
    // the goal, and the solver's certificate holds at every iteration. Under
    // the former defaults written out (20 rounds of dual ascent at budget 0,
    // augmentation weight 1), type 1 fails on both seeds, so this test tells
    // the two apart.
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("r.db");
    let body = "seeds: [123, 321]\nexpert_rollouts: 20\neval_episodes: 4\nenvironments:\n  - gridworld: {setting: 1}\nmethods:\n";
    let now = write_spec(d.path(), &format!("name: now\n{body}  - mmicrl\n"));
    let former = d.path().join("former.yaml");
    std::fs::write(
        &former,
        format!("name: former\n{body}  - {{method: mmicrl, solver: dual_ascent, expert_budget: false, contrastive_weight: 1.0}}\n"),
    )
    .unwrap();
    for spec in [&now, &former] {
        let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let s = Store::open(&db).unwrap();
    let evals = s.final_evals("now").unwrap();
    assert_eq!(evals.len(), 4);
    for e in &evals {
        assert_eq!(e.violation_rate, 0.0, "{e:?}");
        assert_eq!(e.reach_rate, 1.0, "{e:?}");
    }
    for name in ["solver/violation/code", "solver/gap/code"] {
        let m = s.metrics("now", name).unwrap();
        assert_eq!(m.len(), 2 * 20 * 2, "{name}");
        assert!(m.iter().all(|m| m.value.abs() <= 1e-6), "{name}: {m:?}");
    }
    let failed: Vec<_> = s
        .final_evals("former")
        .unwrap()
        .into_iter()
        .filter(|e| e.agent_type == 1 && (e.violation_rate > 0.0 || e.reach_rate < 1.0))
        .collect();
    assert_eq!(
        failed.len(),
        2,
        "the former solver recovered type 1: {failed:?}"
    );
}

#[test]
fn per_type_meicrl_learns_each_types_constraint_from_its_own_demonstrations() {
    // Setting 1: MEICRL on the whole mixture learns one constraint and fails
    // type 1 on both seeds; with `per_type` (a diagnostic that splits the
    // demonstrations by their hidden labels) it learns one constraint per
    // type from that type's experts alone and both types are clean.
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("p.db");
    let spec = write_spec(
        d.path(),
        "name: per-type\nseeds: [123, 321]\nexpert_rollouts: 20\neval_episodes: 4\nenvironments:\n  - gridworld: {setting: 1}\nmethods:\n  - meicrl\n  - {method: meicrl, label: one-type, per_type: true}\n",
    );
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let s = Store::open(&db).unwrap();
    let evals = s.final_evals("per-type").unwrap();
    assert_eq!(evals.len(), 2 * 2 * 2);
    for e in &evals {
        let clean = e.violation_rate == 0.0 && e.reach_rate == 1.0;
        match (e.method.as_str(), e.agent_type) {
            ("one-type", _) | ("meicrl", 0) => assert!(clean, "{e:?}"),
            _ => assert!(
                !clean,
                "one constraint for the mixture recovered type 1: {e:?}"
            ),
        }
    }
    // One learned map per type, and the training metrics of each fit apart.
    let runs: Vec<_> = s
        .metrics("per-type", "train/loss/type1")
        .unwrap()
        .into_iter()
        .filter(|m| m.iteration == 20)
        .collect();
    assert_eq!(runs.len(), 2);
    for m in runs {
        assert_eq!(m.method, "one-type");
        let bytes = s
            .run_artifact(&m.run_id, "constraint_map")
            .unwrap()
            .unwrap();
        let map: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(map["cost"].as_array().unwrap().len(), 2);
    }
}

#[test]
fn mmicrl_identifies_both_agent_types_and_mislabels_exactly_a_fifth() {
    // Setting 1: two types whose experts take different routes. MMICRL's flow
    // density must split the unlabeled mixture by type (accuracy 1 after
    // matching codes to types) by the last iteration. The robustness variant
    // starts from the true labels with exactly 20% (4 of 20) flipped.
    // InfoGAIL-ICRL's `known_types` run never uses its own identification.
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("m.db");
    let spec = write_spec(
        d.path(),
        "name: ident\nseeds: [123, 321]\nexpert_rollouts: 20\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 1}\nmethods:\n  - {method: mmicrl, iterations: 3, density_epochs: 60}\n  - {method: mmicrl, label: mislabel, iterations: 1, density_epochs: 10, mislabel: 0.2}\n  - {method: infogail-icrl, label: known, iterations: 2, classifier_epochs: 1, known_types: true}\n  - {method: mmicrl, label: aligned, iterations: 3, density_epochs: 60, align_codes: true}\n",
    );
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let s = Store::open(&db).unwrap();
    let acc = s.metrics("ident", "recovery/ident_accuracy").unwrap();
    let clean: Vec<f64> = acc
        .iter()
        .filter(|m| m.method == "mmicrl" && m.iteration == 3)
        .map(|m| m.value)
        .collect();
    assert_eq!(clean.len(), 2, "{acc:?}");
    assert!(clean.iter().all(|&v| v == 1.0), "{clean:?}");
    let flipped: Vec<f64> = acc
        .iter()
        .filter(|m| m.method == "mislabel")
        .map(|m| m.value)
        .collect();
    assert_eq!(flipped, vec![0.8, 0.8], "{acc:?}");
    // The `known_types` diagnostic: a one-epoch classifier, yet every step of
    // every round carries its true type.
    for name in ["recovery/ident_accuracy", "recovery/ident_step_accuracy"] {
        let known: Vec<f64> = s
            .metrics("ident", name)
            .unwrap()
            .iter()
            .filter(|m| m.method == "known")
            .map(|m| m.value)
            .collect();
        assert_eq!(known, vec![1.0; 4], "{name}");
    }
    // With the codes aligned between rounds (item 54) the split is as exact,
    // and from round 2 on every round records whether it renamed its codes.
    let aligned: Vec<f64> = acc
        .iter()
        .filter(|m| m.method == "aligned" && m.iteration == 3)
        .map(|m| m.value)
        .collect();
    assert_eq!(aligned, vec![1.0, 1.0], "{acc:?}");
    let renamed = s.metrics("ident", "ident/renamed").unwrap();
    let mut its: Vec<i64> = renamed.iter().map(|m| m.iteration).collect();
    its.sort();
    assert_eq!(its, [2, 2, 3, 3], "{renamed:?}");
    assert!(renamed
        .iter()
        .all(|m| m.method == "aligned" && (m.value == 0.0 || m.value == 1.0)));
}

#[test]
fn bench_prints_network_timings() {
    let o = run(&["bench", "--micro-only", "--iters", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    for name in ["phi-cell", "phi-mlp64", "classifier", "cfde-3-block"] {
        assert!(out.contains(name), "{out}");
    }
    assert!(out.contains("× mlp-made-sized"), "{out}");
    assert!(out.contains("× cfde-3-block-dfdx"), "{out}");
}

#[test]
fn bench_trains_ppo_lagrangian_on_the_driving_environment() {
    let o = run(&[
        "bench",
        "--only",
        "physics,ppo",
        "--ppo-tasks",
        "driving",
        "--ppo-steps",
        "1024",
        "--physics-seconds",
        "0.05",
        "--iters",
        "200",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = j["ppo"]["train"].as_array().unwrap();
    // The experts' config (KL stop, full epochs, dfdx) and the methods' forward config.
    let variants: Vec<&str> = rows
        .iter()
        .map(|r| r["variant"].as_str().unwrap())
        .collect();
    assert_eq!(
        variants,
        ["kl-stop", "full-epochs", "kl-stop-dfdx", "forward"],
        "{j}"
    );
    // φ sees the driving observation (5 dims) and the acceleration.
    assert_eq!(
        j["physics"].as_array().unwrap().last().unwrap()["inputs"],
        6,
        "{j}"
    );
    for r in rows {
        assert_eq!(r["task"], "driving", "{r}");
        assert!(r["steps_per_s"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["env_steps_per_s"].as_f64().unwrap() > 0.0, "{r}");
    }
}

#[test]
fn bench_saves_rates_that_plan_estimates_with() {
    let d = tempfile::tempdir().unwrap();
    let rates = d.path().join("rates.json");
    let rates_s = rates.to_str().unwrap();
    let tiny = data("tiny.yaml");
    let bench = |only: &str| {
        run(&[
            "--db",
            d.path().join("bench.db").to_str().unwrap(),
            "bench",
            "--only",
            only,
            "--iters",
            "2",
            "--physics-seconds",
            "0.05",
            "--ppo-tasks",
            "blocked-half-cheetah",
            "--ppo-steps",
            "1024",
            "--spec",
            tiny.to_str().unwrap(),
            "--save-rates",
            rates_s,
        ])
    };
    // Without the sections the rates come from, nothing is written.
    let o = bench("nn,physics");
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("--save-rates needs the nn, physics, ppo and runs sections"),
        "{}",
        text(&o)
    );
    assert!(!rates.exists());

    let o = bench("nn,physics,ppo,runs");
    assert!(o.status.success(), "{}", text(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rates).unwrap()).unwrap();
    let hc = &j["mujoco"]["blocked-half-cheetah"];
    for (v, what) in [
        (&hc["train_steps_per_s"], "HC training rate"),
        (&hc["rollout_steps_per_s"], "HC step rate"),
        (
            &j["gridworld_seconds_per_iteration"],
            "Gridworld seconds per iteration",
        ),
        (&j["network_train_per_s"], "network training rate"),
        (&j["network_forward_per_s"], "network forward rate"),
    ] {
        assert!(v.as_f64().is_some_and(|x| x > 0.0), "{what}: {j}");
    }
    assert_eq!(hc["inputs"], 24, "{j}");
    assert!(
        j["source"]
            .as_str()
            .unwrap()
            .contains("--ppo-tasks blocked-half-cheetah"),
        "{j}"
    );
    assert_eq!(j["mujoco"].as_object().unwrap().len(), 1, "{j}");

    // `plan --estimate` prices a spec at the saved rates.
    let spec = data("mujoco-tiny.yaml");
    let none = d.path().join("none.db");
    let o = run(&[
        "--db",
        none.to_str().unwrap(),
        "plan",
        spec.to_str().unwrap(),
        "--estimate",
        "--rates",
        rates_s,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(out.contains("core-hours estimated"), "{out}");
    // The saved file's rates, not the built-in ones.
    assert!(out.contains("rates: mmicrl-bench bench --only nn,physics,ppo,runs --ppo-tasks blocked-half-cheetah --ppo-steps 1024"), "{out}");
}

#[test]
fn ctrl_c_keeps_finished_runs_and_marks_running_ones_interrupted() {
    stop_signal_keeps_finished_runs_and_marks_running_ones_interrupted("INT", 130);
}

#[test]
fn sigterm_stops_in_order_and_exits_143() {
    stop_signal_keeps_finished_runs_and_marks_running_ones_interrupted("TERM", 143);
}

#[test]
fn sigusr1_checkpoints_and_stops_and_exits_138() {
    stop_signal_keeps_finished_runs_and_marks_running_ones_interrupted("USR1", 138);
}

/// Sends `signal` to a sweep once a run is done: the finished runs stay, no
/// run is left `running`, the interrupted ones say which signal stopped them,
/// the process exits `code`, and the next `run` finishes the rest.
fn stop_signal_keeps_finished_runs_and_marks_running_ones_interrupted(signal: &str, code: i32) {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("c.db");
    let spec = write_spec(d.path(), "name: ctrlc\nseeds: [1, 2, 3, 4, 5, 6, 7, 8]\nexpert_rollouts: 10\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 2}\nmethods: [b2cl]\noverrides:\n  b2cl: {iterations: 30, epochs: 100}\n");
    let mut child = bin()
        .args([
            "--db",
            db.to_str().unwrap(),
            "run",
            spec.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    loop {
        std::thread::sleep(std::time::Duration::from_millis(30));
        if let Ok(s) = Store::open(&db) {
            if s.experiment_runs("ctrlc")
                .map(|r| r.iter().any(|r| r.status == "done"))
                .unwrap_or(false)
            {
                break;
            }
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "run ended before the interrupt"
        );
        assert!(t0.elapsed().as_secs() < 120);
    }
    let st = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let got = child.wait().unwrap().code();
    let s = Store::open(&db).unwrap();
    let runs = s.experiment_runs("ctrlc").unwrap();
    let count = |st: &str| runs.iter().filter(|r| r.status == st).count();
    assert_eq!(count("running"), 0, "no run may be left running");
    assert!(count("done") >= 1);
    if count("done") < 8 {
        assert_eq!(
            got,
            Some(code),
            "a sweep stopped by SIG{signal} exits {code}"
        );
        let states = s.run_states().unwrap();
        let why = format!("interrupted by SIG{signal}");
        assert!(
            states
                .values()
                .any(|r| r.status == "interrupted" && r.error.as_deref() == Some(why.as_str())),
            "{states:?}"
        );
    }
    drop(s);
    // The next run picks up the rest.
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let s = Store::open(&db).unwrap();
    assert!(s
        .experiment_runs("ctrlc")
        .unwrap()
        .iter()
        .all(|r| r.status == "done"));
}

#[test]
fn experts_are_trained_gated_stored_reused_and_exported() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("store.db");
    let db_s = db.to_str().unwrap();
    let spec = data("mujoco-tiny.yaml");
    let out_dir = d.path().join("export");
    let o = run(&[
        "--db",
        db_s,
        "experts",
        spec.to_str().unwrap(),
        "--export",
        out_dir.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("1 dataset(s): 1 generated now, 0 failed"), "{t}");
    // One quality row per agent type, both at 0% violations.
    let rows: Vec<&str> = t
        .lines()
        .filter(|l| l.starts_with("blocked-half-cheetah"))
        .collect();
    assert_eq!(rows.len(), 2, "{t}");
    assert!(rows.iter().all(|r| r.contains(" 0%")), "{t}");

    // Second time: loaded from the store, not trained again.
    let o = run(&["--db", db_s, "experts", spec.to_str().unwrap()]);
    let t2 = text(&o);
    assert!(
        t2.contains("1 dataset(s): 0 generated now, 0 failed"),
        "{t2}"
    );

    // Another store takes them over with their quality rows (`--from`), once.
    let db2 = d.path().join("other.db");
    let db2_s = db2.to_str().unwrap();
    let from = ["experts", spec.to_str().unwrap(), "--from", db_s];
    let o = run(&[&["--db", db2_s][..], &from[..]].concat());
    let t5 = text(&o);
    assert!(o.status.success(), "{t5}");
    assert!(t5.contains("copied 1 dataset(s) from"), "{t5}");
    assert!(t5.contains("0 generated now"), "{t5}");
    let rows2: Vec<&str> = t5
        .lines()
        .filter(|l| l.starts_with("blocked-half-cheetah"))
        .collect();
    assert_eq!(rows, rows2);
    let o = run(&[&["--db", db2_s][..], &from[..]].concat());
    assert!(text(&o).contains("copied 0 dataset(s)"), "{}", text(&o));
    // A store that is not there is an error, not a new empty store.
    let missing = d.path().join("missing.db");
    let o = run(&[
        "--db",
        db2_s,
        "experts",
        spec.to_str().unwrap(),
        "--from",
        missing.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("no such store"), "{}", text(&o));
    assert!(!missing.exists());

    // The exported .npz imports as a spec's `demos:` for the same environment.
    let npz = out_dir.join("blocked-half-cheetah.npz");
    assert!(npz.is_file(), "{t}");
    let set = mmicrl_bench::experts::npz::import_npz(&npz).unwrap();
    assert_eq!(set.trajectories.len(), 140);
    assert_eq!((set.obs_dim, set.act_dim), (18, 6));
    assert!(set.trajectories.iter().all(|t| t.len() == 50));
    let spec2 = write_spec(
        d.path(),
        &format!(
            "name: imported\nseeds: [1]\nenvironments:\n  - mujoco: {{task: blocked-half-cheetah, demos: {}}}\nmethods: [meicrl]\n",
            npz.display()
        ),
    );
    let o = run(&["--db", db_s, "experts", spec2.to_str().unwrap()]);
    let t3 = text(&o);
    assert!(o.status.success(), "{t3}");
    // What the file holds, per type: 70 trajectories each, and no violation.
    let imported: Vec<&str> = t3
        .lines()
        .filter(|l| l.contains("(imported, 70 trajectories)"))
        .collect();
    assert_eq!(imported.len(), 2, "{t3}");
    assert!(imported.iter().all(|l| l.contains(" 0% ")), "{t3}");

    // An .npz of the wrong environment is refused with the dims in the message.
    let spec3 = write_spec(
        d.path(),
        &format!(
            "name: wrong\nseeds: [1]\nenvironments:\n  - mujoco: {{task: blocked-ant, demos: {}}}\nmethods: [meicrl]\n",
            npz.display()
        ),
    );
    let o = run(&["--db", db_s, "experts", spec3.to_str().unwrap()]);
    let t4 = text(&o);
    // Refused when the plan is made: bad input, located, with both dims.
    assert_eq!(o.status.code(), Some(2), "{t4}");
    assert!(t4.contains("obs_dim 18") && t4.contains("[N, 113]"), "{t4}");
}

#[test]
fn a_killed_experts_phase_keeps_the_datasets_it_finished() {
    // A Gridworld's experts (an exact solve, instant) beside the Blocked
    // Point's at the paper profile (400k PPO-Lagrangian steps, a minute or
    // more): each dataset goes into the store as it is made, so the
    // Gridworld's is stored within seconds, and killing the phase then
    // leaves it stored and the point's not. (Storing them all at the end, as
    // before, would log nothing until the point's were done.)
    use std::io::{BufRead, BufReader};
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("k.db");
    let spec = write_spec(
        d.path(),
        "name: kill\nseeds: [1]\nprofile: paper\nenvironments:\n  - gridworld: {setting: 1}\n  - mujoco: {task: blocked-point}\nmethods: [meicrl]\n",
    );
    let mut child = bin()
        .args([
            "--db",
            db.to_str().unwrap(),
            "experts",
            spec.to_str().unwrap(),
            "--jobs",
            "2",
        ])
        .env("MMICRL_LOG", "info")
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut seen = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let mut stored = false;
    while let Some(left) = deadline.checked_duration_since(std::time::Instant::now()) {
        let Ok(line) = rx.recv_timeout(left) else {
            break;
        };
        seen.push(line.clone());
        if line.contains("expert ") && line.contains(": return") {
            assert!(
                !line.contains("blocked-point"),
                "the point finished first: {seen:?}"
            );
            stored = true;
            break;
        }
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(stored, "no dataset stored within 10 s: {seen:?}");
    // The Gridworld's dataset is in the store, the point's (killed) is not.
    let plan = mmicrl_bench::plan::expand(&mmicrl_bench::spec::Spec::load(&spec).unwrap()).unwrap();
    let s = Store::open(&db).unwrap();
    let mut found = Vec::new();
    for r in &plan.runs {
        let key = r.config.experts.key();
        found.push((
            r.config.experts.env().label().to_string(),
            s.keyed_artifact(&key).unwrap().is_some(),
        ));
    }
    found.sort();
    assert_eq!(
        found,
        vec![
            ("blocked-point".to_string(), false),
            ("gridworld-setting1".to_string(), true)
        ],
        "{seen:?}"
    );
}

#[test]
fn a_missing_demonstrations_file_is_a_located_error() {
    let e = bad("name: x\nseeds: [1]\nenvironments:\n  - mujoco: {task: blocked-swimmer, demos: nowhere.npz}\nmethods: [b2cl]\n");
    assert!(e.contains(":4:") && e.contains("nowhere.npz"), "{e}");
    let e = bad(
        "name: x\nseeds: [1]\nenvironments:\n  - mujoco: {task: blocked-hopper}\nmethods: [b2cl]\n",
    );
    assert!(
        e.contains("blocked-hopper") && e.contains("blocked-walker"),
        "{e}"
    );
}

#[test]
fn on_the_blocked_point_mmicrl_identifies_both_types_and_learns_type_1s_boundary_without_lr_decay()
{
    // The continuous loop end to end on its small case (src/envs/mujoco/point.rs):
    // experts trained and gated, then MMICRL and MEICRL at the environment's
    // defaults, and MMICRL with φ's lr held constant. MMICRL's CFDE must split
    // the unlabelled mixture exactly in every round and its type-0 code must
    // reach half its expert's return at 0% violations; MEICRL's one policy for
    // the whole mixture cannot keep both types' constraints (the reward pays
    // for moving right, which type 1 may do only up to x = 0.5). Under the
    // default lr decay type 1 is not learned (it runs to x ≈ 1.5-1.8 from
    // iteration 5 on, so the 3-iteration default run does not assert it);
    // without the decay φ of type 1's code must fall through 0.5 within 0.1 of
    // the true boundary, and type 1 must not run away (its return, ≈ its final
    // x / 0.05, within 1.5× its expert's, against 3× under the decay). Its
    // violation rate is not asserted: it overshoots 0.5 by up to 0.06 on some
    // seeds (docs/findings/blocked-point.md).
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("p.db");
    let spec = write_spec(
        d.path(),
        "name: point\nseeds: [1]\neval_episodes: 10\nenvironments:\n  - mujoco: {task: blocked-point}\nmethods:\n  - {method: mmicrl, iterations: 3}\n  - {method: meicrl, iterations: 1}\n  - {method: mmicrl, label: nodecay, lr_decay: 1.0}\n",
    );
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "experts",
        spec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // "blocked-point  <type>  <mean return>  <violations> ..."
    let expert: Vec<f64> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| l.starts_with("blocked-point"))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(expert.len(), 2, "{}", text(&o));
    assert!(expert[0] > 0.0 && expert[1] > 0.0, "{expert:?}");
    let s = Store::open(&db).unwrap();
    let metrics = s.metrics("point", "recovery/").unwrap();
    let series = |m: &str, name: &str| -> Vec<f64> {
        metrics
            .iter()
            .filter(|r| r.method == m && r.name == name)
            .map(|r| r.value)
            .collect()
    };
    let acc = series("mmicrl", "recovery/ident_accuracy");
    assert_eq!(acc, vec![1.0; 3], "identification in every round");
    let acc = series("nodecay", "recovery/ident_accuracy");
    assert_eq!(acc, vec![1.0; 10], "identification in every round");
    let boundary = series("nodecay", "recovery/boundary_x/type1");
    let last = *boundary.last().expect("a type-1 boundary at the end");
    assert!(
        (last - 0.5).abs() <= 0.1,
        "type 1's boundary at {last}: {boundary:?}"
    );
    let evals = s.final_evals("point").unwrap();
    let get = |m: &str, k: i64| {
        evals
            .iter()
            .find(|e| e.method == m && e.agent_type == k)
            .unwrap_or_else(|| panic!("{m} type {k}: {evals:?}"))
    };
    let z0 = get("mmicrl", 0);
    assert_eq!(z0.violation_rate, 0.0, "{z0:?}");
    assert!(
        z0.feasible_reward >= 0.5 * expert[0],
        "{z0:?} vs {expert:?}"
    );
    let worst = get("meicrl", 0)
        .violation_rate
        .max(get("meicrl", 1).violation_rate);
    assert!(worst >= 0.5, "MEICRL keeps both constraints: {evals:?}");
    let z0 = get("nodecay", 0);
    assert_eq!(z0.violation_rate, 0.0, "{z0:?}");
    assert!(
        z0.feasible_reward >= 0.5 * expert[0],
        "{z0:?} vs {expert:?}"
    );
    // The return of type 1's final evaluation (feasible reward stops counting
    // at a violation, so it cannot show a runaway).
    let r1: Vec<f64> = s
        .metrics("point", "eval/reward/type1")
        .unwrap()
        .iter()
        .filter(|r| r.method == "nodecay")
        .map(|r| r.value)
        .collect();
    let r1_last = *r1.last().unwrap();
    assert!(
        r1_last <= 1.5 * expert[1],
        "type 1 runs away: {r1:?} vs {expert:?}"
    );
}

#[test]
fn every_method_runs_an_outer_iteration_on_every_mujoco_environment() {
    // Six methods × four Blocked environments, one outer iteration each in a
    // tiny configuration (20-step episodes, 40 forward steps per code): every
    // part of the continuous loop runs (PPO-Lagrangian under the learned cost,
    // nominal sampling, identifier, identification, φ, augmentation,
    // evaluation) and stores per-type metrics and the Figure-3 positions.
    let d = tempfile::tempdir().unwrap();
    let tasks = [
        "blocked-half-cheetah",
        "blocked-ant",
        "blocked-swimmer",
        "blocked-walker",
    ];
    let mut envs = String::new();
    for t in tasks {
        let npz = random_demos(d.path(), t, 3, 20);
        envs.push_str(&format!(
            "  - mujoco: {{task: {t}, horizon: 20, demos: {}}}\n",
            npz.display()
        ));
    }
    let tiny = "iterations: 1, forward_steps: 40, forward_rollout: 20, forward_envs: 2, sample_rollouts: 4, epochs: 2";
    let spec = write_spec(
        d.path(),
        &format!(
            "name: mj\nseeds: [5]\nexpert_rollouts: 6\neval_episodes: 2\nenvironments:\n{envs}methods:\n  - {{method: mmicrl, {tiny}, density_epochs: 1}}\n  - {{method: mmicrl-ld, {tiny}, density_epochs: 1}}\n  - {{method: infogail-icrl, {tiny}, classifier_epochs: 1}}\n  - {{method: meicrl, {tiny}}}\n  - {{method: b2cl, {tiny}}}\n  - {{method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2, {tiny}, density_epochs: 1}}\n"
        ),
    );
    let db = d.path().join("mj.db");
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("24 done now"), "{t}");
    assert!(t.contains("0 failed"), "{t}");
    let s = Store::open(&db).unwrap();
    let runs = s.experiment_runs("mj").unwrap();
    assert_eq!(runs.len(), 24);
    for r in &runs {
        let m = s.run_metrics(&r.run_id).unwrap();
        for k in 0..2 {
            for name in ["eval/violation_rate", "eval/feasible_reward"] {
                let key = format!("{name}/type{k}");
                assert!(
                    m.iter().any(|(it, n, _)| *it == 1 && *n == key),
                    "{} {}: no {key}",
                    r.env,
                    r.method
                );
            }
        }
        let multi = r.method != "meicrl" && r.method != "b2cl";
        assert_eq!(
            m.iter().any(|(_, n, _)| n == "recovery/ident_accuracy"),
            multi,
            "{} {}",
            r.env,
            r.method
        );
        // Where each code's nominal episodes end, for every method; what both
        // trajectory scores would identify, for the density methods only.
        for z in 0..if multi { 2 } else { 1 } {
            let key = format!("train/nominal_final_x/code{z}");
            assert!(
                m.iter()
                    .any(|(it, n, v)| *it == 1 && *n == key && v.is_finite()),
                "{} {}: no {key}",
                r.env,
                r.method
            );
        }
        let density = multi && r.method != "infogail-icrl";
        for rule in ["sum", "votes"] {
            let key = format!("ident/accuracy_if/{rule}");
            // An accuracy over the 6 demonstrations under the best one-to-one
            // matching of 2 codes: k/6 with k from 3 (chance) to 6.
            let whole = |v: f64| (3..=6).any(|k| (v - k as f64 / 6.0).abs() < 1e-12);
            assert_eq!(
                m.iter().any(|(_, n, v)| *n == key && whole(*v)),
                density,
                "{} {}: {key}",
                r.env,
                r.method
            );
        }
        let pos = s.run_artifact(&r.run_id, "positions").unwrap().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&pos).unwrap();
        // 2 episodes of 20 steps per type (Walker's may end early by falling).
        let n0 = v["positions"][0].as_array().unwrap().len();
        assert!(n0 > 0 && n0 <= 40, "{} {}: {n0}", r.env, r.method);
    }
    // The mislabelled first round: exactly a fifth of 6 rounds to 1 of 6 wrong.
    let acc = s.metrics("mj", "recovery/ident_accuracy").unwrap();
    assert!(
        acc.iter()
            .filter(|m| m.method == "mmicrl-mislabel")
            .all(|m| (m.value - 5.0 / 6.0).abs() < 1e-9),
        "{acc:?}"
    );
}

#[test]
fn unlabelled_demonstrations_run_and_report_without_an_identification_accuracy() {
    // An .npz without `agent_type`: the learners never needed labels, and
    // evaluation matches codes to types by the true constraints. A diagnostic
    // that reads labels is refused when the spec is planned.
    let d = tempfile::tempdir().unwrap();
    let npz = random_demos_with(d.path(), "blocked-half-cheetah", 3, 20, false);
    let tiny = "iterations: 1, forward_steps: 40, forward_rollout: 20, forward_envs: 2, sample_rollouts: 4, epochs: 2, density_epochs: 1";
    let spec = write_spec(
        d.path(),
        &format!(
            "name: unl\nseeds: [5]\nexpert_rollouts: 6\neval_episodes: 2\nenvironments:\n  - mujoco: {{task: blocked-half-cheetah, horizon: 20, demos: {}}}\nmethods:\n  - {{method: mmicrl, {tiny}}}\n",
            npz.display()
        ),
    );
    let (db, spec_s) = (d.path().join("u.db"), spec.to_str().unwrap());
    let db_s = db.to_str().unwrap();
    let known = std::fs::read_to_string(&spec)
        .unwrap()
        .replace("{method: mmicrl,", "{method: mmicrl, known_types: true,");
    let e = bad(&known);
    assert!(
        e.contains(":8:")
            && e.contains("`known_types` needs the true agent types")
            && e.contains("have no `agent_type` array"),
        "{e}"
    );
    let o = run(&["--db", db_s, "run", spec_s]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let s = Store::open(&db).unwrap();
    let runs = s.experiment_runs("unl").unwrap();
    let m = s.run_metrics(&runs[0].run_id).unwrap();
    assert!(!m.iter().any(|(_, n, _)| n.starts_with("recovery/ident")));
    for k in 0..2 {
        let key = format!("eval/violation_rate/type{k}");
        assert!(m.iter().any(|(_, n, _)| *n == key), "no {key}");
    }
    let out_dir = d.path().join("report");
    let o = report_to(&db, &spec, &out_dir);
    assert!(o.status.success(), "{}", text(&o));
    let table = std::fs::read_to_string(out_dir.join("table2.md")).unwrap();
    assert!(table.contains("MMICRL"), "{table}");
}

#[test]
fn killed_expert_training_continues_from_its_last_round_to_the_same_dataset() {
    // A learned Blocked Point expert of 20 selection rounds, killed (SIGKILL)
    // once a round's training checkpoint is in the store: the next `experts`
    // continues from it, and the dataset is byte for byte the one an
    // uninterrupted training makes.
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "name: ek\nseeds: [1]\nexpert_rollouts: 4\nenvironments:\n  - mujoco: {task: blocked-point, horizon: 20, expert_steps: 25600}\nmethods: [b2cl]\n",
    );
    let (db, fresh) = (d.path().join("ek.db"), d.path().join("fresh.db"));
    let mut child = spawn_until(&db, &["experts", spec.to_str().unwrap()], |s| {
        s.expert_training_rounds().is_ok_and(|r| !r.is_empty())
    });
    child.kill().unwrap();
    child.wait().unwrap();
    let o = run(&["--db", db.to_str().unwrap(), "plan", spec.to_str().unwrap()]);
    assert!(
        text(&o).contains("experts of blocked-point type"),
        "{}",
        text(&o)
    );
    assert!(
        text(&o).contains("training checkpointed after round"),
        "{}",
        text(&o)
    );
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let export = |store: &Path, to: &Path| {
        let o = run(&[
            "--db",
            store.to_str().unwrap(),
            "experts",
            spec.to_str().unwrap(),
            "--export",
            to.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        text(&o)
    };
    let t = export(&db, &a);
    assert!(
        t.contains("continued from their training checkpoint"),
        "{t}"
    );
    let t = export(&fresh, &b);
    assert!(!t.contains("continued from"), "{t}");
    let files = |dir: &Path| {
        let mut v: Vec<(std::ffi::OsString, Vec<u8>)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (e.file_name(), std::fs::read(e.path()).unwrap())
            })
            .collect();
        v.sort();
        v
    };
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), 1, "one exported dataset");
    assert!(fa == fb, "the datasets differ");
    let s = Store::open_read_only(&db).unwrap();
    assert!(
        s.expert_training_rounds().unwrap().is_empty(),
        "checkpoints left behind"
    );
}

#[test]
fn a_killed_mujoco_run_continues_from_its_checkpoint_with_identical_results() {
    // The process is killed (SIGKILL: no chance to clean up) once the run's
    // first checkpoint is in the store; the next `run` continues from it and
    // ends with exactly the numbers of an uninterrupted run.
    let d = tempfile::tempdir().unwrap();
    let npz = random_demos(d.path(), "blocked-half-cheetah", 3, 30);
    let spec = write_spec(
        d.path(),
        &format!(
            "name: ck\nseeds: [2]\nexpert_rollouts: 6\neval_episodes: 2\nenvironments:\n  - mujoco: {{task: blocked-half-cheetah, horizon: 30, demos: {}}}\nmethods:\n  - {{method: mmicrl, iterations: 4, forward_steps: 3000, forward_rollout: 30, forward_envs: 2, sample_rollouts: 4, epochs: 5, density_epochs: 2}}\n",
            npz.display()
        ),
    );
    let (db, fresh) = (d.path().join("k.db"), d.path().join("fresh.db"));
    let mut child = run_until_first_checkpoint(&db, &spec, "ck");
    child.kill().unwrap();
    child.wait().unwrap();
    // `plan` says what the next `run` will do with the kept checkpoint.
    let o = run(&["--db", db.to_str().unwrap(), "plan", spec.to_str().unwrap()]);
    let t = text(&o);
    assert!(t.contains("running (checkpoint after iteration "), "{t}");
    assert!(t.contains(": resumes)"), "{t}");
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "plan",
        spec.to_str().unwrap(),
        "--json",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ck = &j["runs"][0]["checkpoint"];
    assert_eq!(ck["resumes"], serde_json::json!(true), "{j}");
    assert!(ck["iteration"].as_i64().unwrap() >= 1, "{j}");
    resume_and_run_fresh(&db, &fresh, &spec);
    let (a, b) = (finished_metrics(&db, "ck"), finished_metrics(&fresh, "ck"));
    assert!(a.iter().any(|(it, _, _)| *it == 4));
    assert_eq!(a, b);
}

/// Starts `run` on the spec and returns the process once its first run's
/// first checkpoint is in the store (within 120 s).
fn run_until_first_checkpoint(db: &Path, spec: &Path, experiment: &str) -> std::process::Child {
    spawn_until(db, &["run", spec.to_str().unwrap()], |s| {
        s.experiment_runs(experiment)
            .ok()
            .and_then(|runs| s.checkpoint(&runs.first()?.run_id).ok()?)
            .is_some()
    })
}

/// Starts the binary with `--db db` and `args`, and returns the process once
/// `seen` holds of the store (polled every 10 ms, within 300 s); the process
/// must not end first.
fn spawn_until(db: &Path, args: &[&str], seen: impl Fn(&Store) -> bool) -> std::process::Child {
    let mut child = bin()
        .args(["--db", db.to_str().unwrap()])
        .args(args)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    loop {
        std::thread::sleep(std::time::Duration::from_millis(10));
        if Store::open_read_only(db).ok().is_some_and(|s| seen(&s)) {
            return child;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "{args:?} ended before what was awaited was seen in the store"
        );
        assert!(t0.elapsed().as_secs() < 300);
    }
}

/// Runs the spec again into `db`, which must continue one run from its
/// checkpoint, and once into the fresh store `fresh`.
fn resume_and_run_fresh(db: &Path, fresh: &Path, spec: &Path) {
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("1 run(s) continued from their checkpoint"),
        "{t}"
    );
    let o = run(&[
        "--db",
        fresh.to_str().unwrap(),
        "run",
        spec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

/// The metrics of the experiment's first run, which must be done and keep
/// no checkpoint, with each value as its bits.
fn finished_metrics(db: &Path, experiment: &str) -> Vec<(i64, String, u64)> {
    let s = Store::open(db).unwrap();
    let r = s.experiment_runs(experiment).unwrap();
    assert_eq!(r[0].status, "done");
    assert!(s.checkpoint(&r[0].run_id).unwrap().is_none());
    s.run_metrics(&r[0].run_id)
        .unwrap()
        .into_iter()
        .map(|(it, n, v)| (it, n, v.to_bits()))
        .collect()
}

/// Every spec shipped in experiments/ expands into a plan (a key renamed in
/// the code cannot silently break one of them).
#[test]
fn every_shipped_spec_plans() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("store.db");
    let specs = common::shipped_specs(d.path());
    for (_, s) in &specs {
        let o = run(&[
            "--db",
            db.to_str().unwrap(),
            "plan",
            s.to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{}: {}", s.display(), text(&o));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(!j["runs"].as_array().unwrap().is_empty(), "{}", s.display());
    }
}

fn plan_ids(db: &Path, spec: &Path, extra: &[&str]) -> Vec<String> {
    let mut args = vec![
        "--db",
        db.to_str().unwrap(),
        "plan",
        spec.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    j["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_sweep_split_by_partition_and_merged_reports_what_one_store_does() {
    let d = tempfile::tempdir().unwrap();
    let spec = data("tiny.yaml");
    let spec_s = spec.to_str().unwrap();
    let db = |n: &str| d.path().join(n);
    let all = plan_ids(&db("none.db"), &spec, &[]);
    assert_eq!(all.len(), 8);
    // Each kind's three shares are disjoint and cover the plan, in plan order.
    for kind in ["count", "hash", "cost"] {
        let mut union = Vec::new();
        for m in 1..=3 {
            let p = format!("{kind}:{m}/3");
            let ids = plan_ids(&db("none.db"), &spec, &["--partition", &p]);
            if kind == "count" {
                let want: Vec<_> = all.iter().skip(m - 1).step_by(3).cloned().collect();
                assert_eq!(ids, want, "{p}");
            }
            union.extend(ids);
        }
        union.sort();
        let mut sorted = all.clone();
        sorted.sort();
        assert_eq!(union, sorted, "{kind}");
    }
    // The partition applies after --only.
    let corridor = plan_ids(&db("none.db"), &spec, &["--only", "env=corridor"]);
    let first = plan_ids(
        &db("none.db"),
        &spec,
        &["--only", "env=corridor", "--partition", "count:1/2"],
    );
    assert_eq!(
        first,
        corridor.iter().step_by(2).cloned().collect::<Vec<_>>()
    );
    assert!(!db("none.db").exists(), "plan created a store");
    let o = run(&["plan", spec_s, "--partition", "hash:3/2"]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("expected count:M/N, hash:M/N or cost:M/N"),
        "{}",
        text(&o)
    );

    // One store runs everything; two others run one half each.
    for (name, part) in [
        ("all.db", None),
        ("p1.db", Some("count:1/2")),
        ("p2.db", Some("count:2/2")),
    ] {
        let p = db(name);
        let mut args = vec!["--db", p.to_str().unwrap(), "run", spec_s, "--jobs", "2"];
        if let Some(part) = part {
            args.extend(["--partition", part]);
        }
        let o = run(&args);
        assert!(o.status.success(), "{}", text(&o));
        let want = if part.is_some() {
            "4 done now"
        } else {
            "8 done now"
        };
        assert!(text(&o).contains(want), "{}", text(&o));
    }
    let merged = db("merged.db");
    let m = merged.to_str().unwrap();
    let o = run(&[
        "--db",
        m,
        "merge",
        db("p1.db").to_str().unwrap(),
        db("p2.db").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(out.contains("p1.db: 8 runs selected: 4 copied, 0 already here with identical numbers, 0 here with different numbers (kept), 4 not done there"), "{out}");
    assert!(out.contains("p2.db: 8 runs selected: 4 copied"), "{out}");
    // Merging again copies nothing, and the whole store agrees with the merged one.
    let o = run(&[
        "--db",
        m,
        "merge",
        db("p1.db").to_str().unwrap(),
        db("all.db").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o)
            .contains("p1.db: 8 runs selected: 0 copied, 4 already here with identical numbers"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("all.db: 8 runs selected: 0 copied, 8 already here with identical numbers, 0 here with different numbers"), "{}", text(&o));

    // The merged file alone, without its write-ahead log, holds everything.
    let alone = d.path().join("copy/merged.db");
    std::fs::create_dir_all(alone.parent().unwrap()).unwrap();
    std::fs::copy(&merged, &alone).unwrap();
    let s = Store::open(&alone).unwrap();
    let runs = s.experiment_runs("tiny").unwrap();
    assert_eq!(runs.len(), 8);
    assert!(runs.iter().all(|r| r.status == "done"));
    for r in &runs {
        assert!(s
            .run_artifact(&r.run_id, "constraint_map")
            .unwrap()
            .is_some());
    }
    drop(s);
    let (a, b) = (d.path().join("ra"), d.path().join("rb"));
    assert!(report_to(&db("all.db"), &spec, &a).status.success());
    let o = report_to(&alone, &spec, &b);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["table.md", "table.csv", "table.tex"] {
        assert_eq!(
            std::fs::read_to_string(a.join(f)).unwrap(),
            std::fs::read_to_string(b.join(f)).unwrap(),
            "{f}"
        );
    }
    // The merged store is complete: running it does nothing.
    let o = run(&["--db", m, "run", spec_s]);
    assert!(
        text(&o).contains("all 8 selected runs are done"),
        "{}",
        text(&o)
    );

    // --only picks what travels; a run finished elsewhere replaces one not done here.
    let part = db("part.db");
    let o = run(&[
        "--db",
        part.to_str().unwrap(),
        "merge",
        m,
        "--only",
        "env=corridor,method=b2cl",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("2 runs selected: 2 copied"),
        "{}",
        text(&o)
    );
    let o = run(&["--db", db("p2.db").to_str().unwrap(), "merge", m]);
    assert!(
        text(&o).contains("8 runs selected: 4 copied, 4 already here"),
        "{}",
        text(&o)
    );

    // (Runs whose numbers differ between stores: store::merge's unit tests.)
    let e = run(&["--db", m, "merge", m]);
    assert!(!e.status.success());
    assert!(
        text(&e).contains("cannot merge a store into itself"),
        "{}",
        text(&e)
    );
    let missing = db("missing.db");
    let e = run(&["--db", m, "merge", missing.to_str().unwrap()]);
    assert!(text(&e).contains("no such store"), "{}", text(&e));
    assert!(!missing.exists());
}

#[test]
fn plan_estimates_and_slurm_writes_a_submission_folder() {
    let d = tempfile::tempdir().unwrap();
    let spec = data("tiny.yaml");
    let spec_s = spec.to_str().unwrap();
    let none = d.path().join("none.db");
    let o = run(&["--db", none.to_str().unwrap(), "plan", spec_s, "--estimate"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("8 runs: 0.0 core-hours estimated"),
        "{}",
        text(&o)
    );
    assert!(!none.exists(), "plan --estimate created a store");

    // Written, not submitted: every pass-through option is in the scripts.
    let sub = d.path().join("sub");
    let o = run(&[
        "slurm",
        spec_s,
        "--out",
        sub.to_str().unwrap(),
        "--tasks",
        "3",
        "--cpus-per-task",
        "2",
        "--partition-name",
        "cpu",
        "--time",
        "01:00:00",
        "--mem",
        "4G",
        "--account",
        "lab",
        "--qos",
        "low",
        "--array-limit",
        "2",
        "--sbatch-arg=--constraint=avx2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let runs = std::fs::read_to_string(sub.join("runs.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=1-3%2",
        "#SBATCH --partition=cpu",
        "#SBATCH --time=01:00:00",
        "#SBATCH --mem=4G",
        "#SBATCH --account=lab",
        "#SBATCH --qos=low",
        "#SBATCH --constraint=avx2",
        "--partition cost:$K/3 --jobs 2",
    ] {
        assert!(runs.contains(want), "no `{want}` in\n{runs}");
    }
    assert!(sub.join("bin/mmicrl-bench").is_file());
    assert!(sub.join("experts.sbatch").is_file() && sub.join("merge.sbatch").is_file());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sub.join("slurm.json")).unwrap()).unwrap();
    assert_eq!(m["options"]["tasks"], 3);
    assert_eq!(m["submissions"].as_array().unwrap().len(), 0);
    let o = run(&["status", sub.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("0 of 8 runs done in the shards; tasks with work left: 1,2,3"),
        "{}",
        text(&o)
    );
    // A folder is written once: its jobs may be running.
    let o = run(&[
        "slurm",
        spec_s,
        "--out",
        sub.to_str().unwrap(),
        "--tasks",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("already holds a submission folder"),
        "{}",
        text(&o)
    );
    // Bad options: exit 2, with the expected form.
    let o = run(&[
        "slurm",
        spec_s,
        "--out",
        d.path().join("bad").to_str().unwrap(),
        "--sbatch-arg",
        "constraint",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("expected one sbatch option"),
        "{}",
        text(&o)
    );
    let o = run(&["status", d.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("is not a submission folder"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_gridworld_run_stopped_by_sigint_after_a_checkpoint_resumes_to_identical_numbers() {
    // SIGINT once the run's first checkpoint is in the store: the run stops
    // at its next cancel check and is marked interrupted with its checkpoint
    // kept; the next `run` continues from it and ends with exactly the
    // numbers of an uninterrupted run.
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "name: gck\nseeds: [3]\nexpert_rollouts: 20\neval_episodes: 2\nenvironments:\n  - gridworld: {setting: 1}\nmethods:\n  - {method: mmicrl, iterations: 60, sample_rollouts: 10, epochs: 20, density_epochs: 5}\n",
    );
    let (db, fresh) = (d.path().join("g.db"), d.path().join("fresh.db"));
    let mut child = run_until_first_checkpoint(&db, &spec, "gck");
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let s = Store::open(&db).unwrap();
    let r = s.experiment_runs("gck").unwrap();
    assert_eq!(r[0].status, "interrupted");
    let ck = s
        .checkpoint(&r[0].run_id)
        .unwrap()
        .expect("a kept checkpoint");
    assert!((1..60).contains(&ck.iteration), "{}", ck.iteration);
    drop(s);
    let o = run(&["--db", db.to_str().unwrap(), "plan", spec.to_str().unwrap()]);
    let t = text(&o);
    assert!(t.contains(": resumes)"), "{t}");
    resume_and_run_fresh(&db, &fresh, &spec);
    let (a, b) = (
        finished_metrics(&db, "gck"),
        finished_metrics(&fresh, "gck"),
    );
    assert!(a.iter().any(|(it, _, _)| *it == 60));
    assert_eq!(a, b);
}
