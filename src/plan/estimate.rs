//! The cost model: a run's estimated core-seconds, from the environment
//! steps its config implies times a per-environment rate that `bench`
//! measured (`bench --save-rates FILE`; the built-in rates, `rates.json`
//! beside this file, come from such a run and say which). `plan --estimate`
//! prints the totals; `--partition cost:M/N` balances shares with it.
//!
//! A MuJoCo run's outer iteration trains each code's policy for
//! `forward_steps` (rounded up to whole rollouts of `n_steps` × `n_envs`, as
//! PPO collects them) and samples `sample_rollouts` nominal episodes and
//! `episodes_per_type` evaluation episodes per type of `horizon` steps. The
//! first are timed at the measured training rate, the others at the
//! measured single-environment stepping rate. φ's and the identifier's
//! training are not modelled (the rates include no such work), so estimates
//! err low for methods whose networks train long. A Gridworld run costs the
//! measured seconds per outer iteration.

use super::RunConfig;
use crate::envs::EnvConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Rates of one MuJoCo task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskRate {
    /// PPO-Lagrangian training, environment steps per second on one core.
    pub train_steps_per_s: f64,
    /// Stepping one environment with no learning, steps per second.
    pub rollout_steps_per_s: f64,
}

/// The measured rates a cost estimate uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Where the numbers come from (command, machine, date).
    pub source: String,
    /// Per continuous task (and `driving`), its measured step rates.
    pub mujoco: BTreeMap<String, TaskRate>,
    /// A Gridworld outer iteration, seconds on one core (mean over methods).
    pub gridworld_seconds_per_iteration: f64,
}

/// A rates file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RatesError {
    /// The file at `path` is not rates, for reason `why`.
    #[error("{path}: {why} (expected the JSON that `mmicrl-bench bench --save-rates FILE` writes: {{\"source\", \"mujoco\": {{TASK: {{\"train_steps_per_s\", \"rollout_steps_per_s\"}}}}, \"gridworld_seconds_per_iteration\"}})")]
    Bad {
        /// The file.
        path: String,
        /// What is wrong with it.
        why: String,
    },
}

impl Rates {
    /// The rates committed with the code (see `source` for their bench run).
    pub fn builtin() -> Rates {
        Rates::parse("<built-in rates>", include_str!("rates.json"))
            .expect("the committed rates parse")
    }

    /// Parses rates JSON read from `path` (the path is only used in messages).
    pub fn parse(path: &str, text: &str) -> Result<Rates, RatesError> {
        let bad = |why: String| RatesError::Bad {
            path: path.to_string(),
            why,
        };
        let r: Rates = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(r.gridworld_seconds_per_iteration) {
            return Err(bad(
                "gridworld_seconds_per_iteration must be positive".into()
            ));
        }
        for (task, t) in &r.mujoco {
            if !positive(t.train_steps_per_s) || !positive(t.rollout_steps_per_s) {
                return Err(bad(format!("the rates of `{task}` must be positive")));
            }
        }
        Ok(r)
    }
}

/// A run's environment steps, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Steps {
    /// Steps PPO-Lagrangian trains on.
    pub train: u64,
    /// Steps of nominal sampling and evaluation.
    pub rollout: u64,
}

/// The steps `c` will take (zero for a Gridworld run: it is priced per iteration).
pub fn steps(c: &RunConfig) -> Steps {
    let horizon = match &c.env {
        EnvConfig::Mujoco(m) => m.horizon,
        EnvConfig::Driving(d) => d.horizon,
        EnvConfig::Gridworld(_) => return Steps::default(),
    };
    let p = &c.method.params;
    let Some(cp) = &p.continuous else {
        return Steps::default();
    };
    let iterations = p.iterations as u64;
    let n_types = c.env.n_types() as u64;
    let n_codes = if p.multi.is_some() { n_types } else { 1 };
    let chunk = (cp.ppo.n_steps * cp.n_envs).max(1) as u64;
    let per_code = cp.forward_steps.div_ceil(chunk) * chunk;
    let episodes = p.sample_rollouts as u64 + c.eval.episodes_per_type as u64 * n_types;
    Steps {
        train: iterations * n_codes * per_code,
        rollout: iterations * episodes * horizon as u64,
    }
}

