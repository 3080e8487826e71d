//! Acting and evaluating: observation encoding, action clipping, and the environment checks.

use super::*;
use crate::envs::{Action, ActionSpace, Environment};
use crate::seed::Rng;
use rand::RngCore;

impl PpoLagrangian {
    pub(super) fn in_dim(&self) -> usize {
        self.obs_dim + self.n_codes
    }

    /// Normalised obs (frozen statistics) ++ one-hot code, into `out` (`in_dim`).
    pub(super) fn encode(&self, raw: &[f64], code: usize, out: &mut [f32]) {
        encode_into(
            &self.obs_rms,
            self.cfg.normalise_obs,
            self.cfg.clip_obs,
            raw,
            code,
            out,
        );
    }

    pub(super) fn clip_action(&self, a: &[f64], out: &mut [f64]) {
        for (j, (o, &v)) in out.iter_mut().zip(a).enumerate() {
            *o = v.clamp(self.action_low[j], self.action_high[j]);
        }
    }

    /// Actions for a batch of raw observations (`n × obs_dim`, row-major), one
    /// code per row, with frozen normalisation; returns `n × act_dim`, clipped
    /// to the action box. Stochastic actions sample N(mean, exp(log_std)²) from `rng`.
    pub fn act_batch(
        &self,
        obs: &[f64],
        codes: &[usize],
        deterministic: bool,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, RlError> {
        let n = codes.len();
        if obs.len() != n * self.obs_dim {
            return Err(RlError::InvalidArgument(format!(
                "act: {} observation values for {n} codes of obs_dim {}",
                obs.len(),
                self.obs_dim
            )));
        }
        if let Some(&c) = codes.iter().find(|&&c| c >= self.n_codes) {
            return Err(RlError::InvalidArgument(format!(
                "act: code {c} out of range (n_codes = {})",
                self.n_codes
            )));
        }
        let in_dim = self.in_dim();
        let mut x = vec![0.0f32; n * in_dim];
        for (r, &code) in codes.iter().enumerate() {
            self.encode(
                &obs[r * self.obs_dim..(r + 1) * self.obs_dim],
                code,
                &mut x[r * in_dim..(r + 1) * in_dim],
            );
        }
        let mean = self.pi.forward(&x, n);
        let mut raw = vec![0.0; self.act_dim];
        let mut out = vec![0.0; n * self.act_dim];
        for r in 0..n {
            for j in 0..self.act_dim {
                let m = mean[r * self.act_dim + j] as f64;
                raw[j] = if deterministic {
                    m
                } else {
                    m + (self.log_std[j] as f64).exp() * standard_normal(rng)
                };
            }
            self.clip_action(&raw, &mut out[r * self.act_dim..(r + 1) * self.act_dim]);
        }
        Ok(out)
    }

    /// The action for one raw observation (see [`PpoLagrangian::act_batch`]):
    /// clipped to the action box; a stochastic action samples
    /// N(mean, exp(log_std)²) from `rng`; frozen normalisation.
    pub fn act(
        &self,
        obs: &[f64],
        code: usize,
        deterministic: bool,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, RlError> {
        self.act_batch(obs, &[code], deterministic, rng)
    }

    /// Runs `episodes` whole episodes in `env` acting as `code` (frozen
    /// normalisation, no learning); reset seeds come from `rng`, as does the
    /// action noise when not deterministic. `env_steps_total` is left 0.
    pub fn evaluate(
        &self,
        env: &mut dyn Environment,
        code: usize,
        episodes: usize,
        deterministic: bool,
        rng: &mut Rng,
    ) -> Result<Vec<EpisodeStats>, RlError> {
        self.check_env(env, code)?;
        let mut out = Vec::with_capacity(episodes);
        let limit = env.horizon().max(1).saturating_mul(1000);
        for _ in 0..episodes {
            let mut obs = env.reset(rng.next_u64());
            let mut acc = EpisodeAcc::default();
            let truncated;
            loop {
                let a = self.act(&obs, code, deterministic, rng)?;
                let step = env.step(&Action::Continuous(a));
                check_step(env.name(), &step, self.obs_dim, code)?;
                acc.add(step.reward, step.costs[code]);
                obs = step.obs;
                if step.done || acc.length >= limit {
                    truncated = step.truncated;
                    break;
                }
            }
            out.push(acc.finish(code, 0, truncated));
        }
        Ok(out)
    }

    pub(super) fn check_env(&self, env: &dyn Environment, code: usize) -> Result<(), RlError> {
        let mismatch = |what: String| RlError::EnvMismatch {
            env: env.name().to_string(),
            what,
        };
        if code >= self.n_codes {
            return Err(RlError::InvalidArgument(format!(
                "code {code} out of range (n_codes = {})",
                self.n_codes
            )));
        }
        if env.obs_dim() != self.obs_dim {
            return Err(mismatch(format!(
                "obs_dim {} vs the agent's {}",
                env.obs_dim(),
                self.obs_dim
            )));
        }
        match env.action_space() {
            ActionSpace::Box { low, .. } if low.len() == self.act_dim => {}
            ActionSpace::Box { low, .. } => {
                return Err(mismatch(format!(
                    "action dim {} vs the agent's {}",
                    low.len(),
                    self.act_dim
                )))
            }
            ActionSpace::Discrete(_) => return Err(mismatch("discrete action space".to_string())),
        }
        if code >= env.n_types() {
            return Err(mismatch(format!(
                "code {code} has no true cost (the environment has {} agent types)",
                env.n_types()
            )));
        }
        Ok(())
    }
}

/// Normalised obs ++ one-hot code (free function so it can borrow the
/// normaliser while the agent's other fields are borrowed mutably).
pub(super) fn encode_into(
    rms: &RunningMeanStd,
    normalise: bool,
    clip: f64,
    raw: &[f64],
    code: usize,
    out: &mut [f32],
) {
    let obs_dim = raw.len();
    let (o, c) = out.split_at_mut(obs_dim);
    if normalise {
        rms.normalise_into(raw, clip, o);
    } else {
        for (d, &s) in o.iter_mut().zip(raw) {
            *d = s as f32;
        }
    }
    for (k, v) in c.iter_mut().enumerate() {
        *v = if k == code { 1.0 } else { 0.0 };
    }
}

pub(super) fn check_dims(
    obs_dim: usize,
    act_dim: usize,
    n_codes: usize,
    low: &[f64],
    high: &[f64],
) -> Result<(), RlError> {
    let bad = |m: String| Err(RlError::InvalidArgument(m));
    if obs_dim == 0 || act_dim == 0 || n_codes == 0 {
        return bad(format!(
            "obs_dim ({obs_dim}), act_dim ({act_dim}) and n_codes ({n_codes}) must be >= 1"
        ));
    }
    if low.len() != act_dim || high.len() != act_dim {
        return bad(format!(
            "action bounds have {} and {} entries, act_dim is {act_dim}",
            low.len(),
            high.len()
        ));
    }
    for (j, (&l, &h)) in low.iter().zip(high).enumerate() {
        if !(l.is_finite() && h.is_finite() && l <= h) {
            return bad(format!(
                "action bound {j}: need finite low <= high, got [{l}, {h}]"
            ));
        }
    }
    Ok(())
}

pub(super) fn check_obs(env: &str, obs: &[f64], obs_dim: usize) -> Result<(), RlError> {
    if obs.len() != obs_dim {
        return Err(RlError::EnvMismatch {
            env: env.to_string(),
            what: format!("observation of length {} (obs_dim {obs_dim})", obs.len()),
        });
    }
    Ok(())
}

pub(super) fn check_step(
    env: &str,
    step: &crate::envs::Step,
    obs_dim: usize,
    code: usize,
) -> Result<(), RlError> {
    check_obs(env, &step.obs, obs_dim)?;
    if step.costs.len() <= code {
        return Err(RlError::EnvMismatch {
            env: env.to_string(),
            what: format!("{} true costs, code {code} needs more", step.costs.len()),
        });
    }
    if !step.reward.is_finite() || step.obs.iter().any(|x| !x.is_finite()) {
        return Err(RlError::EnvMismatch {
            env: env.to_string(),
            what: "non-finite reward or observation".to_string(),
        });
    }
    Ok(())
}
