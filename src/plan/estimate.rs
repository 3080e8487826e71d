//! The cost model: a run's estimated core-seconds, from the work its config
//! implies times the rates that `bench` measured (`bench --save-rates FILE`;
//! the built-in rates, `rates.json` beside this file, come from such a run
//! and say which). `plan --estimate` prints the totals; `--partition
//! cost:M/N` balances shares with it.
//!
//! A continuous run's outer iteration trains each code's policy for
//! `forward_steps` (rounded up to whole rollouts of `n_steps` × `n_envs`, as
//! PPO collects them) and samples `sample_rollouts` nominal episodes and
//! `episodes_per_type` evaluation episodes per type of `horizon` steps. The
//! first are timed at the task's measured training rate, the others at its
//! measured single-environment stepping rate. The networks' work is priced
//! apart ([`network_work`]): φ's full-batch epochs and the identifier's
//! epochs, in rows × weights, at the plain-Rust MLP's measured training
//! rate, and φ's cost of every forward-agent step and the identifier's
//! scoring at its forward rate. Row counts take every trajectory at its full
//! horizon and every epoch as run (MEICRL's early stop can end them sooner),
//! so the networks' part errs high. A Gridworld run costs the measured
//! seconds per outer iteration.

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
    /// What φ sees on the task: observation plus action dims.
    pub inputs: usize,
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
    /// The plain-Rust MLP's training step (forward, backward and Adam),
    /// rows × weights per second on one core.
    pub network_train_per_s: f64,
    /// Its forward pass alone, rows × weights per second on one core.
    pub network_forward_per_s: f64,
}

