//! `mmicrl-bench slurm` against a real single-node Slurm: the one that
//! `scripts/slurm-up.sh` installs and starts (CI's `.ci/run` runs it as root
//! before `make test`). Without a cluster these tests fail and say how to
//! start one. They take turns (one lock), since they share the cluster's CPUs.

mod common;

use common::{bin, random_demos, run, text};
use mmicrl_bench::store::Store;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static CLUSTER: Mutex<()> = Mutex::new(());

/// `slurm ... --submit`: the jobs inherit its environment, and log at info.
fn submit(args: &[&str]) -> Output {
    bin()
        .env("MMICRL_LOG", "info")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn sh(cmd: &str, args: &[&str]) -> String {
    let o = Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{cmd}: {e}"));
    assert!(o.status.success(), "{cmd} {args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// What `sinfo` says of the node: its state lines, or why it did not answer.
fn node_state() -> Result<String, String> {
    let o = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map_err(|e| format!("sinfo: {e}"))?;
    let out = String::from_utf8_lossy(&o.stdout).trim().to_string();
    if o.status.success() {
        Ok(out)
    } else {
        Err(format!(
            "{out} {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ))
    }
}

/// Whether a node in `state` takes jobs. A node that is finishing a job
/// (`completing`) takes the next one once it is done; a trailing flag such
/// as `*` (not responding) or `~` (powered down) rules it out.
fn usable(state: &str) -> bool {
    ["idle", "mixed", "allocated", "completing"].contains(&state.trim())
}

/// Takes the cluster for one test, after checking that it answers. A busy
/// controller can miss one `sinfo`, and a node can be between jobs, so it
/// asks for up to a minute before it gives up.
fn cluster() -> std::sync::MutexGuard<'static, ()> {
    let guard = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let t0 = Instant::now();
    let mut last = node_state();
    while !last.as_ref().is_ok_and(|s| s.lines().any(usable)) && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(Duration::from_millis(500));
        last = node_state();
    }
    assert!(
        last.as_ref().is_ok_and(|s| s.lines().any(usable)),
        "no Slurm cluster answers `sinfo` with a node that takes jobs (last answer: {last:?}). These tests \
         need a running single-node Slurm: start one with `sudo scripts/slurm-up.sh` (it installs Debian's \
         slurm-wlm and munge with apt-get and starts munged, slurmctld and slurmd with a generated \
         slurm.conf); CI's .ci/run does this before `make test`"
    );
    guard
}

/// Cancels a folder's jobs when the test ends, passed or failed, so that a
/// failing test leaves nothing queued (a held merge job, say).
struct CancelOnDrop(PathBuf);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        let Ok(text) = std::fs::read_to_string(self.0.join("slurm.json")) else {
            return;
        };
        let m: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        let mut ids = Vec::new();
        for s in m["submissions"].as_array().into_iter().flatten() {
            for k in ["experts", "runs", "merge"] {
                if let Some(id) = s[k].as_str() {
                    ids.push(id.to_string());
                }
            }
        }
        if !ids.is_empty() {
            let _ = Command::new("scancel").args(&ids).status();
        }
    }
}

/// The state of job `id` (`123` or an array task `123_4`).
fn state(id: &str) -> String {
    let out = sh("scontrol", &["show", "job", "-o", id]);
    out.split_whitespace()
        .find_map(|w| w.strip_prefix("JobState="))
        .unwrap_or("UNKNOWN")
        .to_string()
}

/// Waits (at most `secs`) until job `id` has ended; returns its final state.
fn wait_ended(id: &str, secs: u64) -> String {
    let t0 = Instant::now();
    loop {
        let s = state(id);
        if ![
            "PENDING",
            "RUNNING",
            "CONFIGURING",
            "COMPLETING",
            "REQUEUED",
            "RESIZING",
            "SUSPENDED",
        ]
        .contains(&s.as_str())
        {
            return s;
        }
        assert!(
            t0.elapsed().as_secs() < secs,
            "job {id} still {s} after {secs} s:\n{}",
            sh("squeue", &[])
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("slurm.json")).unwrap()).unwrap()
}

fn logs(dir: &Path) -> String {
    let mut all = String::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("logs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for f in files {
        all += &format!(
            "== {}\n{}",
            f.display(),
            std::fs::read_to_string(&f).unwrap_or_default()
        );
    }
    all
}

/// Every run's metrics and final evaluations, by run id: what must be
/// identical, bit for bit, between two stores.
type Numbers = Vec<(String, Vec<(i64, String, f64)>)>;

fn numbers(db: &Path, experiment: &str) -> (Numbers, Vec<String>) {
    let s = Store::open(db).unwrap();
    let runs = s.experiment_runs(experiment).unwrap();
    let mut out: Numbers = runs
        .iter()
        .map(|r| (r.run_id.clone(), s.run_metrics(&r.run_id).unwrap()))
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    let mut evals: Vec<String> = s
        .final_evals(experiment)
        .unwrap()
        .iter()
        .map(|e| format!("{e:?}"))
        .collect();
    evals.sort();
    (out, evals)
}

fn assert_same_numbers(a: &Path, b: &Path, experiment: &str) {
    let (ma, ea) = numbers(a, experiment);
    let (mb, eb) = numbers(b, experiment);
    assert_eq!(ma.len(), mb.len());
    for ((ia, xa), (ib, xb)) in ma.iter().zip(&mb) {
        assert_eq!(ia, ib);
        assert!(!xa.is_empty(), "run {ia} has no metrics");
        assert_eq!(xa.len(), xb.len(), "run {ia}");
        for (p, q) in xa.iter().zip(xb) {
            assert!(
                p.0 == q.0 && p.1 == q.1 && p.2.to_bits() == q.2.to_bits(),
                "run {ia}: {p:?} against {q:?}"
            );
        }
    }
    assert_eq!(ea, eb, "final evaluations differ");
}

/// Every run of the store done exactly once, and how many there are.
fn assert_each_done_once(db: &Path, experiment: &str, want: usize) {
    let s = Store::open(db).unwrap();
    let runs = s.experiment_runs(experiment).unwrap();
    let mut ids: Vec<&str> = runs.iter().map(|r| r.run_id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), want, "{runs:?}");
    assert_eq!(runs.len(), want, "{runs:?}");
    assert!(runs.iter().all(|r| r.status == "done"), "{runs:?}");
}

