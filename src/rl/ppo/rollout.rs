//! `learn`: collecting rollouts from the vectorised environments, with per-episode bookkeeping.

use super::*;
use crate::envs::{Action, Environment};
use crate::seed::Rng;
use rand::RngCore;
use std::time::Instant;

/// Per-env episode bookkeeping during `learn`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct EpisodeAcc {
    pub(super) reward: f64,
    pub(super) feasible: f64,
    pub(super) violated: bool,
    pub(super) length: usize,
}

/// The vectorised environments' live state across the rollouts of one `learn` call.
pub(super) struct Live {
    /// Raw current observations, `n_envs × obs_dim`.
    pub(super) raw: Vec<f64>,
    /// Their network inputs (normalised when received), `n_envs × in_dim`.
    pub(super) inputs: Vec<f32>,
    /// SB3 VecNormalize's discounted returns, for reward scaling.
    pub(super) returns: Vec<f64>,
    /// The same for the costs.
    pub(super) cost_returns: Vec<f64>,
    pub(super) episodes: Vec<EpisodeAcc>,
    pub(super) actions: Vec<Action>,
}

impl PpoLagrangian {
    /// Collects rollouts from `envs` stepped in lockstep, all acting as agent
    /// `code`, for at least `steps` env steps in total (whole rollouts of
    /// `n_steps × envs.len()`), with one dual step and one PPO update after
    /// each rollout. Every env is reset at the start of the call with a seed
    /// drawn from `rng` and again (auto-reset) whenever an episode ends;
    /// episodes still running at the end of the call are dropped. `on_episode`
    /// sees every finished episode.
    #[allow(clippy::too_many_arguments)]
    pub fn learn(
        &mut self,
        envs: &mut [Box<dyn Environment>],
        code: usize,
        steps: usize,
        cost: &dyn CostFn,
        shaper: Option<&dyn RewardShaper>,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(&EpisodeStats),
    ) -> Result<LearnStats, RlError> {
        if envs.is_empty() {
            return Err(RlError::InvalidArgument(
                "learn: no environments".to_string(),
            ));
        }
        for env in envs.iter() {
            self.check_env(env.as_ref(), code)?;
        }
        let n_envs = envs.len();
        let per_rollout = self.cfg.n_steps * n_envs;
        let n_rollouts = steps.div_ceil(per_rollout);
        let mut stats = LearnStats {
            nu: self.nu,
            env_steps_total: self.env_steps,
            ..LearnStats::default()
        };
        if n_rollouts == 0 {
            return Ok(stats);
        }
        let mut live = self.start(envs, code, rng)?;
        let mut buf = Buffer::new(per_rollout, n_envs, self.in_dim(), self.act_dim);
        let mut sum_cost = 0.0;
        let mut totals = UpdateAcc::default();
        for _ in 0..n_rollouts {
            let t0 = Instant::now();
            stats.episodes += self.collect(
                envs, &mut live, &mut buf, code, cost, shaper, rng, on_episode,
            )?;
            let t1 = Instant::now();
            self.compute_advantages(&mut buf);
            let t2 = Instant::now();
            let mean_cost = buf.costs.iter().sum::<f64>() / buf.len() as f64;
            self.dual_update(mean_cost);
            let u = self.update(&buf)?;
            let t3 = Instant::now();
            stats.rollout_seconds += (t1 - t0).as_secs_f64();
            stats.advantage_seconds += (t2 - t1).as_secs_f64();
            stats.update_seconds += (t3 - t2).as_secs_f64();
            sum_cost += mean_cost;
            stats.last_rollout_cost = mean_cost;
            let per = u.evaluated.max(1) as f64;
            let steps_per = u.steps.max(1) as f64;
            let r = RolloutStats {
                env_steps_total: self.env_steps,
                mean_cost,
                nu: self.nu,
                approx_kl: u.kl / per,
                clip_fraction: u.clip / per,
                policy_loss: u.pl / per,
                value_loss: u.vl / steps_per,
                cost_value_loss: u.cvl / steps_per,
                entropy: u.ent / per,
                minibatch_steps: u.steps,
                epochs: u.epochs,
                early_stop: u.early_stop,
            };
            tracing::debug!(
                env_steps = self.env_steps,
                mean_cost,
                nu = self.nu,
                approx_kl = r.approx_kl,
                clip_fraction = r.clip_fraction,
                epochs = u.epochs,
                "ppo-lagrangian update"
            );
            totals.kl += u.kl;
            totals.clip += u.clip;
            totals.pl += u.pl;
            totals.vl += u.vl;
            totals.cvl += u.cvl;
            totals.evaluated += u.evaluated;
            totals.steps += u.steps;
            if u.early_stop {
                stats.early_stops += 1;
            }
            stats.per_rollout.push(r);
            stats.updates += 1;
            stats.env_steps += per_rollout as u64;
        }
        let per = totals.evaluated.max(1) as f64;
        let steps_per = totals.steps.max(1) as f64;
        stats.minibatch_steps = totals.steps;
        stats.approx_kl = totals.kl / per;
        stats.clip_fraction = totals.clip / per;
        stats.policy_loss = totals.pl / per;
        stats.value_loss = totals.vl / steps_per;
        stats.cost_value_loss = totals.cvl / steps_per;
        stats.mean_rollout_cost = sum_cost / n_rollouts as f64;
        stats.nu = self.nu;
        stats.env_steps_total = self.env_steps;
        Ok(stats)
    }

