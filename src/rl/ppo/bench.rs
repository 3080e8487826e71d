//! Timings of PPO-Lagrangian's hot paths, for the `bench` subcommand.
//!
//! All at the Half-Cheetah shapes: 18-dim observations, 6-dim actions, one code,
//! [64, 64] Tanh networks, the default config. Each timing exists in a `_with`
//! form that picks the network backend, so both can be compared in one run;
//! the plain form uses the default backend.

use std::time::Instant;

use rand_chacha::rand_core::SeedableRng;

use super::{
    gaussian_log_prob, standard_normal, Buffer, CostFn, EpisodeStats, LearnStats, NetBackend,
    PpoConfig, PpoLagrangian, RlError, StepEnd, TrueCost,
};
use crate::envs::{Action, ActionSpace, Environment, Step};
use crate::seed::Rng;

/// Observation length of the benchmarks (Half-Cheetah's).
pub const BENCH_OBS_DIM: usize = 18;
/// Action length of the benchmarks (Half-Cheetah's).
pub const BENCH_ACT_DIM: usize = 6;

fn bench_agent(cfg: &PpoConfig) -> Result<PpoLagrangian, RlError> {
    PpoLagrangian::new(
        cfg,
        BENCH_OBS_DIM,
        BENCH_ACT_DIM,
        1,
        &[-1.0; BENCH_ACT_DIM],
        &[1.0; BENCH_ACT_DIM],
        0,
    )
}

/// Mean µs of one policy forward pass at `batch` rows (the per-step cost of a
/// rollout over `batch` envs), after a short warm-up. `iters == 0` counts as 1.
pub fn bench_policy_forward(batch: usize, iters: usize) -> Result<f64, RlError> {
    bench_policy_forward_with(NetBackend::default(), batch, iters)
}

/// [`bench_policy_forward`] on the given backend.
pub fn bench_policy_forward_with(
    backend: NetBackend,
    batch: usize,
    iters: usize,
) -> Result<f64, RlError> {
    let iters = iters.max(1);
    let agent = bench_agent(&PpoConfig {
        backend,
        ..PpoConfig::default()
    })?;
    let mut rng = Rng::seed_from_u64(1);
    let in_dim = BENCH_OBS_DIM + 1;
    let x: Vec<f32> = (0..batch * in_dim)
        .map(|_| standard_normal(&mut rng) as f32)
        .collect();
    for _ in 0..(iters / 10).clamp(1, 100) {
        std::hint::black_box(agent.pi.forward(&x, batch));
    }
    let t = Instant::now();
    for _ in 0..iters {
        std::hint::black_box(agent.pi.forward(std::hint::black_box(&x), batch));
    }
    Ok(t.elapsed().as_secs_f64() * 1e6 / iters as f64)
}

/// A random but consistent rollout buffer of `n` rows for `agent`: Gaussian
/// inputs, actions sampled from the current policy with their log-probs,
/// Gaussian advantages and targets.
fn random_buffer(agent: &PpoLagrangian, n: usize, rng: &mut Rng) -> Buffer {
    let (in_dim, act) = (agent.in_dim(), agent.act_dim);
    let mut buf = Buffer::new(n, 1, in_dim, act);
    for (k, v) in buf.inputs.iter_mut().enumerate() {
        *v = if k % in_dim == in_dim - 1 {
            1.0
        } else {
            standard_normal(rng) as f32
        };
    }
    let mean = agent.pi.forward(&buf.inputs, n);
    let log_std: Vec<f64> = agent.log_std.iter().map(|&s| s as f64).collect();
    for i in 0..n {
        let m: Vec<f64> = mean[i * act..(i + 1) * act]
            .iter()
            .map(|&v| v as f64)
            .collect();
        let a = &mut buf.actions[i * act..(i + 1) * act];
        for j in 0..act {
            a[j] = m[j] + log_std[j].exp() * standard_normal(rng);
        }
        buf.logp[i] = gaussian_log_prob(a, &m, &log_std);
        buf.adv[i] = standard_normal(rng);
        buf.cost_adv[i] = standard_normal(rng);
        buf.returns[i] = standard_normal(rng);
        buf.cost_returns[i] = standard_normal(rng);
        buf.ends[i] = StepEnd::Continue;
    }
    buf
}

/// One PPO update's timing.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateBench {
    /// Mean µs of one whole update (10 epochs over the rollout).
    pub update_us: f64,
    /// Minibatch steps per update (32 × 10 = 320 for 2048 / 64).
    pub minibatch_steps: u64,
    /// µs per minibatch step (three nets' forward + backward + Adam).
    pub minibatch_us: f64,
    /// µs of the values + GAE pass over the rollout.
    pub advantages_us: f64,
}

/// Times `iters` PPO updates (the default config: 10 epochs, minibatch 64) on a
/// random 2048-step rollout, with the KL early stop off so every update does
/// all its minibatches. `iters == 0` counts as 1.
pub fn bench_update(iters: usize) -> Result<UpdateBench, RlError> {
    bench_update_with(NetBackend::default(), iters)
}

