//! Hostile input on the real binary: sizes that would allocate gigabytes,
//! archives that unpack to more than they say, mistyped selections, a closed
//! pipe. Each ends in a clear error (exit 2, naming the file and the limit)
//! or in correct behaviour, never in an abort.

mod common;

use common::{bin, run, text};
use mmicrl_bench::experts::npz::{self, NpyArray};
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::Stdio;

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// `args` on a spec of `body` in a fresh folder must exit 2; returns the output.
fn refused(body: &str, args: &[&str]) -> (String, tempfile::TempDir) {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "spec.yaml", body);
    let db = d.path().join("x.db");
    let mut all = vec!["--db", db.to_str().unwrap()];
    all.extend_from_slice(args);
    all.push(spec.to_str().unwrap());
    let o = run(&all);
    assert_eq!(o.status.code(), Some(2), "must exit 2: {}", text(&o));
    let t = text(&o);
    assert!(
        !t.contains("panicked") && !t.contains("memory allocation"),
        "{t}"
    );
    (t, d)
}

const GRID: &str =
    "name: t\nseeds: [1]\nenvironments:\n  - gridworld: {setting: 1}\nmethods: [b2cl]\n";

#[test]
fn sizes_that_would_allocate_gigabytes_are_refused_at_plan_time() {
    let huge_map = GRID.replace(
        "{setting: 1}",
        "{name: big, size: [100000, 100000], start: [0, 0], goal: [0, 1], unsafe: [[]]}",
    );
    let (t, _) = refused(&huge_map, &["plan"]);
    assert!(
        t.contains("spec.yaml:4:") && t.contains("100000 × 100000") && t.contains("limit of 10000"),
        "{t}"
    );
    // A network: refused at plan, so `run` never starts it (nor leaves a row `running`).
    let wide = GRID.replace("[b2cl]", "[{method: b2cl, hidden: [100000, 100000]}]");
    let (t, _) = refused(&wide, &["plan"]);
    assert!(
        t.contains("spec.yaml:5:") && t.contains("`hidden`") && t.contains("limit of 4096"),
        "{t}"
    );
    let (t, d) = refused(&wide, &["run"]);
    assert!(t.contains("limit of 4096"), "{t}");
    assert!(
        !d.path().join("x.db").exists(),
        "a refused spec creates no store"
    );
    let long = GRID.replace("{setting: 1}", "{setting: 1, horizon: 1000000000}");
    let (t, _) = refused(&long, &["plan"]);
    assert!(
        t.contains("`horizon`") && t.contains("limit of 100000"),
        "{t}"
    );
    let evals = GRID.replace("seeds: [1]", "seeds: [1]\neval_episodes: 1000000000");
    let (t, _) = refused(&evals, &["plan"]);
    assert!(t.contains("`eval_episodes`") && t.contains("100000"), "{t}");
}

/// A D4RL-style archive of `n_traj` two-step trajectories labelled `labels`.
fn labelled_npz(dir: &Path, labels: &[i64]) -> PathBuf {
    let n = 2 * labels.len();
    let mut term = vec![false; n];
    let mut types = Vec::new();
    for (i, &l) in labels.iter().enumerate() {
        term[2 * i + 1] = true;
        types.extend([l, l]);
    }
    let bytes = npz::write_npz(&[
        (
            "observations",
            NpyArray::f32(vec![n, 18], vec![0.1; 18 * n]),
        ),
        ("actions", NpyArray::f32(vec![n, 6], vec![0.0; 6 * n])),
        ("terminals", NpyArray::bool(vec![n], term)),
        ("agent_type", NpyArray::i64(vec![n], types)),
    ]);
    let p = dir.join("demos.npz");
    std::fs::write(&p, bytes).unwrap();
    p
}

fn imported(npz: &Path) -> String {
    format!(
        "name: imp\nseeds: [1]\nenvironments:\n  - mujoco: {{task: blocked-half-cheetah, demos: {}}}\nmethods: [b2cl]\n",
        npz.display()
    )
}