#[test]
fn a_gridworld_sweep_over_four_array_tasks_merges_to_what_one_run_gives() {
    let _c = cluster();
    let t0 = Instant::now();
    let d = tempfile::tempdir().unwrap();
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny.yaml");
    let spec_s = spec.to_str().unwrap();
    let plain = d.path().join("plain.db");
    let o = run(&[
        "--db",
        plain.to_str().unwrap(),
        "run",
        spec_s,
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));

    let sub = d.path().join("sub");
    let _jobs = CancelOnDrop(sub.clone());
    let o = submit(&[
        "slurm",
        spec_s,
        "--out",
        sub.to_str().unwrap(),
        "--tasks",
        "4",
        "--balance",
        "hash",
        "--cpus-per-task",
        "1",
        "--time",
        "00:10:00",
        "--submit",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("4 array tasks of 1 CPUs (hash:K/4)"),
        "{}",
        text(&o)
    );
    let m = manifest(&sub);
    let (runs, merge) = (
        m["submissions"][0]["runs"].as_str().unwrap().to_string(),
        m["submissions"][0]["merge"].as_str().unwrap().to_string(),
    );
    assert_eq!(wait_ended(&merge, 300), "COMPLETED", "{}", logs(&sub));
    for k in 1..=4 {
        assert_eq!(state(&format!("{runs}_{k}")), "COMPLETED", "{}", logs(&sub));
    }
    // Every run in merged.db once, with a plain run's numbers bit for bit,
    // and a shard of each task (empty shares included).
    let merged = sub.join("merged.db");
    assert_each_done_once(&merged, "tiny", 8);
    assert_same_numbers(&merged, &plain, "tiny");
    let shards: usize = (1..=4)
        .map(|k| {
            Store::open(&sub.join(format!("shards/{k}.db")))
                .unwrap()
                .experiment_runs("tiny")
                .unwrap()
                .len()
        })
        .sum();
    assert_eq!(shards, 4 * 8, "each shard registers the whole plan");
    assert!(sub.join("report/table.md").is_file(), "{}", logs(&sub));
    let o = run(&["status", sub.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("8 of 8 runs done in the shards; tasks with work left: none"),
        "{t}"
    );
    assert!(t.contains("merged.db: 8 of 8 runs done"), "{t}");
    // A batch log is no terminal: it gets one plain line per iteration.
    let l = logs(&sub);
    assert!(
        l.contains(": iteration 1/3 (") && l.contains(": done ("),
        "{l}"
    );
    eprintln!(
        "gridworld sweep on slurm: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// The pid of the `run` process of array task `k` of folder `sub` (not its
/// `srun`): the one whose program is the folder's binary.
fn run_pid(sub: &Path, k: usize) -> Option<u32> {
    let bin = sub.join("bin/mmicrl-bench").display().to_string();
    let shard = format!("shards/{k}.db");
    for e in std::fs::read_dir("/proc").ok()? {
        let e = e.ok()?;
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(raw) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = raw
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).to_string())
            .collect();
        if args.first() == Some(&bin)
            && args.iter().any(|a| a.ends_with(&shard))
            && args.iter().any(|a| a == "run")
        {
            return Some(pid);
        }
    }
    None
}

/// The started run of shard `k` as its store has it.
#[derive(Debug)]
struct ShardRun {
    status: String,
    error: Option<String>,
    attempts: i64,
    /// The kept checkpoint's iteration.
    checkpoint: Option<i64>,
    /// Checkpoints written over every attempt.
    written: i64,
}

fn shard_run(sub: &Path, k: usize) -> Option<ShardRun> {
    let s = Store::open(&sub.join(format!("shards/{k}.db"))).ok()?;
    let runs = s.experiment_runs("preempt").ok()?;
    let r = runs.iter().find(|r| r.status != "queued")?;
    let st = s.run_states().ok()?.remove(&r.run_id)?;
    let written = s
        .checkpoints_written()
        .ok()?
        .get(&r.run_id)
        .copied()
        .unwrap_or(0);
    Some(ShardRun {
        status: st.status,
        error: st.error,
        attempts: st.attempts,
        checkpoint: st.checkpoint.map(|c| c.0),
        written,
    })
}

/// Outer iterations of the Blocked Point runs of [`point_spec`].
const ITERATIONS: i64 = 4;

/// A spec of short Blocked Point MMICRL runs (seconds per iteration in a
/// debug build), one per seed, on imported random demonstrations.
fn point_spec(dir: &Path, seeds: &str) -> PathBuf {
    let npz = random_demos(dir, "blocked-point", 3, 30);
    let spec = dir.join("spec.yaml");
    std::fs::write(
        &spec,
        format!(
            "name: preempt\nseeds: {seeds}\nexpert_rollouts: 6\neval_episodes: 2\nenvironments:\n  - mujoco: {{task: blocked-point, horizon: 30, demos: {}}}\nmethods:\n  - {{method: mmicrl, iterations: {ITERATIONS}, forward_steps: 2000, forward_rollout: 30, forward_envs: 2, sample_rollouts: 4, epochs: 5, density_epochs: 2}}\n",
            npz.display()
        ),
    )
    .unwrap();
    spec
}

/// Waits (at most `secs`) until the run of each shard of `tasks` is running
/// with a checkpoint kept.
fn wait_mid_run(sub: &Path, tasks: &[usize], secs: u64) {
    let t = Instant::now();
    loop {
        let mid = tasks.iter().all(|&k| {
            shard_run(sub, k)
                .is_some_and(|r| r.status == "running" && r.checkpoint.is_some_and(|i| i >= 1))
        });
        if mid {
            return;
        }
        assert!(
            t.elapsed().as_secs() < secs,
            "no checkpoint seen in time:\n{}",
            logs(sub)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_task_warned_by_usr1_requeues_itself_and_resumes_to_an_uninterrupted_runs_numbers() {
    let _c = cluster();
    let t0 = Instant::now();
    let d = tempfile::tempdir().unwrap();
    let spec = point_spec(d.path(), "[3]");
    let spec_s = spec.to_str().unwrap();
    let plain = d.path().join("plain.db");
    let o = run(&["--db", plain.to_str().unwrap(), "run", spec_s]);
    assert!(o.status.success(), "{}", text(&o));
    let sub = d.path().join("sub");
    let _jobs = CancelOnDrop(sub.clone());
    let o = submit(&[
        "slurm",
        spec_s,
        "--out",
        sub.to_str().unwrap(),
        "--tasks",
        "1",
        "--cpus-per-task",
        "1",
        "--submit",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let m = manifest(&sub);
    let (runs, merge) = (
        m["submissions"][0]["runs"].as_str().unwrap().to_string(),
        m["submissions"][0]["merge"].as_str().unwrap().to_string(),
    );
    let task = format!("{runs}_1");
    sh("scontrol", &["hold", &merge]);
    wait_mid_run(&sub, &[1], 240);
    // What --signal=USR1@120 sends ahead of the time limit: the run stops in
    // order (exit 138) and the task's script requeues it.
    sh("scancel", &["--signal=USR1", &task]);
    let t = Instant::now();
    while !(state(&task) == "PENDING" && shard_run(&sub, 1).is_some_and(|r| r.status != "running"))
    {
        assert!(
            t.elapsed().as_secs() < 120,
            "{} {}",
            state(&task),
            logs(&sub)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let r = shard_run(&sub, 1).unwrap();
    assert_eq!(r.error.as_deref(), Some("interrupted by SIGUSR1"), "{r:?}");
    assert!(r.checkpoint.is_some(), "{r:?}");
    // Slurm starts it again once the killed attempt's credential expires
    // (slurm-up.sh's cred_expire, 15 s; 120 s by default).
    sh("scontrol", &["release", &merge]);
    assert_eq!(wait_ended(&merge, 300), "COMPLETED", "{}", logs(&sub));
    assert_eq!(state(&task), "COMPLETED", "{}", logs(&sub));
    let merged = sub.join("merged.db");
    assert_each_done_once(&merged, "preempt", 1);
    assert_same_numbers(&merged, &plain, "preempt");
    let r = shard_run(&sub, 1).unwrap();
    assert_eq!(
        (r.status.as_str(), r.attempts, r.written),
        ("done", 2, ITERATIONS - 1),
        "{r:?}"
    );
    let l = logs(&sub);
    assert!(
        l.contains("run exited 138") && l.contains("attempt 1"),
        "{l}"
    );
    eprintln!(
        "usr1 self-requeue test on slurm: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn preempted_and_killed_array_tasks_resume_to_an_uninterrupted_runs_numbers() {
    let _c = cluster();
    let t0 = Instant::now();
    let d = tempfile::tempdir().unwrap();
    // Two Blocked Point runs, a few seconds per iteration; one per array task.
    let spec = point_spec(d.path(), "[1, 2]");
    let spec_s = spec.to_str().unwrap();
    let plain = d.path().join("plain.db");
    let o = run(&[
        "--db",
        plain.to_str().unwrap(),
        "run",
        spec_s,
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let plain_s = t0.elapsed().as_secs_f64();

    let sub = d.path().join("sub");
    let _jobs = CancelOnDrop(sub.clone());
    let o = submit(&[
        "slurm",
        spec_s,
        "--out",
        sub.to_str().unwrap(),
        "--tasks",
        "2",
        "--balance",
        "cost",
        "--cpus-per-task",
        "1",
        "--submit",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let m = manifest(&sub);
    let (runs, merge) = (
        m["submissions"][0]["runs"].as_str().unwrap().to_string(),
        m["submissions"][0]["merge"].as_str().unwrap().to_string(),
    );
    // The merge waits until the test has requeued the preempted task.
    sh("scontrol", &["hold", &merge]);
    // Both tasks mid-run: a checkpoint kept, the run not done.
    wait_mid_run(&sub, &[1, 2], 240);
    // Task 1 is preempted (SIGTERM to its step); task 2's process dies (SIGKILL).
    sh("scancel", &["--signal=TERM", &format!("{runs}_1")]);
    let pid = run_pid(&sub, 2).expect("task 2's run process");
    sh("kill", &["-9", &pid.to_string()]);
    let (s1, s2) = (
        wait_ended(&format!("{runs}_1"), 120),
        wait_ended(&format!("{runs}_2"), 120),
    );
    assert!(
        s1 == "FAILED" && s2 == "FAILED",
        "{s1} {s2}\n{}",
        logs(&sub)
    );
    let r = shard_run(&sub, 1).unwrap();
    assert_eq!(
        (r.status.as_str(), r.error.as_deref()),
        ("interrupted", Some("interrupted by SIGTERM")),
        "{}",
        logs(&sub)
    );
    let stopped_after = r.checkpoint;
    assert!(
        stopped_after.is_some_and(|i| (1..ITERATIONS).contains(&i)),
        "{r:?}"
    );
    let r = shard_run(&sub, 2).unwrap();
    assert_eq!(
        r.status, "running",
        "a killed process leaves its row running"
    );
    assert!(r.checkpoint.is_some(), "and its checkpoint: {r:?}");
    let o = run(&["status", sub.to_str().unwrap()]);
    let t = text(&o);
    assert!(
        t.contains("running") && t.contains("after iteration") && t.contains("eval/"),
        "{t}"
    );

    // The preempted task is requeued (as Slurm does after preemption; no
    // 120 s requeue delay here); the dead one is resubmitted.
    sh("scontrol", &["requeue", &format!("{runs}_1")]);
    sh(
        "scontrol",
        &["update", &format!("JobId={runs}_1"), "StartTime=now"],
    );
    let o = submit(&["slurm", "--resubmit", sub.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("still queued or running in Slurm (left alone): tasks 1"),
        "{t}"
    );
    assert!(t.contains("resubmitted tasks 2:"), "{t}");
    // A job that Slurm preempts and requeues never ends, so the merge's
    // `afterany` waits for its next attempt. The stand-in here (TERM, then a
    // requeue by hand) ends it first, which can satisfy the dependency early:
    // the merge is released only once the requeued attempt has ended.
    assert_eq!(
        wait_ended(&format!("{runs}_1"), 300),
        "COMPLETED",
        "{}",
        logs(&sub)
    );
    sh("scontrol", &["release", &merge]);
    let m = manifest(&sub);
    let merge2 = m["submissions"][1]["merge"].as_str().unwrap().to_string();
    assert_eq!(wait_ended(&merge, 300), "COMPLETED", "{}", logs(&sub));
    assert_eq!(wait_ended(&merge2, 300), "COMPLETED", "{}", logs(&sub));

    let merged = sub.join("merged.db");
    assert_each_done_once(&merged, "preempt", 2);
    assert_same_numbers(&merged, &plain, "preempt");
    // Nothing lost, nothing done twice: each run wrote one checkpoint per
    // iteration but the last, over its two attempts.
    for k in 1..=2 {
        let r = shard_run(&sub, k).unwrap();
        assert_eq!(
            (r.status.as_str(), r.attempts, r.checkpoint),
            ("done", 2, None),
            "task {k}: {r:?}"
        );
        assert_eq!(
            r.written,
            ITERATIONS - 1,
            "task {k}: checkpoints written over both attempts: {r:?}"
        );
    }
    let l = logs(&sub);
    assert!(
        l.contains("attempt 1"),
        "the requeued task's log keeps both attempts:\n{l}"
    );
    eprintln!(
        "preemption and dead-task test on slurm: {:.1} s ({plain_s:.1} s of it the plain run)",
        t0.elapsed().as_secs_f64()
    );
}