/// [`bench_update`] on the given backend.
pub fn bench_update_with(backend: NetBackend, iters: usize) -> Result<UpdateBench, RlError> {
    let iters = iters.max(1);
    let cfg = PpoConfig {
        target_kl: None,
        // A small step keeps the timed updates from drifting far from the init.
        lr: 1e-5,
        backend,
        ..PpoConfig::default()
    };
    let mut agent = bench_agent(&cfg)?;
    let mut rng = Rng::seed_from_u64(2);
    let n = cfg.n_steps;
    let mut buf = random_buffer(&agent, n, &mut rng);
    agent.update(&buf)?; // warm-up
    let t = Instant::now();
    let mut steps = 0;
    for _ in 0..iters {
        steps = agent.update(&buf)?.steps;
    }
    let update_us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    let t = Instant::now();
    for _ in 0..iters {
        agent.compute_advantages(&mut buf);
    }
    let advantages_us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    Ok(UpdateBench {
        update_us,
        minibatch_steps: steps,
        minibatch_us: update_us / steps.max(1) as f64,
        advantages_us,
    })
}

/// A synthetic environment at the Half-Cheetah shapes whose own step costs
/// next to nothing, so that learning on it times PPO itself: a stable linear
/// system `s' = 0.9·s + 0.1·[a, a, a]`, reward `a₀ − 0.1·|a|²`, cost
/// `s₀ > 0.5`, horizon 1000 (truncation).
#[derive(Debug, Clone)]
pub struct SyntheticEnv {
    state: Vec<f64>,
    t: usize,
    horizon: usize,
}

impl SyntheticEnv {
    /// An environment at the zero state that truncates after `horizon` steps.
    pub fn new(horizon: usize) -> SyntheticEnv {
        SyntheticEnv {
            state: vec![0.0; BENCH_OBS_DIM],
            t: 0,
            horizon: horizon.max(1),
        }
    }
}

impl Environment for SyntheticEnv {
    fn name(&self) -> &str {
        "synthetic-18x6"
    }
    fn obs_dim(&self) -> usize {
        BENCH_OBS_DIM
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box {
            low: vec![-1.0; BENCH_ACT_DIM],
            high: vec![1.0; BENCH_ACT_DIM],
        }
    }
    fn n_types(&self) -> usize {
        1
    }
    fn horizon(&self) -> usize {
        self.horizon
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = Rng::seed_from_u64(seed);
        for s in self.state.iter_mut() {
            *s = 0.1 * standard_normal(&mut rng);
        }
        self.t = 0;
        self.state.clone()
    }
    fn step(&mut self, action: &Action) -> Step {
        let a: &[f64] = match action {
            Action::Continuous(v) => v,
            Action::Discrete(_) => &[],
        };
        for (k, s) in self.state.iter_mut().enumerate() {
            *s = 0.9 * *s + 0.1 * a.get(k % BENCH_ACT_DIM).copied().unwrap_or(0.0);
        }
        self.t += 1;
        let reward = a.first().copied().unwrap_or(0.0) - 0.1 * a.iter().map(|x| x * x).sum::<f64>();
        let truncated = self.t >= self.horizon;
        Step {
            obs: self.state.clone(),
            reward,
            costs: vec![if self.state[0] > 0.5 { 1.0 } else { 0.0 }],
            done: truncated,
            truncated,
            reached: false,
        }
    }
}

/// End-to-end learning throughput on [`SyntheticEnv`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LearnBench {
    /// Environments stepped in lockstep.
    pub n_envs: usize,
    /// Env steps learned from.
    pub env_steps: u64,
    /// Wall time of the `learn` call, in seconds.
    pub seconds: f64,
    /// Env steps per second of wall time.
    pub steps_per_second: f64,
    /// The split reported by `learn`.
    pub stats: LearnStats,
}

/// Learns for `steps` env steps (rounded up to whole 2048 × `n_envs` rollouts)
/// on `n_envs` synthetic envs with the default config and the true cost.
pub fn bench_learn(n_envs: usize, steps: usize) -> Result<LearnBench, RlError> {
    bench_learn_with(NetBackend::default(), n_envs, steps)
}

/// [`bench_learn`] on the given backend.
pub fn bench_learn_with(
    backend: NetBackend,
    n_envs: usize,
    steps: usize,
) -> Result<LearnBench, RlError> {
    let cfg = PpoConfig {
        backend,
        ..PpoConfig::default()
    };
    let mut agent = bench_agent(&cfg)?;
    let mut envs: Vec<Box<dyn Environment>> = (0..n_envs.max(1))
        .map(|_| Box::new(SyntheticEnv::new(1000)) as Box<dyn Environment>)
        .collect();
    let mut rng = Rng::seed_from_u64(3);
    let cost: &dyn CostFn = &TrueCost;
    let mut on_episode = |_: &EpisodeStats| {};
    let t = Instant::now();
    let stats = agent.learn(&mut envs, 0, steps, cost, None, &mut rng, &mut on_episode)?;
    let seconds = t.elapsed().as_secs_f64();
    Ok(LearnBench {
        n_envs: envs.len(),
        env_steps: stats.env_steps,
        seconds,
        steps_per_second: stats.env_steps as f64 / seconds.max(1e-12),
        stats,
    })
}