    /// Resets every env and feeds the reset observations to the normaliser.
    pub(super) fn start(
        &mut self,
        envs: &mut [Box<dyn Environment>],
        code: usize,
        rng: &mut Rng,
    ) -> Result<Live, RlError> {
        let n_envs = envs.len();
        let mut raw = vec![0.0; n_envs * self.obs_dim];
        for (e, env) in envs.iter_mut().enumerate() {
            let obs = env.reset(rng.next_u64());
            check_obs(env.name(), &obs, self.obs_dim)?;
            raw[e * self.obs_dim..(e + 1) * self.obs_dim].copy_from_slice(&obs);
        }
        if self.cfg.normalise_obs {
            self.obs_rms.update(&raw);
        }
        let in_dim = self.in_dim();
        let mut inputs = vec![0.0f32; n_envs * in_dim];
        for e in 0..n_envs {
            self.encode(
                &raw[e * self.obs_dim..(e + 1) * self.obs_dim],
                code,
                &mut inputs[e * in_dim..(e + 1) * in_dim],
            );
        }
        Ok(Live {
            raw,
            inputs,
            returns: vec![0.0; n_envs],
            cost_returns: vec![0.0; n_envs],
            episodes: vec![EpisodeAcc::default(); n_envs],
            actions: (0..n_envs)
                .map(|_| Action::Continuous(vec![0.0; self.act_dim]))
                .collect(),
        })
    }