#[test]
fn a_label_file_with_the_wrong_number_of_types_is_a_located_plan_error() {
    let d = tempfile::tempdir().unwrap();
    for (labels, shown) in [
        (vec![0, 1, 2, 3, 4], "{0, 1, 2, 3, 4}"),
        (vec![0, 0, 0], "{0}"),
        (vec![1, 1], "{1}"),
    ] {
        let npz = labelled_npz(d.path(), &labels);
        for cmd in ["plan", "experts"] {
            let (t, _) = refused(&imported(&npz), &[cmd]);
            assert!(
                t.contains("spec.yaml:4:")
                    && t.contains(&format!("agent_type labels are {shown}"))
                    && t.contains("has 2 agent types"),
                "{cmd} {labels:?}: {t}"
            );
        }
    }
    // Both types present, and as many trajectories as a run takes: planned.
    let npz = labelled_npz(d.path(), &[0, 1, 0, 1]);
    let four = imported(&npz).replace("seeds: [1]\n", "seeds: [1]\nexpert_rollouts: 4\n");
    let spec = write(d.path(), "ok.yaml", &four);
    let o = run(&[
        "--db",
        d.path().join("ok.db").to_str().unwrap(),
        "plan",
        spec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_bad_or_bomb_npz_is_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let junk = d.path().join("junk.npz");
    std::fs::write(
        &junk,
        b"PK\x03\x04 not really a zip at all, just some bytes",
    )
    .unwrap();
    for cmd in ["plan", "experts"] {
        let (t, _) = refused(&imported(&junk), &[cmd]);
        assert!(t.contains("junk.npz") && t.contains("spec.yaml:4:"), "{t}");
    }
    // A few KiB that declare 2 GB: refused before anything is inflated.
    let npy = NpyArray::f32(vec![4, 18], vec![0.0; 72]).to_npy_bytes();
    let mut zip = npz::write_zip(&[("observations.npy", &npy)]);
    let cd = zip.len() - 22 - (46 + "observations.npy".len());
    zip[cd + 24..cd + 28].copy_from_slice(&2_000_000_000u32.to_le_bytes());
    let bomb = d.path().join("bomb.npz");
    std::fs::write(&bomb, zip).unwrap();
    let (t, _) = refused(&imported(&bomb), &["experts"]);
    assert!(
        t.contains("bomb.npz") && t.contains("limit of 1073741824"),
        "{t}"
    );
}

#[test]
fn selections_and_job_counts_that_cannot_be_meant_are_refused() {
    let (t, _) = refused(GRID, &["plan", "--only", "seed=abc"]);
    assert!(
        t.contains("seed pattern `abc` is not a whole number"),
        "{t}"
    );
    let (t, _) = refused(GRID, &["run", "--only", "seed=abc"]);
    assert!(t.contains("not a whole number"), "{t}");
    for jobs in ["0", "100000", "many"] {
        let (t, d) = refused(GRID, &["run", "--jobs", jobs]);
        assert!(t.contains("from 1 to 1024"), "--jobs {jobs}: {t}");
        assert!(!d.path().join("x.db").exists());
        let (t, _) = refused(GRID, &["experts", "--jobs", jobs]);
        assert!(t.contains("from 1 to 1024"), "{t}");
    }
    let (t, _) = refused(GRID, &["plan", "--partition", "hash:0/2"]);
    assert!(
        t.contains("expected count:M/N, hash:M/N or cost:M/N"),
        "{t}"
    );
}

#[test]
fn a_closed_pipe_ends_plan_quietly() {
    let d = tempfile::tempdir().unwrap();
    // Enough runs that the plan is larger than a pipe's buffer.
    let seeds: Vec<String> = (1..=300).map(|s| s.to_string()).collect();
    let spec = write(
        d.path(),
        "spec.yaml",
        &GRID.replace("[1]", &format!("[{}]", seeds.join(", "))),
    );
    for json in [true, false] {
        let mut c = bin();
        c.args(["--db", d.path().join("x.db").to_str().unwrap(), "plan"]);
        c.arg(&spec);
        if json {
            c.arg("--json");
        }
        let mut child = c
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Read a little, as `head` does, then close the pipe.
        let mut out = child.stdout.take().unwrap();
        let mut first = [0u8; 64];
        out.read_exact(&mut first).unwrap();
        drop(out);
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let st = child.wait().unwrap();
        assert_eq!(st.code(), Some(0), "json {json}: {err}");
        assert!(err.is_empty(), "json {json}: {err}");
    }
}

#[test]
fn a_closed_pipe_ends_runs_summary_quietly_with_the_runs_stored() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "spec.yaml", GRID);
    let db = d.path().join("r.db");
    let mut child = bin()
        .args(["--db", db.to_str().unwrap(), "run"])
        .arg(&spec)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader is gone before the summary is written.
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(0), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    let s = mmicrl_bench::store::Store::open(&db).unwrap();
    let runs = s.experiment_runs("t").unwrap();
    assert!(!runs.is_empty() && runs.iter().all(|r| r.status == "done"));
}

#[test]
fn an_expert_that_cannot_see_a_far_goal_says_what_to_set() {
    // A corridor 99 steps long: at γ 0.7 the goal's reward is discounted to
    // about 5e-16 by the start, below the solver's tie margin.
    let d = tempfile::tempdir().unwrap();
    let body = |extra: &str| {
        format!("name: far\nseeds: [1]\nenvironments:\n  - gridworld: {{name: far, size: [1, 100], start: [0, 0], goal: [0, 99], unsafe: [[]]{extra}}}\nmethods: [b2cl]\n")
    };
    let spec = write(d.path(), "spec.yaml", &body(", horizon: 200"));
    let db = d.path().join("x.db");
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "experts",
        spec.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("never reaches the goal")
            && t.contains("99 steps")
            && t.contains("γ = 0.7")
            && t.contains("`expert_gamma` to about 0.96"),
        "{t}"
    );
    let spec = write(
        d.path(),
        "spec.yaml",
        &body(", horizon: 200, expert_gamma: 0.96"),
    );
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "experts",
        spec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The default horizon (100) is long enough; a shorter one says so.
    let spec = write(
        d.path(),
        "spec.yaml",
        &body(", expert_gamma: 0.96, horizon: 50"),
    );
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "experts",
        spec.to_str().unwrap(),
    ]);
    assert!(
        text(&o).contains("more than the horizon of 50")
            && text(&o).contains("`horizon` to at least 99"),
        "{}",
        text(&o)
    );
}
