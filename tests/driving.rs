//! The driving experiment end to end on a tiny configuration: the default
//! data written by `driving-data`, every method through the continuous loop,
//! the report's driving table and figures, and located errors for bad data.

mod common;

use common::{run, text};
use mmicrl_bench::store::Store;
use std::path::Path;

fn write_data(dir: &Path) {
    let o = run(&[
        "driving-data",
        dir.to_str().unwrap(),
        "--pairs-per-type",
        "3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["01_recordingMeta.csv", "01_tracksMeta.csv", "01_tracks.csv"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
}

const TINY: &str = "iterations: 1, forward_steps: 40, forward_rollout: 20, forward_envs: 2, sample_rollouts: 4, epochs: 2";

fn spec(dir: &Path, data: &Path) -> std::path::PathBuf {
    let body = format!(
        "name: drive\nseeds: [5]\nexpert_rollouts: 4\neval_episodes: 2\nenvironments:\n  - driving: {{data: {}, horizon: 20}}\nmethods:\n  - {{method: mmicrl, {TINY}, density_epochs: 1}}\n  - {{method: mmicrl-ld, {TINY}, density_epochs: 1}}\n  - {{method: infogail-icrl, {TINY}, classifier_epochs: 1}}\n  - {{method: meicrl, {TINY}}}\n  - {{method: b2cl, {TINY}}}\n  - {{method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2, {TINY}, density_epochs: 1}}\n",
        data.display()
    );
    let p = dir.join("drive.yaml");
    std::fs::write(&p, body).unwrap();
    p
}

#[test]
fn every_method_runs_on_the_generated_driving_data_and_the_report_shows_it() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    write_data(&data);
    let spec = spec(d.path(), &data);
    let (db, db2) = (d.path().join("a.db"), d.path().join("b.db"));
    let o = run(&["--db", db.to_str().unwrap(), "run", spec.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("6 done now") && t.contains("0 failed"), "{t}");
    let s = Store::open(&db).unwrap();
    let runs = s.experiment_runs("drive").unwrap();
    assert_eq!(runs.len(), 6);
    for r in &runs {
        let m = s.run_metrics(&r.run_id).unwrap();
        for k in 0..2 {
            for name in [
                "eval/violation_rate",
                "eval/feasible_reward",
                "recovery/boundary_found",
            ] {
                let key = format!("{name}/type{k}");
                assert!(
                    m.iter().any(|(it, n, _)| *it == 1 && *n == key),
                    "{}: no {key}",
                    r.method
                );
            }
        }
        let multi = r.method != "meicrl" && r.method != "b2cl";
        assert_eq!(
            m.iter().any(|(_, n, _)| n == "recovery/ident_accuracy"),
            multi,
            "{}",
            r.method
        );
        // The visited gaps: 2 episodes of at most 20 steps per type, all finite.
        let pos = s.run_artifact(&r.run_id, "positions").unwrap().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&pos).unwrap();
        for k in 0..2 {
            let xs = v["positions"][k].as_array().unwrap();
            assert!(
                !xs.is_empty() && xs.len() <= 40,
                "{}: {}",
                r.method,
                xs.len()
            );
            assert!(xs.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));
        }
    }
    // The same config and seed give the same numbers in another store.
    let o = run(&[
        "--db",
        db2.to_str().unwrap(),
        "run",
        spec.to_str().unwrap(),
        "--only",
        "method=b2cl",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s2 = Store::open(&db2).unwrap();
    let b2cl = s2.experiment_runs("drive").unwrap();
    let b2cl = b2cl.iter().find(|r| r.method == "b2cl").unwrap();
    assert_eq!(b2cl.status, "done");
    let id = &b2cl.run_id;
    assert!(!s2.run_metrics(id).unwrap().is_empty());
    assert_eq!(s.run_metrics(id).unwrap(), s2.run_metrics(id).unwrap());
    // The report: the driving table and Figures 6 and 7 in index.html.
    let out = d.path().join("report");
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "report",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("driving.md")).unwrap();
    assert_eq!(md.lines().count(), 2 + 6 * 2, "{md}");
    assert!(md.contains("| driving | mmicrl | z1 | 40 |"), "{md}");
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    for want in [
        "Figure 6",
        "Figure 7",
        "driving/demos-driving",
        "driving/policy-driving_seed_5",
    ] {
        assert!(html.contains(want), "{want}");
    }
}

#[test]
fn bad_driving_data_is_a_located_error_at_plan_time() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    write_data(&data);
    let tracks = data.join("01_tracks.csv");
    let text0 = std::fs::read_to_string(&tracks).unwrap();
    // Line 3's xVelocity (the seventh field) is not a number.
    let mut lines: Vec<String> = text0.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[2].split(',').map(String::from).collect();
    f[6] = "fast".into();
    lines[2] = f.join(",");
    std::fs::write(&tracks, lines.join("\n")).unwrap();
    let spec = spec(d.path(), &data);
    let db = d.path().join("a.db");
    let o = run(&["--db", db.to_str().unwrap(), "plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    for want in [
        "01_tracks.csv, line 3, column `xVelocity`",
        "`fast` is not a finite number",
        "drive.yaml",
    ] {
        assert!(t.contains(want), "{want}: {t}");
    }
    // Keys that disagree are refused before the data is read.
    for (keys, want) in [
        ("min_gaps: [20]", "`min_gaps` has 1 entries, `classes` 2"),
        (
            "classes: [Car, Car], min_gaps: [20, 40]",
            "one distinct highD class",
        ),
        ("accel: [1, 3]", "min < 0 < max"),
    ] {
        let body = std::fs::read_to_string(&spec).unwrap();
        let bad = d.path().join("bad.yaml");
        std::fs::write(
            &bad,
            body.replace("horizon: 20", &format!("horizon: 20, {keys}")),
        )
        .unwrap();
        let o = run(&["--db", db.to_str().unwrap(), "plan", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains(want) && text(&o).contains("bad.yaml:6:"),
            "{want}: {}",
            text(&o)
        );
    }
    // A missing folder names the make target that writes it.
    std::fs::remove_dir_all(&data).unwrap();
    let o = run(&["--db", db.to_str().unwrap(), "plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("make driving-data"), "{}", text(&o));
}

#[test]
fn a_collision_that_keeps_its_cost_is_the_default_and_ending_the_episode_keeps_the_former_ids() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    write_data(&data);
    let spec = spec(d.path(), &data);
    let body = std::fs::read_to_string(&spec).unwrap();
    let ids = |keys: &str| -> Result<Vec<String>, String> {
        let p = d.path().join("c.yaml");
        let with = body.replace("horizon: 20", &format!("horizon: 20{keys}"));
        std::fs::write(&p, with).unwrap();
        let o = run(&["plan", p.to_str().unwrap(), "--json"]);
        if !o.status.success() {
            return Err(text(&o));
        }
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        Ok(j["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                // The environment's config: `collision` is written only for `absorb`.
                let env = &r["config"]["env"];
                let c = env.get("driving").unwrap_or(env).get("collision");
                format!(
                    "{} {}",
                    r["id"].as_str().unwrap(),
                    c.map_or("-".into(), |c| c.to_string())
                )
            })
            .collect())
    };
    let default = ids("").unwrap();
    assert!(
        default.iter().all(|x| x.ends_with(" \"absorb\"")),
        "{default:?}"
    );
    assert_eq!(ids(", collision: absorb").unwrap(), default);
    // `end` is the key's absence in the run config, the runs from before it.
    let end = ids(", collision: end").unwrap();
    assert!(end.iter().all(|x| x.ends_with(" -")), "{end:?}");
    let id = |x: &String| x.split(' ').next().unwrap().to_string();
    let default_ids: Vec<String> = default.iter().map(id).collect();
    assert!(
        end.iter().all(|x| !default_ids.contains(&id(x))),
        "{end:?} {default:?}"
    );
    let e = ids(", collision: crash").unwrap_err();
    assert!(e.contains("c.yaml") && e.contains("absorb"), "{e}");
}
