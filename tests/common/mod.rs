//! Helpers shared by the integration tests that drive the real binary.
#![allow(dead_code)]

use mmicrl_bench::envs::mujoco::MujocoConfig;
use mmicrl_bench::envs::{Action, ActionSpace, EnvConfig};
use mmicrl_bench::experts::demos::{DemoSet, DemoTrajectory};
use mmicrl_bench::store::Store;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary, logging warnings and errors only.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mmicrl-bench"));
    c.env("MMICRL_LOG", "warn");
    c
}

/// Runs the binary to completion.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Stdout then stderr, as text.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Writes `body` as `spec.yaml` in `dir`.
pub fn write_spec(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("spec.yaml");
    std::fs::write(&p, body).unwrap();
    p
}

/// A file of the repository.
pub fn repo_file(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Writes `n` short demonstrations per agent type of `task` as a D4RL-style
/// .npz: random actions in the real environment, labelled by type in turn.
pub fn random_demos(dir: &Path, task: &str, per_type: usize, horizon: usize) -> PathBuf {
    random_demos_with(dir, task, per_type, horizon, true)
}

/// [`random_demos`], with or without the `agent_type` array.
pub fn random_demos_with(
    dir: &Path,
    task: &str,
    per_type: usize,
    horizon: usize,
    labelled: bool,
) -> PathBuf {
    let set = random_demo_set(
        MujocoConfig::new(task).unwrap(),
        per_type,
        horizon,
        labelled,
    );
    let p = dir.join(format!("{task}.npz"));
    std::fs::write(&p, set.to_bytes().unwrap()).unwrap();
    p
}

/// The trajectories of [`random_demos`] in an environment configured as `cfg`.
pub fn random_demo_set(
    cfg: MujocoConfig,
    per_type: usize,
    horizon: usize,
    labelled: bool,
) -> DemoSet {
    use rand::{Rng, SeedableRng};
    let task = cfg.task.clone();
    let mut env = EnvConfig::Mujoco(cfg).make().unwrap();
    let ActionSpace::Box { low, high } = env.action_space() else {
        panic!("continuous")
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut trajectories, mut labels) = (Vec::new(), Vec::new());
    for i in 0..2 * per_type {
        let mut obs = env.reset(i as u64);
        let mut t = DemoTrajectory {
            obs: vec![],
            actions: vec![],
            rewards: vec![],
            terminated: false,
        };
        for _ in 0..horizon {
            let a: Vec<f64> = low
                .iter()
                .zip(&high)
                .map(|(l, h)| rng.gen_range(*l..*h))
                .collect();
            t.obs.extend(obs.iter().map(|&v| v as f32));
            t.actions.extend(a.iter().map(|&v| v as f32));
            let s = env.step(&Action::Continuous(a));
            t.rewards.push(s.reward as f32);
            obs = s.obs;
            if s.done {
                t.terminated = !s.truncated;
                break;
            }
        }
        trajectories.push(t);
        labels.push(i % 2);
    }
    DemoSet {
        obs_dim: env.obs_dim(),
        act_dim: low.len(),
        trajectories,
        labels: labelled.then_some(labels),
        source: format!("random {task}"),
    }
}

/// Every metric of every run of `experiment`, keyed by run id.
pub fn all_metrics(db: &Path, experiment: &str) -> BTreeMap<String, Vec<(i64, String, u64)>> {
    let s = Store::open_read_only(db).unwrap();
    s.experiment_runs(experiment)
        .unwrap()
        .into_iter()
        .map(|r| {
            let m = s
                .run_metrics(&r.run_id)
                .unwrap()
                .into_iter()
                .map(|(i, n, v)| (i, n, v.to_bits()))
                .collect();
            (r.run_id, m)
        })
        .collect()
}

/// Every shipped spec (`experiments/` and `experiments/studies/`), sorted,
/// with each one that reads `data/driving/` (which `make driving-data`
/// writes, and a study's second recording) replaced by a copy in `dir` that
/// reads the same recordings freshly written there. Each comes with its
/// path in the repository.
pub fn shipped_specs(dir: &Path) -> Vec<(String, PathBuf)> {
    let root = repo_file("experiments");
    let mut specs: Vec<PathBuf> = [root.clone(), root.join("studies")]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    specs.sort();
    assert!(specs.len() >= 10, "{specs:?}");
    let data = dir.join("driving-data");
    // The default data's two recordings, and the held-out one of the collision study.
    for (seed, recording) in [("0", "01"), ("1", "02"), ("2", "03")] {
        let o = run(&[
            "driving-data",
            data.to_str().unwrap(),
            "--seed",
            seed,
            "--recording",
            recording,
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let copies = dir.join("driving-specs");
    std::fs::create_dir_all(&copies).unwrap();
    let mut out = Vec::new();
    for mut s in specs {
        let rel = s.strip_prefix(repo_file("")).unwrap().display().to_string();
        let body = std::fs::read_to_string(&s).unwrap();
        if !body.contains("data/driving") {
            out.push((rel, s));
            continue;
        }
        let body = body
            .replace("../../data/driving", data.to_str().unwrap())
            .replace("../data/driving", data.to_str().unwrap());
        assert!(!body.contains("data/driving,"), "{body}");
        let copy = copies.join(s.file_name().unwrap());
        std::fs::write(&copy, body).unwrap();
        s = copy;
        out.push((rel, s));
    }
    out
}