    /// One rollout of `n_steps` vector steps into `buf`; returns the number of
    /// episodes that finished.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn collect(
        &mut self,
        envs: &mut [Box<dyn Environment>],
        live: &mut Live,
        buf: &mut Buffer,
        code: usize,
        cost: &dyn CostFn,
        shaper: Option<&dyn RewardShaper>,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(&EpisodeStats),
    ) -> Result<u64, RlError> {
        let n_envs = envs.len();
        let mut s = Scratch::new(self, n_envs, shaper.is_some());
        let mut finished = 0u64;
        buf.terminal_rows.clear();
        buf.terminal_inputs.clear();
        for t in 0..self.cfg.n_steps {
            let row0 = t * n_envs;
            let mean = self.pi.forward(&live.inputs, n_envs);
            let in_dim = self.in_dim();
            buf.inputs[row0 * in_dim..(row0 + n_envs) * in_dim].copy_from_slice(&live.inputs);
            for (e, env) in envs.iter_mut().enumerate() {
                let step = StepAt {
                    e,
                    row: row0 + e,
                    code,
                };
                let done =
                    self.step_one(env.as_mut(), live, buf, &mut s, &mean, step, cost, rng)?;
                if let Some(stats) = done {
                    finished += 1;
                    on_episode(&stats);
                }
            }
            self.normalise_inputs(live, buf, &mut s.pending, code);
            self.scale_costs(live, buf, &s.dones, row0, n_envs);
        }
        buf.last_inputs.copy_from_slice(&live.inputs);
        if let Some(sh) = shaper {
            self.add_bonus(sh, buf, &s, code)?;
        }
        if self.cfg.normalise_reward {
            self.scale_rewards(live, buf, &s.dones, n_envs);
        }
        Ok(finished)
    }

    /// Samples env `at.e`'s action from the policy's `mean`, steps the env and
    /// records the step in row `at.row` of `buf`; auto-resets the env when its
    /// episode ends and returns that episode's statistics.
    #[allow(clippy::too_many_arguments)]
    fn step_one(
        &mut self,
        env: &mut dyn Environment,
        live: &mut Live,
        buf: &mut Buffer,
        s: &mut Scratch,
        mean: &[f32],
        at: StepAt,
        cost: &dyn CostFn,
        rng: &mut Rng,
    ) -> Result<Option<EpisodeStats>, RlError> {
        let (obs_dim, act_dim) = (self.obs_dim, self.act_dim);
        let StepAt { e, row: i, code } = at;
        for (m64, &m) in s
            .mean64
            .iter_mut()
            .zip(&mean[e * act_dim..(e + 1) * act_dim])
        {
            *m64 = m as f64;
        }
        let a = &mut buf.actions[i * act_dim..(i + 1) * act_dim];
        for ((x, &m), &sd) in a.iter_mut().zip(&s.mean64).zip(&s.std) {
            *x = m + sd * standard_normal(&mut self.rng);
        }
        buf.logp[i] = gaussian_log_prob(a, &s.mean64, &s.log_std);
        if let Action::Continuous(v) = &mut live.actions[e] {
            for (j, (o, &x)) in v.iter_mut().zip(a.iter()).enumerate() {
                *o = x.clamp(self.action_low[j], self.action_high[j]);
            }
        }
        let step = env.step(&live.actions[e]);
        check_step(env.name(), &step, obs_dim, code)?;
        let applied: &[f64] = match &live.actions[e] {
            Action::Continuous(v) => v,
            Action::Discrete(_) => &[],
        };
        let obs = &live.raw[e * obs_dim..(e + 1) * obs_dim];
        let c = cost.cost(obs, applied, &step.obs, &step.costs, code);
        if !c.is_finite() {
            return Err(RlError::NonFinite {
                what: format!("cost ({c})"),
                update: self.updates,
            });
        }
        if s.shaping {
            s.sh_obs.extend_from_slice(obs);
            s.sh_act.extend_from_slice(applied);
        }
        buf.costs[i] = c;
        buf.rewards[i] = step.reward;
        self.env_steps += 1;
        let acc = &mut live.episodes[e];
        acc.add(step.reward, step.costs[code]);
        s.dones[i] = step.done;
        let mut finished = None;
        if step.done {
            buf.ends[i] = if step.truncated {
                s.pending.push((i, step.obs));
                StepEnd::Truncated
            } else {
                StepEnd::Terminated
            };
            finished = Some(acc.finish(code, self.env_steps, step.truncated));
            *acc = EpisodeAcc::default();
            let reset = env.reset(rng.next_u64());
            check_obs(env.name(), &reset, obs_dim)?;
            s.next_raw.copy_from_slice(&reset);
        } else {
            buf.ends[i] = StepEnd::Continue;
            s.next_raw.copy_from_slice(&step.obs);
        }
        live.raw[e * obs_dim..(e + 1) * obs_dim].copy_from_slice(&s.next_raw);
        Ok(finished)
    }

    /// VecNormalize: updates the statistics with the observations to act on
    /// next, then normalises them, and the truncated rows' final observations
    /// in `pending`, with the new statistics.
    fn normalise_inputs(
        &mut self,
        live: &mut Live,
        buf: &mut Buffer,
        pending: &mut Vec<(usize, Vec<f64>)>,
        code: usize,
    ) {
        let (obs_dim, in_dim) = (self.obs_dim, self.in_dim());
        if self.cfg.normalise_obs {
            self.obs_rms.update(&live.raw);
        }
        for (raw, inputs) in live
            .raw
            .chunks_exact(obs_dim)
            .zip(live.inputs.chunks_exact_mut(in_dim))
        {
            self.encode(raw, code, inputs);
        }
        for (i, final_obs) in pending.drain(..) {
            let start = buf.terminal_inputs.len();
            buf.terminal_inputs.resize(start + in_dim, 0.0);
            self.encode(&final_obs, code, &mut buf.terminal_inputs[start..]);
            buf.terminal_rows.push(i);
        }
    }

    /// The critic's costs of vector step `row0..row0 + n_envs`: scaled by the
    /// std of the discounted cost return (as VecNormalize scales rewards), so
    /// that a rare violation weighs as much in the cost advantages as a
    /// frequent one; the raw costs otherwise.
    fn scale_costs(
        &mut self,
        live: &mut Live,
        buf: &mut Buffer,
        dones: &[bool],
        row0: usize,
        n_envs: usize,
    ) {
        let costs = &buf.costs[row0..row0 + n_envs];
        if !self.cfg.normalise_cost {
            buf.critic_costs[row0..row0 + n_envs].copy_from_slice(costs);
            return;
        }
        for (ret, &c) in live.cost_returns.iter_mut().zip(costs) {
            *ret = *ret * self.cfg.cost_gamma + c;
        }
        self.cost_rms.update(&live.cost_returns);
        for e in 0..n_envs {
            buf.critic_costs[row0 + e] = self.cost_rms.scale(costs[e], self.cfg.clip_reward);
            if dones[row0 + e] {
                live.cost_returns[e] = 0.0;
            }
        }
    }

    /// Adds the shaping bonus of every step of the rollout, in one call.
    fn add_bonus(
        &self,
        sh: &dyn RewardShaper,
        buf: &mut Buffer,
        s: &Scratch,
        code: usize,
    ) -> Result<(), RlError> {
        let rows = s.dones.len();
        let bonus = sh.bonus_batch(&s.sh_obs, &s.sh_act, rows, code);
        if let Some(b) = bonus.iter().find(|b| !b.is_finite()) {
            return Err(RlError::NonFinite {
                what: format!("reward bonus ({b})"),
                update: self.updates,
            });
        }
        for (r, b) in buf.rewards[..rows].iter_mut().zip(&bonus) {
            *r += b;
        }
        Ok(())
    }

    /// VecNormalize's reward scaling by the std of the discounted return,
    /// step by step in rollout order (nothing during the rollout reads it).
    fn scale_rewards(&mut self, live: &mut Live, buf: &mut Buffer, dones: &[bool], n_envs: usize) {
        for t in 0..self.cfg.n_steps {
            let row0 = t * n_envs;
            for (e, ret) in live.returns.iter_mut().enumerate() {
                *ret = *ret * self.cfg.gamma + buf.rewards[row0 + e];
            }
            self.ret_rms.update(&live.returns);
            for e in 0..n_envs {
                let out = &mut buf.rewards[row0 + e];
                *out = self.ret_rms.scale(*out, self.cfg.clip_reward);
                if dones[row0 + e] {
                    live.returns[e] = 0.0;
                }
            }
        }
    }
}