/// Estimated core-seconds of `c` under `rates`; `None` for a MuJoCo task
/// the rates do not cover.
pub fn core_seconds(c: &RunConfig, rates: &Rates) -> Option<f64> {
    match &c.env {
        EnvConfig::Gridworld(_) => {
            Some(c.method.params.iterations as f64 * rates.gridworld_seconds_per_iteration)
        }
        EnvConfig::Mujoco(_) | EnvConfig::Driving(_) => {
            let task = crate::methods::kit::mujoco_defaults::Task::of(&c.env).ok()?;
            let r = rates.mujoco.get(task.name())?;
            let s = steps(c);
            Some(s.train as f64 / r.train_steps_per_s + s.rollout as f64 / r.rollout_steps_per_s)
        }
    }
}

/// Greedy bin-packing (longest first onto the least loaded share, ties by
/// run id and by share index): the share (0-based) of each of `costs`,
/// given as (run id, cost), of `n` shares. Deterministic for given costs.
pub fn pack(costs: &[(&str, f64)], n: usize) -> Vec<usize> {
    let n = n.max(1);
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| {
        costs[b]
            .1
            .total_cmp(&costs[a].1)
            .then_with(|| costs[a].0.cmp(costs[b].0))
    });
    let mut load = vec![0.0f64; n];
    let mut share = vec![0; costs.len()];
    for i in order {
        let k = (0..n)
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .unwrap_or(0);
        load[k] += costs[i].1;
        share[i] = k;
    }
    share
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_balances_and_covers() {
        let costs = [("a", 5.0), ("b", 4.0), ("c", 3.0), ("d", 3.0), ("e", 3.0)];
        let s = pack(&costs, 2);
        let load = |k| {
            costs
                .iter()
                .zip(&s)
                .filter(|(_, &x)| x == k)
                .map(|(c, _)| c.1)
                .sum::<f64>()
        };
        // LPT: a→0, b→1, c→1 (4<5), d→0 (7<8), e→1: 8 and 10.
        assert_eq!(s, vec![0, 1, 1, 0, 1]);
        assert_eq!((load(0), load(1)), (8.0, 10.0));
        assert_eq!(pack(&costs, 1), vec![0; 5]);
    }

    #[test]
    fn bad_rates_name_the_file_and_the_form() {
        let e = Rates::parse(
            "r.json",
            "{\"source\": \"x\", \"mujoco\": {}, \"gridworld_seconds_per_iteration\": 0}",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("r.json") && e.contains("must be positive") && e.contains("--save-rates"),
            "{e}"
        );
        assert!(Rates::parse("r.json", "[]").is_err());
    }

    #[test]
    fn train_steps_are_the_steps_the_committed_sweep_took() {
        // Every run of one committed sweep store, from its stored config:
        // the model's training steps are its final `train/env_steps`.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("results/sweeps/mujoco/seed123.db");
        let store = crate::store::Store::open_snapshot(&path).unwrap();
        let runs = store.experiment_runs("mujoco").unwrap();
        assert_eq!(runs.len(), 24);
        for r in &runs {
            let c: RunConfig = serde_json::from_str(&r.config_json).unwrap();
            let took = store
                .run_metrics(&r.run_id)
                .unwrap()
                .into_iter()
                .filter(|(_, n, _)| n == "train/env_steps")
                .map(|(_, _, v)| v as u64)
                .max()
                .unwrap();
            let s = steps(&c);
            assert_eq!(s.train, took, "{} {}", r.env, r.method);
            assert!(s.rollout > 0 && s.rollout < s.train, "{s:?}");
        }
    }

    #[test]
    fn builtin_rates_cover_every_mujoco_task() {
        let r = Rates::builtin();
        for t in [
            "blocked-half-cheetah",
            "blocked-ant",
            "blocked-swimmer",
            "blocked-walker",
            "blocked-point",
        ] {
            assert!(r.mujoco.contains_key(t), "{t}");
        }
    }
}
