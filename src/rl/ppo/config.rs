//! The PPO-Lagrangian hyperparameters, their defaults and their validation, and the network backend.

use super::*;
use serde::{Deserialize, Serialize};

/// Hyper-parameters. `Default` = the reference's Half-Cheetah expert values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Adam learning rate of all three networks (and `log_std`).
    pub lr: f64,
    /// Adam ε (SB3 sets 1e-5 for its actor-critic policies).
    pub adam_eps: f64,
    /// Steps per environment per rollout.
    pub n_steps: usize,
    /// Minibatch size (the last minibatch of an epoch may be smaller).
    pub batch_size: usize,
    /// Passes over each rollout's data per update.
    pub n_epochs: usize,
    /// PPO clip range ε.
    pub clip_range: f64,
    /// Early stop of the epoch loop at approx-KL > 1.5·target_kl; `None` disables.
    pub target_kl: Option<f64>,
    /// Discount factor γ of the reward, in [0, 1].
    pub gamma: f64,
    /// GAE λ of the reward advantages, in [0, 1].
    pub gae_lambda: f64,
    /// Discount factor γ of the cost, in [0, 1].
    pub cost_gamma: f64,
    /// GAE λ of the cost advantages, in [0, 1].
    pub cost_gae_lambda: f64,
    /// Initial Lagrange multiplier ν.
    pub nu_init: f64,
    /// Dual ascent step size (0 keeps ν at `nu_init`).
    pub nu_lr: f64,
    /// How ν follows the cost: `adam` (the reference's: ν = softplus(θ), Adam
    /// on −ν·(cost − budget), without its floor at ν₀) or `sgd` (projected
    /// ascent ν ← max(0, ν + lr·(cost − budget))).
    pub dual: DualRule,
    /// Allowed mean per-step cost.
    pub budget: f64,
    /// Hidden widths of each of the three networks.
    pub hidden: Vec<usize>,
    /// Weight of the entropy bonus in the policy loss.
    pub ent_coef: f64,
    /// Weight of each value network's MSE loss.
    pub vf_coef: f64,
    /// Largest global gradient norm per network (+∞ disables clipping).
    pub max_grad_norm: f64,
    /// Initial log standard deviation of every action dimension.
    pub log_std_init: f64,
    /// Normalise observations by their running mean and variance.
    pub normalise_obs: bool,
    /// Scale rewards by the running standard deviation of their discounted return.
    pub normalise_reward: bool,
    /// Scale the costs that the cost critic and the cost advantages see by the
    /// std of their discounted return (VecNormalize's `norm_cost`, as the
    /// reference's experts and forward agents do). The dual always sees raw costs.
    pub normalise_cost: bool,
    /// Standardise the reward advantages per minibatch (SB3's default).
    pub normalise_advantage: bool,
    /// Normalised observations are clipped to ±`clip_obs`.
    pub clip_obs: f64,
    /// Scaled rewards are clipped to ±`clip_reward`.
    pub clip_reward: f64,
    /// Which implementation trains the three networks (same parameters and
    /// Adam layout, so checkpoints load into either).
    pub backend: NetBackend,
}

/// The implementation of PPO's networks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NetBackend {
    /// [`NativeMlp`](crate::nn::NativeMlp): plain-Rust kernels and a rational tanh. At PPO's sizes
    /// its forward and backward passes are about 5× faster than dfdx's and a
    /// whole update about 3.5× (the shared f64 Adam step is then a third of it).
    #[default]
    Native,
    /// The dfdx [`Mlp`](crate::nn::Mlp) (the reference).
    Dfdx,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            lr: 3e-4,
            adam_eps: 1e-5,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            clip_range: 0.2,
            target_kl: Some(0.01),
            gamma: 0.99,
            gae_lambda: 0.95,
            cost_gamma: 0.99,
            cost_gae_lambda: 0.95,
            nu_init: 1.0,
            nu_lr: 0.1,
            dual: DualRule::Adam,
            budget: 0.0,
            hidden: vec![64, 64],
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            log_std_init: 0.0,
            normalise_obs: true,
            normalise_reward: true,
            // Off by default: see deviation 30 for what was measured.
            normalise_cost: false,
            normalise_advantage: true,
            clip_obs: 10.0,
            clip_reward: 10.0,
            backend: NetBackend::Native,
        }
    }
}

impl PpoConfig {
    /// Checks every setting's range; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), RlError> {
        let bad = |msg: String| Err(RlError::InvalidConfig(msg));
        let positive = [
            ("lr", self.lr),
            ("adam_eps", self.adam_eps),
            ("clip_range", self.clip_range),
            ("max_grad_norm", self.max_grad_norm),
            ("clip_obs", self.clip_obs),
            ("clip_reward", self.clip_reward),
        ];
        for (name, v) in positive {
            // max_grad_norm may be +inf (no clipping).
            if v.is_nan() || v <= 0.0 || (v.is_infinite() && name != "max_grad_norm") {
                return bad(format!("{name} must be a positive number, got {v}"));
            }
        }
        let unit = [
            ("gamma", self.gamma),
            ("gae_lambda", self.gae_lambda),
            ("cost_gamma", self.cost_gamma),
            ("cost_gae_lambda", self.cost_gae_lambda),
        ];
        for (name, v) in unit {
            if !(0.0..=1.0).contains(&v) {
                return bad(format!("{name} must be in [0, 1], got {v}"));
            }
        }
        let non_negative = [
            ("nu_init", self.nu_init),
            ("nu_lr", self.nu_lr),
            ("vf_coef", self.vf_coef),
        ];
        for (name, v) in non_negative {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        for (name, v) in [
            ("budget", self.budget),
            ("ent_coef", self.ent_coef),
            ("log_std_init", self.log_std_init),
        ] {
            if !v.is_finite() {
                return bad(format!("{name} must be finite, got {v}"));
            }
        }
        for (name, v) in [
            ("n_steps", self.n_steps),
            ("batch_size", self.batch_size),
            ("n_epochs", self.n_epochs),
        ] {
            if v == 0 {
                return bad(format!("{name} must be >= 1"));
            }
        }
        if let Some(kl) = self.target_kl {
            if !(kl > 0.0 && kl.is_finite()) {
                return bad(format!("target_kl must be a positive number, got {kl}"));
            }
        }
        if self.hidden.contains(&0) {
            return bad(format!("hidden widths must be >= 1, got {:?}", self.hidden));
        }
        Ok(())
    }
}