/// Where one env step goes: env `e`, buffer row `row`, acting as agent `code`.
#[derive(Debug, Clone, Copy)]
struct StepAt {
    e: usize,
    row: usize,
    code: usize,
}

/// One rollout's working buffers.
struct Scratch {
    /// The policy's action std and log-std, as f64.
    std: Vec<f64>,
    log_std: Vec<f64>,
    /// One env's action mean, as f64.
    mean64: Vec<f64>,
    /// Whether a shaper sees the rollout: then its raw observations and
    /// applied actions are kept, row by row.
    shaping: bool,
    sh_obs: Vec<f64>,
    sh_act: Vec<f64>,
    /// Whether each row ended an episode.
    dones: Vec<bool>,
    /// Truncated rows whose final observations await normalisation.
    pending: Vec<(usize, Vec<f64>)>,
    /// The next observation of the env being stepped.
    next_raw: Vec<f64>,
}

impl Scratch {
    fn new(ppo: &PpoLagrangian, n_envs: usize, shaping: bool) -> Self {
        let rows = ppo.cfg.n_steps * n_envs;
        let cap = |dim: usize| if shaping { rows * dim } else { 0 };
        Scratch {
            std: ppo.log_std.iter().map(|&s| (s as f64).exp()).collect(),
            log_std: ppo.log_std.iter().map(|&s| s as f64).collect(),
            mean64: vec![0.0; ppo.act_dim],
            shaping,
            sh_obs: Vec::with_capacity(cap(ppo.obs_dim)),
            sh_act: Vec::with_capacity(cap(ppo.act_dim)),
            dones: vec![false; rows],
            pending: Vec::new(),
            next_raw: vec![0.0; ppo.obs_dim],
        }
    }
}

impl EpisodeAcc {
    pub(super) fn add(&mut self, reward: f64, true_cost: f64) {
        if true_cost > 0.0 {
            self.violated = true;
        }
        if !self.violated {
            self.feasible += reward;
        }
        self.reward += reward;
        self.length += 1;
    }

    pub(super) fn finish(
        &self,
        code: usize,
        env_steps_total: u64,
        truncated: bool,
    ) -> EpisodeStats {
        EpisodeStats {
            code,
            reward: self.reward,
            feasible_reward: self.feasible,
            violated: self.violated,
            length: self.length,
            env_steps_total,
            truncated,
        }
    }
}
