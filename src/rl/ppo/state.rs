//! The agent's saved state (networks, optimisers, normalisers, ν and its random stream) and restoring from it.

use super::*;
use crate::nn::Adam;
use crate::seed::Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

/// A ChaCha8 generator's exact position.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// The 32-byte seed.
    pub seed: [u8; 32],
    /// The stream number.
    pub stream: u64,
    /// High 64 bits of the 128-bit word position.
    pub word_pos_hi: u64,
    /// Low 64 bits of the 128-bit word position.
    pub word_pos_lo: u64,
}

impl RngState {
    /// The exact position of `rng`.
    pub fn of(rng: &Rng) -> RngState {
        let pos = rng.get_word_pos();
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos_hi: (pos >> 64) as u64,
            word_pos_lo: pos as u64,
        }
    }

    /// A generator at exactly the saved position.
    pub fn restore(&self) -> Rng {
        let mut rng = Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(((self.word_pos_hi as u128) << 64) | self.word_pos_lo as u128);
        rng
    }
}

/// Everything needed to resume an agent bit-identically.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoState {
    /// The hyperparameters.
    pub config: PpoConfig,
    /// Length of an observation (without the code).
    pub obs_dim: usize,
    /// Length of an action.
    pub act_dim: usize,
    /// Number of one-hot codes the networks are conditioned on.
    pub n_codes: usize,
    /// Lower bound of each action dimension.
    pub action_low: Vec<f64>,
    /// Upper bound of each action dimension.
    pub action_high: Vec<f64>,
    /// Policy network parameters (action mean), in the backends' shared layout.
    pub pi: Vec<f32>,
    /// Reward-value network parameters.
    pub vf: Vec<f32>,
    /// Cost-value network parameters.
    pub cvf: Vec<f32>,
    /// State-independent log standard deviation of each action dimension.
    pub log_std: Vec<f32>,
    /// Adam state of the policy network.
    pub opt_pi: Adam,
    /// Adam state of `log_std`.
    pub opt_log_std: Adam,
    /// Adam state of the reward-value network.
    pub opt_vf: Adam,
    /// Adam state of the cost-value network.
    pub opt_cvf: Adam,
    /// Observation normaliser.
    pub obs_rms: RunningMeanStd,
    /// Statistics of the discounted reward return, for reward scaling.
    pub ret_rms: RunningMeanStd,
    /// Statistics of the discounted cost return, for cost scaling.
    pub cost_rms: RunningMeanStd,
    /// The Lagrange multiplier ν, finite and ≥ 0.
    pub nu: f64,
    /// The Adam dual's state; absent in states saved before it existed (then rebuilt from `nu`).
    #[serde(default)]
    pub dual_adam: Option<DualAdam>,
    /// The agent's sampling generator.
    pub rng: RngState,
    /// Environment steps learned from.
    pub env_steps: u64,
    /// PPO updates done.
    pub updates: u64,
}

impl PpoLagrangian {
    /// The full state (parameters, Adam moments, normalisers, ν, generator, counters).
    pub fn state(&self) -> PpoState {
        PpoState {
            config: self.cfg.clone(),
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
            n_codes: self.n_codes,
            action_low: self.action_low.clone(),
            action_high: self.action_high.clone(),
            pi: self.pi.params(),
            vf: self.vf.params(),
            cvf: self.cvf.params(),
            log_std: self.log_std.clone(),
            opt_pi: self.opt_pi.clone(),
            opt_log_std: self.opt_log_std.clone(),
            opt_vf: self.opt_vf.clone(),
            opt_cvf: self.opt_cvf.clone(),
            obs_rms: self.obs_rms.clone(),
            ret_rms: self.ret_rms.clone(),
            cost_rms: self.cost_rms.clone(),
            nu: self.nu,
            dual_adam: Some(self.dual_adam.clone()),
            rng: RngState::of(&self.rng),
            env_steps: self.env_steps,
            updates: self.updates,
        }
    }

    /// Rebuilds an agent from [`PpoLagrangian::state`], checking every shape.
    pub fn from_state(s: PpoState) -> Result<Self, RlError> {
        let invalid = |m: String| RlError::InvalidState(m);
        s.config.validate()?;
        check_dims(
            s.obs_dim,
            s.act_dim,
            s.n_codes,
            &s.action_low,
            &s.action_high,
        )?;
        let in_dim = s.obs_dim + s.n_codes;
        let pi_spec = net_spec(in_dim, &s.config.hidden, s.act_dim);
        let v_spec = net_spec(in_dim, &s.config.hidden, 1);
        let backend = s.config.backend;
        let pi = Net::from_params(backend, &pi_spec, &s.pi)?;
        let vf = Net::from_params(backend, &v_spec, &s.vf)?;
        let cvf = Net::from_params(backend, &v_spec, &s.cvf)?;
        if s.log_std.len() != s.act_dim {
            return Err(invalid(format!(
                "log_std has {} entries, act_dim is {}",
                s.log_std.len(),
                s.act_dim
            )));
        }
        for (name, opt, layout) in [
            ("opt_pi", &s.opt_pi, tensor_layout(&pi_spec)),
            ("opt_log_std", &s.opt_log_std, vec![s.act_dim]),
            ("opt_vf", &s.opt_vf, tensor_layout(&v_spec)),
            ("opt_cvf", &s.opt_cvf, tensor_layout(&v_spec)),
        ] {
            if let Some(l) = opt.layout() {
                if l != layout {
                    return Err(invalid(format!(
                        "{name} moments {l:?} do not fit the network {layout:?}"
                    )));
                }
            }
        }
        for (name, rms, dim) in [
            ("obs_rms", &s.obs_rms, s.obs_dim),
            ("ret_rms", &s.ret_rms, 1),
            ("cost_rms", &s.cost_rms, 1),
        ] {
            if rms.mean.len() != dim || rms.var.len() != dim {
                return Err(invalid(format!(
                    "{name} has the wrong dimension (want {dim})"
                )));
            }
        }
        if !(s.nu >= 0.0 && s.nu.is_finite()) {
            return Err(invalid(format!("nu must be finite and >= 0, got {}", s.nu)));
        }
        Ok(PpoLagrangian {
            rng: s.rng.restore(),
            cfg: s.config,
            obs_dim: s.obs_dim,
            act_dim: s.act_dim,
            n_codes: s.n_codes,
            action_low: s.action_low,
            action_high: s.action_high,
            pi,
            vf,
            cvf,
            log_std: s.log_std,
            opt_pi: s.opt_pi,
            opt_log_std: s.opt_log_std,
            opt_vf: s.opt_vf,
            opt_cvf: s.opt_cvf,
            obs_rms: s.obs_rms,
            ret_rms: s.ret_rms,
            cost_rms: s.cost_rms,
            nu: s.nu,
            dual_adam: s.dual_adam.unwrap_or_else(|| DualAdam::new(s.nu)),
            env_steps: s.env_steps,
            updates: s.updates,
        })
    }
}