/// A rates file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RatesError {
    /// The file at `path` is not rates, for reason `why`.
    #[error("{path}: {why} (expected the JSON that `mmicrl-bench bench --save-rates FILE` writes: {{\"source\", \"mujoco\": {{TASK: {{\"train_steps_per_s\", \"rollout_steps_per_s\", \"inputs\"}}}}, \"gridworld_seconds_per_iteration\", \"network_train_per_s\", \"network_forward_per_s\"}})")]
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
        for (name, x) in [
            (
                "gridworld_seconds_per_iteration",
                r.gridworld_seconds_per_iteration,
            ),
            ("network_train_per_s", r.network_train_per_s),
            ("network_forward_per_s", r.network_forward_per_s),
        ] {
            if !positive(x) {
                return Err(bad(format!("{name} must be positive")));
            }
        }
        for (task, t) in &r.mujoco {
            if !positive(t.train_steps_per_s) || !positive(t.rollout_steps_per_s) || t.inputs == 0 {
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

/// A run's network work, in rows × weights (one multiply-add per weight and
/// row, biases left out).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NetworkWork {
    /// Training steps: φ's full-batch epochs and the identifier's epochs.
    pub train: f64,
    /// Forward passes alone: φ's cost of every forward-agent step, and the
    /// identifier's scores of the experts and the nominal steps.
    pub forward: f64,
}

/// Weights of a dense network of these widths, input first (the unit of
/// the network rates, per row).
pub fn weights(widths: &[usize]) -> f64 {
    widths.windows(2).map(|w| (w[0] * w[1]) as f64).sum()
}

/// The network work of continuous run `c` whose φ sees `inputs` dims (zero
/// for a Gridworld run: its measured rate covers its networks).
pub fn network_work(c: &RunConfig, inputs: usize) -> NetworkWork {
    let horizon = match &c.env {
        EnvConfig::Mujoco(m) => m.horizon,
        EnvConfig::Driving(d) => d.horizon,
        EnvConfig::Gridworld(_) => return NetworkWork::default(),
    } as f64;
    let p = &c.method.params;
    if p.continuous.is_none() {
        return NetworkWork::default();
    }
    let n_types = c.env.n_types();
    let n_codes = if p.multi.is_some() { n_types } else { 1 };
    let expert = (c.expert_rollouts as f64) * horizon;
    let nominal = p.sample_rollouts as f64 * horizon;
    let phi_w = weights(&[&[inputs][..], &p.constraint.hidden, &[1]].concat());
    let (replay, negatives) = p
        .multi
        .as_ref()
        .map_or((0, 0.0), |m| (m.nominal_replay, m.expert_negatives));
    let mut w = NetworkWork::default();
    for it in 0..p.iterations as usize {
        // Each code's own experts and nominal sets; with negatives, every
        // other code's experts too.
        let sets = (it.min(replay) + 1) as f64;
        let others = if negatives > 0.0 {
            (n_codes - 1) as f64
        } else {
            0.0
        };
        let phi_rows = expert * (1.0 + others) + nominal * sets;
        w.train += p.constraint.epochs as f64 * phi_rows * phi_w;
    }
    w.forward += steps(c).train as f64 * phi_w;
    if let Some(m) = &p.multi {
        let id_rows = nominal
            + match m.identifier_data {
                crate::methods::kit::identify::IdentifierData::Nominal => 0.0,
                crate::methods::kit::identify::IdentifierData::WithExperts => expert,
            };
        let (epochs, id_w) = if let Some(d) = &m.density {
            let spec = crate::nn::CfdeSpec {
                dim: inputs,
                n_codes,
                hidden: d.hidden.clone(),
                blocks: d.blocks,
            };
            (d.epochs, spec.num_params() as f64)
        } else if let Some(q) = &m.classifier {
            let widths = [&[inputs][..], &q.hidden, &[n_codes]].concat();
            (q.epochs, weights(&widths))
        } else {
            (0, 0.0)
        };
        let its = p.iterations as f64;
        w.train += its * epochs as f64 * id_rows * id_w;
        // Scores of every expert and nominal step under every code.
        w.forward += its * (expert + nominal) * n_codes as f64 * id_w;
    }
    w
}

/// Estimated core-seconds of `c` under `rates`; `None` for a continuous task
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
            let n = network_work(c, r.inputs);
            Some(
                s.train as f64 / r.train_steps_per_s
                    + s.rollout as f64 / r.rollout_steps_per_s
                    + n.train / rates.network_train_per_s
                    + n.forward / rates.network_forward_per_s,
            )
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
            "{\"source\": \"x\", \"mujoco\": {}, \"gridworld_seconds_per_iteration\": 0, \"network_train_per_s\": 1, \"network_forward_per_s\": 1}",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("r.json") && e.contains("must be positive") && e.contains("--save-rates"),
            "{e}"
        );
        assert!(Rates::parse("r.json", "[]").is_err());
        // A file of the former form, without the network rates, names them.
        let e = Rates::parse(
            "r.json",
            "{\"source\": \"x\", \"mujoco\": {}, \"gridworld_seconds_per_iteration\": 1}",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("network_train_per_s"), "{e}");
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

    /// The first run of a spec of one method on Blocked Half-Cheetah.
    fn cheetah(method: &str) -> RunConfig {
        let text = format!(
            "name: n\nseeds: [1]\nenvironments: [{{mujoco: {{task: blocked-half-cheetah}}}}]\nmethods: [{method}]\n"
        );
        let spec = crate::spec::Spec::parse(std::path::Path::new("n.yaml"), text).unwrap();
        super::super::expand(&spec).unwrap().runs.remove(0).config
    }

    #[test]
    fn network_work_is_phis_and_the_identifiers_rows_times_weights() {
        let d = 24;
        // MEICRL: one φ on every expert and nominal step, every epoch.
        let c = cheetah("meicrl");
        let p = &c.method.params;
        let h = &p.constraint.hidden;
        let mut phi_w = (d * h[0]) as f64;
        for w in h.windows(2) {
            phi_w += (w[0] * w[1]) as f64;
        }
        phi_w += *h.last().unwrap() as f64;
        let horizon = match &c.env {
            EnvConfig::Mujoco(m) => m.horizon as f64,
            _ => unreachable!(),
        };
        let rows = (c.expert_rollouts + p.sample_rollouts) as f64 * horizon;
        let w = network_work(&c, d);
        let want = p.iterations as f64 * p.constraint.epochs as f64 * rows * phi_w;
        assert_eq!(w.train, want);
        assert_eq!(w.forward, steps(&c).train as f64 * phi_w);
        // MMICRL: two φs, each also on the other code's experts when the
        // expert negatives weigh, and the CFDE's epochs on the nominal steps.
        let c = cheetah("mmicrl");
        let p = &c.method.params;
        let m = p.multi.as_ref().unwrap();
        let dens = m.density.as_ref().unwrap();
        let cfde = crate::nn::CfdeSpec {
            dim: d,
            n_codes: 2,
            hidden: dens.hidden.clone(),
            blocks: dens.blocks,
        }
        .num_params() as f64;
        let (e, n) = (
            c.expert_rollouts as f64 * horizon,
            p.sample_rollouts as f64 * horizon,
        );
        let others = if m.expert_negatives > 0.0 { e } else { 0.0 };
        assert_eq!(m.nominal_replay, 0);
        let its = p.iterations as f64;
        let want = its * p.constraint.epochs as f64 * (e + others + n) * phi_w
            + its * dens.epochs as f64 * n * cfde;
        let w = network_work(&c, d);
        assert!((w.train - want).abs() <= 1e-9 * want, "{} {want}", w.train);
        // A priced run costs more than its environment steps alone.
        let r = Rates::builtin();
        let t = &r.mujoco["blocked-half-cheetah"];
        let s = steps(&c);
        let bare = s.train as f64 / t.train_steps_per_s + s.rollout as f64 / t.rollout_steps_per_s;
        assert!(core_seconds(&c, &r).unwrap() > bare);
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
