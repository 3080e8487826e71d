//! PPO-Lagrangian (constrained PPO) for continuous control: the forward solver
//! that trains the MuJoCo experts on the true cost and, later, MMICRL's forward
//! policies on a learned cost.
//!
//! It follows the authors' reference (an SB3 fork) except where noted:
//!
//! * separate policy, reward-value and cost-value MLPs (`hidden`, Tanh), SB3's
//!   orthogonal init (gains √2 hidden, 0.01 action mean, 1 value heads, zero
//!   biases), a diagonal Gaussian with a state-independent `log_std`;
//! * the networks run on [`NativeMlp`](crate::nn::NativeMlp) (default) or the
//!   dfdx [`Mlp`](crate::nn::Mlp) (`backend`); both have the same init and
//!   parameter layout;
//! * every network sees the normalised observation followed by a one-hot code;
//! * reward GAE on normalised rewards, cost GAE on raw costs, each with its own
//!   (γ, λ); a truncated episode bootstraps from V(final obs), a terminated one
//!   does not ([`gae`]);
//! * per minibatch the reward advantages are standardised and the cost
//!   advantages centred; the policy loss is
//!   `(−clipped surrogate + ν·mean(A_c·r)) / (1 + ν) − ent_coef·H`, each value
//!   net `vf_coef·MSE`; each net's gradient is clipped to `max_grad_norm`
//!   (the policy's together with `log_std`);
//! * an epoch loop stops before a minibatch whose approx-KL exceeds 1.5·target_kl;
//! * **deviation (bug fix)**: the dual is projected ascent
//!   ν ← max(0, ν + ν_lr·(mean raw per-step cost − budget)), done after each
//!   rollout before the PPO update (the reference floors ν at ν_init);
//! * observation and reward normalisation as SB3's `VecNormalize`, updated only
//!   while learning and saved with the agent.
//!
//! Randomness: action sampling and minibatch shuffles draw from the agent's own
//! ChaCha8 stream (seeded from `seed`, saved in [`PpoState`]); environment reset
//! seeds come from the caller's generator. Same inputs ⇒ bit-identical results.

use crate::nn::{Adam, AdamConfig};
use crate::seed::{Rng, SeedTree};

pub mod bench;
mod gae;
mod loss;
mod normalise;
#[cfg(test)]
mod tests;
pub use gae::{gae, StepEnd};
pub use loss::{
    clip_grad_norm, clipped_surrogate, gaussian_entropy, gaussian_log_prob, gaussian_log_prob_grad,
    policy_loss, value_loss, PolicyLoss, PolicyMinibatch, LN_2PI,
};
pub use normalise::{RunningMeanStd, NORM_EPS, SB3_INITIAL_COUNT};
mod error;
pub use error::*;
mod config;
pub use config::*;
mod net;
use net::*;
mod hooks;
pub use hooks::*;
mod stats;
pub use stats::*;
mod state;
pub use state::*;
mod dual;
pub use dual::*;
mod buffer;
pub(crate) use buffer::*;
mod rollout;
use rollout::*;
mod update;
use update::*;
mod act;
use act::*;
/// Both network backends through the agent: determinism, checkpoints, and
/// interchangeable states.
#[cfg(test)]
mod backend_tests;

/// The PPO-Lagrangian agent: networks, optimisers, normalisers and ν.
#[derive(Debug, Clone)]
pub struct PpoLagrangian {
    cfg: PpoConfig,
    obs_dim: usize,
    act_dim: usize,
    n_codes: usize,
    action_low: Vec<f64>,
    action_high: Vec<f64>,
    pi: Net,
    vf: Net,
    cvf: Net,
    log_std: Vec<f32>,
    opt_pi: Adam,
    opt_log_std: Adam,
    opt_vf: Adam,
    opt_cvf: Adam,
    obs_rms: RunningMeanStd,
    ret_rms: RunningMeanStd,
    cost_rms: RunningMeanStd,
    nu: f64,
    dual_adam: DualAdam,
    rng: Rng,
    env_steps: u64,
    updates: u64,
}

pub(crate) use crate::seed::standard_normal;

impl PpoLagrangian {
    /// A fresh agent for observations of `obs_dim`, actions of `act_dim` in the box
    /// `[action_low, action_high]`, conditioned on one of `n_codes` codes.
    pub fn new(
        cfg: &PpoConfig,
        obs_dim: usize,
        act_dim: usize,
        n_codes: usize,
        action_low: &[f64],
        action_high: &[f64],
        seed: u64,
    ) -> Result<Self, RlError> {
        cfg.validate()?;
        check_dims(obs_dim, act_dim, n_codes, action_low, action_high)?;
        let in_dim = obs_dim + n_codes;
        let tree = SeedTree::new(seed).child("ppo");
        let pi = Net::orthogonal(
            cfg.backend,
            &net_spec(in_dim, &cfg.hidden, act_dim),
            &gains(&cfg.hidden, 0.01),
            tree.seed("pi"),
        )?;
        let vf = Net::orthogonal(
            cfg.backend,
            &net_spec(in_dim, &cfg.hidden, 1),
            &gains(&cfg.hidden, 1.0),
            tree.seed("vf"),
        )?;
        let cvf = Net::orthogonal(
            cfg.backend,
            &net_spec(in_dim, &cfg.hidden, 1),
            &gains(&cfg.hidden, 1.0),
            tree.seed("cvf"),
        )?;
        let adam = Adam::new(AdamConfig {
            lr: cfg.lr,
            eps: cfg.adam_eps,
            ..AdamConfig::default()
        });
        Ok(PpoLagrangian {
            cfg: cfg.clone(),
            obs_dim,
            act_dim,
            n_codes,
            action_low: action_low.to_vec(),
            action_high: action_high.to_vec(),
            pi,
            vf,
            cvf,
            log_std: vec![cfg.log_std_init as f32; act_dim],
            opt_pi: adam.clone(),
            opt_log_std: adam.clone(),
            opt_vf: adam.clone(),
            opt_cvf: adam,
            obs_rms: RunningMeanStd::new(obs_dim, SB3_INITIAL_COUNT),
            ret_rms: RunningMeanStd::new(1, SB3_INITIAL_COUNT),
            cost_rms: RunningMeanStd::new(1, SB3_INITIAL_COUNT),
            nu: cfg.nu_init,
            dual_adam: DualAdam::new(cfg.nu_init),
            rng: tree.rng("sampling"),
            env_steps: 0,
            updates: 0,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    /// Length of an observation (without the code).
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Length of an action.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Number of codes the agent is conditioned on.
    pub fn n_codes(&self) -> usize {
        self.n_codes
    }

    /// The Lagrange multiplier ν.
    pub fn nu(&self) -> f64 {
        self.nu
    }

    /// Total env steps learned from.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// PPO updates done.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The state-independent log standard deviation of each action dimension.
    pub fn log_std(&self) -> &[f32] {
        &self.log_std
    }

    /// The observation normaliser's statistics.
    pub fn obs_stats(&self) -> &RunningMeanStd {
        &self.obs_rms
    }
}
