//! PPO-Lagrangian (constrained PPO) for continuous control: the forward solver
//! that trains the MuJoCo experts on the true cost and, later, MMICRL's forward
//! policies on a learned cost.
//!
//! It follows the authors' reference (an SB3 fork) except where noted:
//!
//! * separate policy, reward-value and cost-value MLPs (`hidden`, Tanh), SB3's
//!   orthogonal init (gains √2 hidden, 0.01 action mean, 1 value heads, zero
//!   biases), a diagonal Gaussian with a state-independent `log_std`;
//! * the networks run on [`NativeMlp`] (default) or the dfdx [`Mlp`]
//!   (`backend`); both have the same init and parameter layout;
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

pub mod bench;
mod gae;
mod loss;
mod normalise;
#[cfg(test)]
mod tests;

use std::time::Instant;

use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::envs::{Action, ActionSpace, Environment};
use crate::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec, NativeMlp, NnError};
use crate::seed::{Rng, SeedTree};

pub use gae::{gae, StepEnd};
pub use loss::{
    clip_grad_norm, clipped_surrogate, gaussian_entropy, gaussian_log_prob, gaussian_log_prob_grad,
    policy_loss, value_loss, PolicyLoss, PolicyMinibatch, LN_2PI,
};
pub use normalise::{RunningMeanStd, NORM_EPS, SB3_INITIAL_COUNT};

/// Errors of PPO-Lagrangian (bad configuration, mismatched environments, a
/// diverged update, an unreadable state).
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    #[error("invalid PPO config: {0}")]
    InvalidConfig(String),
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    #[error("environment `{env}` does not match the agent: {what}")]
    EnvMismatch { env: String, what: String },
    #[error("non-finite {what} (update {update})")]
    NonFinite { what: String, update: u64 },
    #[error("invalid PPO state: {0}")]
    InvalidState(String),
    #[error(transparent)]
    Nn(#[from] NnError),
}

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
    pub n_epochs: usize,
    /// PPO clip range ε.
    pub clip_range: f64,
    /// Early stop of the epoch loop at approx-KL > 1.5·target_kl; `None` disables.
    pub target_kl: Option<f64>,
    pub gamma: f64,
    pub gae_lambda: f64,
    pub cost_gamma: f64,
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
    pub ent_coef: f64,
    pub vf_coef: f64,
    pub max_grad_norm: f64,
    pub log_std_init: f64,
    pub normalise_obs: bool,
    pub normalise_reward: bool,
    /// Scale the costs that the cost critic and the cost advantages see by the
    /// std of their discounted return (VecNormalize's `norm_cost`, as the
    /// reference's experts and forward agents do). The dual always sees raw costs.
    pub normalise_cost: bool,
    /// Standardise the reward advantages per minibatch (SB3's default).
    pub normalise_advantage: bool,
    pub clip_obs: f64,
    pub clip_reward: f64,
    /// Which implementation trains the three networks (same parameters and
    /// Adam layout, so checkpoints load into either).
    pub backend: NetBackend,
}

/// The implementation of PPO's networks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NetBackend {
    /// [`NativeMlp`]: plain-Rust kernels and a rational tanh. At PPO's sizes
    /// its forward and backward passes are about 5× faster than dfdx's and a
    /// whole update about 3.5× (the shared f64 Adam step is then a third of it).
    #[default]
    Native,
    /// The dfdx [`Mlp`] (the reference).
    Dfdx,
}

/// One of PPO's networks on either backend.
#[derive(Debug, Clone)]
enum Net {
    Native(NativeMlp),
    Dfdx(Mlp),
}

impl Net {
    fn orthogonal(
        backend: NetBackend,
        spec: &MlpSpec,
        gains: &[f64],
        seed: u64,
    ) -> Result<Net, NnError> {
        Ok(match backend {
            NetBackend::Native => Net::Native(NativeMlp::try_new_orthogonal(spec, gains, seed)?),
            NetBackend::Dfdx => Net::Dfdx(Mlp::try_new_orthogonal(spec, gains, seed)?),
        })
    }

    fn from_params(backend: NetBackend, spec: &MlpSpec, params: &[f32]) -> Result<Net, NnError> {
        Ok(match backend {
            NetBackend::Native => Net::Native(NativeMlp::try_from_params(spec, params)?),
            NetBackend::Dfdx => {
                let mut m = Mlp::try_new(spec, 0)?;
                m.set_params(params)?;
                Net::Dfdx(m)
            }
        })
    }

    fn forward(&self, x: &[f32], n: usize) -> Vec<f32> {
        match self {
            Net::Native(m) => m.forward(x, n),
            Net::Dfdx(m) => m.forward(x, n),
        }
    }

    fn forward_then_grad<F>(&self, x: &[f32], n: usize, grad_of_output: F) -> (Vec<f32>, Vec<f32>)
    where
        F: FnOnce(&[f32]) -> Vec<f32>,
    {
        match self {
            Net::Native(m) => m.forward_then_grad(x, n, grad_of_output),
            Net::Dfdx(m) => m.forward_then_grad(x, n, grad_of_output),
        }
    }

    fn apply_grad(&mut self, grad: &[f32], opt: &mut Adam) -> Result<(), NnError> {
        match self {
            Net::Native(m) => m.apply_grad(grad, opt),
            Net::Dfdx(m) => m.apply_grad(grad, opt),
        }
    }

    fn params(&self) -> Vec<f32> {
        match self {
            Net::Native(m) => m.params(),
            Net::Dfdx(m) => m.params(),
        }
    }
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

/// The per-step cost the agent constrains (raw: it feeds the cost critic and the dual).
pub trait CostFn {
    /// `obs` is the raw observation the action was taken in, `action` the clipped
    /// action applied, `next_obs` the raw observation it led to (the final one at
    /// the end of an episode), `true_costs` the environment's true cost per type.
    fn cost(
        &self,
        obs: &[f64],
        action: &[f64],
        next_obs: &[f64],
        true_costs: &[f64],
        code: usize,
    ) -> f64;
}

/// The environment's true cost of agent type `code` (for training experts).
#[derive(Debug, Clone, Copy, Default)]
pub struct TrueCost;

impl CostFn for TrueCost {
    fn cost(&self, _: &[f64], _: &[f64], _: &[f64], true_costs: &[f64], code: usize) -> f64 {
        true_costs.get(code).copied().unwrap_or(0.0)
    }
}

/// No cost at all (plain PPO, whatever ν is).
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroCost;

impl CostFn for ZeroCost {
    fn cost(&self, _: &[f64], _: &[f64], _: &[f64], _: &[f64], _: usize) -> f64 {
        0.0
    }
}

/// A bonus added to the environment reward before normalisation
/// (MMICRL's contrastive term).
pub trait RewardShaper {
    fn bonus(&self, obs: &[f64], action: &[f64], code: usize) -> f64;
    /// The bonuses of `n` rows at once (`obs` is n × obs_dim, `actions`
    /// n × act_dim): a rollout's worth in one call, for shapers whose model
    /// costs per call rather than per row. The default goes row by row.
    fn bonus_batch(&self, obs: &[f64], actions: &[f64], n: usize, code: usize) -> Vec<f64> {
        let (od, ad) = (obs.len() / n.max(1), actions.len() / n.max(1));
        (0..n)
            .map(|i| {
                self.bonus(
                    &obs[i * od..(i + 1) * od],
                    &actions[i * ad..(i + 1) * ad],
                    code,
                )
            })
            .collect()
    }
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    pub code: usize,
    /// Sum of the environment's rewards (no shaping bonus, unnormalised).
    pub reward: f64,
    /// Sum of the rewards strictly before the first step whose true cost for `code` is > 0.
    pub feasible_reward: f64,
    /// Some step had true cost > 0 for `code`.
    pub violated: bool,
    pub length: usize,
    /// The agent's env-step counter when the episode ended (this step included).
    pub env_steps_total: u64,
    /// It ended by the horizon (rather than a termination).
    pub truncated: bool,
}

/// Diagnostics of one rollout and the update after it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutStats {
    pub env_steps_total: u64,
    /// Mean raw per-step cost of the rollout (what the dual sees).
    pub mean_cost: f64,
    /// ν used by this update (after the dual step).
    pub nu: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub cost_value_loss: f64,
    pub entropy: f64,
    /// Minibatch gradient steps taken.
    pub minibatch_steps: u64,
    /// Epochs started (the last one possibly cut by the KL stop).
    pub epochs: u64,
    pub early_stop: bool,
}

/// What [`PpoLagrangian::learn`] did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnStats {
    /// Env steps of this call.
    pub env_steps: u64,
    pub env_steps_total: u64,
    /// Rollouts = PPO updates of this call.
    pub updates: u64,
    pub episodes: u64,
    pub minibatch_steps: u64,
    pub early_stops: u64,
    /// Means over this call's minibatches (approx-KL, clip fraction, losses).
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub cost_value_loss: f64,
    /// ν at the end.
    pub nu: f64,
    /// Mean raw per-step cost over this call's rollouts, and of the last one.
    pub mean_rollout_cost: f64,
    pub last_rollout_cost: f64,
    /// Wall time collecting rollouts (policy forward + env steps), computing
    /// values/GAE, and in the PPO updates.
    pub rollout_seconds: f64,
    pub advantage_seconds: f64,
    pub update_seconds: f64,
    pub per_rollout: Vec<RolloutStats>,
}

/// A ChaCha8 generator's exact position.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    pub word_pos_hi: u64,
    pub word_pos_lo: u64,
}

impl RngState {
    pub fn of(rng: &Rng) -> RngState {
        let pos = rng.get_word_pos();
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos_hi: (pos >> 64) as u64,
            word_pos_lo: pos as u64,
        }
    }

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
    pub config: PpoConfig,
    pub obs_dim: usize,
    pub act_dim: usize,
    pub n_codes: usize,
    pub action_low: Vec<f64>,
    pub action_high: Vec<f64>,
    pub pi: Vec<f32>,
    pub vf: Vec<f32>,
    pub cvf: Vec<f32>,
    pub log_std: Vec<f32>,
    pub opt_pi: Adam,
    pub opt_log_std: Adam,
    pub opt_vf: Adam,
    pub opt_cvf: Adam,
    pub obs_rms: RunningMeanStd,
    pub ret_rms: RunningMeanStd,
    pub cost_rms: RunningMeanStd,
    pub nu: f64,
    #[serde(default)]
    pub dual_adam: Option<DualAdam>,
    pub rng: RngState,
    pub env_steps: u64,
    pub updates: u64,
}

/// The dual variable's update rule (see [`PpoConfig::dual`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DualRule {
    #[default]
    Adam,
    Sgd,
}

/// Adam on θ with ν = softplus(θ) (torch's defaults β 0.9/0.999, ε 1e-8).
/// Adam normalises the step, so ν moves by about lr per rollout however small
/// the cost: plain ascent barely moves on a rare, short violation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DualAdam {
    pub theta: f64,
    pub m: f64,
    pub v: f64,
    pub t: u64,
}

impl DualAdam {
    pub fn new(nu: f64) -> DualAdam {
        // softplus⁻¹(ν) = ln(e^ν − 1); ν ≈ 0 maps to a very negative θ.
        let theta = if nu > 1e-9 { nu.exp_m1().ln() } else { -20.0 };
        DualAdam {
            theta,
            m: 0.0,
            v: 0.0,
            t: 0,
        }
    }
    pub fn nu(&self) -> f64 {
        // Stable softplus.
        self.theta.max(0.0) + (-self.theta.abs()).exp().ln_1p()
    }
    /// One step on −ν·excess; returns the new ν.
    pub fn step(&mut self, excess: f64, lr: f64) -> f64 {
        let sig = 1.0 / (1.0 + (-self.theta).exp());
        let g = -excess * sig;
        self.t += 1;
        self.m = 0.9 * self.m + 0.1 * g;
        self.v = 0.999 * self.v + 0.001 * g * g;
        let mh = self.m / (1.0 - 0.9f64.powi(self.t as i32));
        let vh = self.v / (1.0 - 0.999f64.powi(self.t as i32));
        self.theta -= lr * mh / (vh.sqrt() + 1e-8);
        self.nu()
    }
}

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

fn net_spec(input: usize, hidden: &[usize], output: usize) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        hidden_activation: Activation::Tanh,
        output_activation: Activation::Identity,
    }
}

fn gains(hidden: &[usize], head: f64) -> Vec<f64> {
    let mut g = vec![std::f64::consts::SQRT_2; hidden.len()];
    g.push(head);
    g
}

/// The per-tensor lengths of an MLP's parameters (what its Adam's moments hold).
fn tensor_layout(spec: &MlpSpec) -> Vec<usize> {
    spec.widths()
        .windows(2)
        .flat_map(|io| [io[0] * io[1], io[1]])
        .collect()
}

/// The rollout storage, interleaved: step `t` of env `e` at row `t * n_envs + e`.
pub(crate) struct Buffer {
    pub(crate) n_envs: usize,
    pub(crate) in_dim: usize,
    pub(crate) act_dim: usize,
    /// Policy/value inputs: normalised obs ++ one-hot code, `N × in_dim`.
    pub(crate) inputs: Vec<f32>,
    /// Unclipped sampled actions, `N × act_dim`.
    pub(crate) actions: Vec<f64>,
    pub(crate) logp: Vec<f64>,
    /// Rewards after shaping and normalisation.
    pub(crate) rewards: Vec<f64>,
    /// Raw costs (the dual's measure).
    pub(crate) costs: Vec<f64>,
    /// The costs the cost critic learns: raw, or scaled (`normalise_cost`).
    pub(crate) critic_costs: Vec<f64>,
    pub(crate) ends: Vec<StepEnd>,
    /// Rows that were truncated, with the inputs of their final observations.
    pub(crate) terminal_rows: Vec<usize>,
    pub(crate) terminal_inputs: Vec<f32>,
    /// Inputs after the last step, `n_envs × in_dim`.
    pub(crate) last_inputs: Vec<f32>,
    pub(crate) adv: Vec<f64>,
    pub(crate) cost_adv: Vec<f64>,
    pub(crate) returns: Vec<f64>,
    pub(crate) cost_returns: Vec<f64>,
}

impl Buffer {
    pub(crate) fn new(n_rows: usize, n_envs: usize, in_dim: usize, act_dim: usize) -> Buffer {
        Buffer {
            n_envs,
            in_dim,
            act_dim,
            inputs: vec![0.0; n_rows * in_dim],
            actions: vec![0.0; n_rows * act_dim],
            logp: vec![0.0; n_rows],
            rewards: vec![0.0; n_rows],
            costs: vec![0.0; n_rows],
            critic_costs: vec![0.0; n_rows],
            ends: vec![StepEnd::Continue; n_rows],
            terminal_rows: Vec::new(),
            terminal_inputs: Vec::new(),
            last_inputs: vec![0.0; n_envs * in_dim],
            adv: vec![0.0; n_rows],
            cost_adv: vec![0.0; n_rows],
            returns: vec![0.0; n_rows],
            cost_returns: vec![0.0; n_rows],
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.logp.len()
    }
}

/// Per-env episode bookkeeping during `learn`.
#[derive(Debug, Clone, Copy, Default)]
struct EpisodeAcc {
    reward: f64,
    feasible: f64,
    violated: bool,
    length: usize,
}

/// The vectorised environments' live state across the rollouts of one `learn` call.
struct Live {
    /// Raw current observations, `n_envs × obs_dim`.
    raw: Vec<f64>,
    /// Their network inputs (normalised when received), `n_envs × in_dim`.
    inputs: Vec<f32>,
    /// SB3 VecNormalize's discounted returns, for reward scaling.
    returns: Vec<f64>,
    /// The same for the costs.
    cost_returns: Vec<f64>,
    episodes: Vec<EpisodeAcc>,
    actions: Vec<Action>,
}

/// Accumulated diagnostics of one update.
#[derive(Debug, Default)]
struct UpdateAcc {
    kl: f64,
    clip: f64,
    pl: f64,
    vl: f64,
    cvl: f64,
    ent: f64,
    /// Minibatches whose policy loss was evaluated (including an early-stopped one).
    evaluated: u64,
    steps: u64,
    epochs: u64,
    early_stop: bool,
}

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

    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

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

    pub fn log_std(&self) -> &[f32] {
        &self.log_std
    }

    /// The observation normaliser's statistics.
    pub fn obs_stats(&self) -> &RunningMeanStd {
        &self.obs_rms
    }

    /// One projected dual-ascent step on the mean raw per-step cost of a rollout:
    /// Moves the dual's budget (a learned-cost method's per-iteration budget).
    pub fn set_budget(&mut self, budget: f64) -> Result<(), RlError> {
        if !(budget.is_finite() && budget >= 0.0) {
            return Err(RlError::InvalidArgument(format!(
                "a budget must be finite and ≥ 0, got {budget}"
            )));
        }
        self.cfg.budget = budget;
        Ok(())
    }

    /// ν ← max(0, ν + ν_lr·(mean_cost − budget)). No floor at ν_init.
    pub fn dual_update(&mut self, mean_cost: f64) -> f64 {
        let excess = mean_cost - self.cfg.budget;
        self.nu = match self.cfg.dual {
            DualRule::Sgd => (self.nu + self.cfg.nu_lr * excess).max(0.0),
            DualRule::Adam if self.cfg.nu_lr == 0.0 => self.nu,
            DualRule::Adam => self.dual_adam.step(excess, self.cfg.nu_lr),
        };
        self.nu
    }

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

    fn in_dim(&self) -> usize {
        self.obs_dim + self.n_codes
    }

    /// Normalised obs (frozen statistics) ++ one-hot code, into `out` (`in_dim`).
    fn encode(&self, raw: &[f64], code: usize, out: &mut [f32]) {
        encode_into(
            &self.obs_rms,
            self.cfg.normalise_obs,
            self.cfg.clip_obs,
            raw,
            code,
            out,
        );
    }

    fn clip_action(&self, a: &[f64], out: &mut [f64]) {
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

    fn check_env(&self, env: &dyn Environment, code: usize) -> Result<(), RlError> {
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
    fn start(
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
    fn collect(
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
        let (obs_dim, act_dim, in_dim) = (self.obs_dim, self.act_dim, self.in_dim());
        let std: Vec<f64> = self.log_std.iter().map(|&s| (s as f64).exp()).collect();
        let log_std: Vec<f64> = self.log_std.iter().map(|&s| s as f64).collect();
        let mut mean64 = vec![0.0; act_dim];
        // The shaper sees the whole rollout at once, after it is collected.
        let rows = self.cfg.n_steps * n_envs;
        let (mut sh_obs, mut sh_act) = match shaper {
            Some(_) => (
                Vec::with_capacity(rows * obs_dim),
                Vec::with_capacity(rows * act_dim),
            ),
            None => (Vec::new(), Vec::new()),
        };
        let mut dones = vec![false; rows];
        // Truncated rows whose final observations await normalisation.
        let mut pending: Vec<(usize, Vec<f64>)> = Vec::new();
        let mut next_raw = vec![0.0; obs_dim];
        let mut finished = 0u64;
        buf.terminal_rows.clear();
        buf.terminal_inputs.clear();
        for t in 0..self.cfg.n_steps {
            let row0 = t * n_envs;
            let mean = self.pi.forward(&live.inputs, n_envs);
            buf.inputs[row0 * in_dim..(row0 + n_envs) * in_dim].copy_from_slice(&live.inputs);
            for (e, env) in envs.iter_mut().enumerate() {
                let i = row0 + e;
                for (m64, &m) in mean64.iter_mut().zip(&mean[e * act_dim..(e + 1) * act_dim]) {
                    *m64 = m as f64;
                }
                let a = &mut buf.actions[i * act_dim..(i + 1) * act_dim];
                for j in 0..act_dim {
                    a[j] = mean64[j] + std[j] * standard_normal(&mut self.rng);
                }
                buf.logp[i] = gaussian_log_prob(a, &mean64, &log_std);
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
                if shaper.is_some() {
                    sh_obs.extend_from_slice(obs);
                    sh_act.extend_from_slice(applied);
                }
                buf.costs[i] = c;
                buf.rewards[i] = step.reward;
                self.env_steps += 1;
                let acc = &mut live.episodes[e];
                acc.add(step.reward, step.costs[code]);
                dones[i] = step.done;
                if step.done {
                    finished += 1;
                    buf.ends[i] = if step.truncated {
                        pending.push((i, step.obs));
                        StepEnd::Truncated
                    } else {
                        StepEnd::Terminated
                    };
                    on_episode(&acc.finish(code, self.env_steps, step.truncated));
                    *acc = EpisodeAcc::default();
                    let reset = env.reset(rng.next_u64());
                    check_obs(env.name(), &reset, obs_dim)?;
                    next_raw.copy_from_slice(&reset);
                } else {
                    buf.ends[i] = StepEnd::Continue;
                    next_raw.copy_from_slice(&step.obs);
                }
                live.raw[e * obs_dim..(e + 1) * obs_dim].copy_from_slice(&next_raw);
            }
            // VecNormalize: update with the observations to act on next, then
            // normalise them (and any final observations) with the new statistics.
            if self.cfg.normalise_obs {
                self.obs_rms.update(&live.raw);
            }
            for e in 0..n_envs {
                encode_into(
                    &self.obs_rms,
                    self.cfg.normalise_obs,
                    self.cfg.clip_obs,
                    &live.raw[e * obs_dim..(e + 1) * obs_dim],
                    code,
                    &mut live.inputs[e * in_dim..(e + 1) * in_dim],
                );
            }
            for (i, final_obs) in pending.drain(..) {
                let start = buf.terminal_inputs.len();
                buf.terminal_inputs.resize(start + in_dim, 0.0);
                encode_into(
                    &self.obs_rms,
                    self.cfg.normalise_obs,
                    self.cfg.clip_obs,
                    &final_obs,
                    code,
                    &mut buf.terminal_inputs[start..],
                );
                buf.terminal_rows.push(i);
            }
            // The same scaling for the costs: a rare violation then weighs as
            // much in the cost advantages as a frequent one.
            let costs = &buf.costs[row0..row0 + n_envs];
            if self.cfg.normalise_cost {
                for (ret, &c) in live.cost_returns.iter_mut().zip(costs) {
                    *ret = *ret * self.cfg.cost_gamma + c;
                }
                self.cost_rms.update(&live.cost_returns);
                for e in 0..n_envs {
                    buf.critic_costs[row0 + e] =
                        self.cost_rms.scale(costs[e], self.cfg.clip_reward);
                    if dones[row0 + e] {
                        live.cost_returns[e] = 0.0;
                    }
                }
            } else {
                buf.critic_costs[row0..row0 + n_envs].copy_from_slice(costs);
            }
        }
        buf.last_inputs.copy_from_slice(&live.inputs);
        // The shaping bonus of every step, in one call.
        if let Some(sh) = shaper {
            let bonus = sh.bonus_batch(&sh_obs, &sh_act, rows, code);
            if let Some(b) = bonus.iter().find(|b| !b.is_finite()) {
                return Err(RlError::NonFinite {
                    what: format!("reward bonus ({b})"),
                    update: self.updates,
                });
            }
            for (r, b) in buf.rewards[..rows].iter_mut().zip(&bonus) {
                *r += b;
            }
        }
        // VecNormalize's reward scaling by the std of the discounted return,
        // step by step in rollout order (nothing during the rollout reads it).
        if self.cfg.normalise_reward {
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
        Ok(finished)
    }

    /// Values of every stored input (one batched forward per net), then GAE.
    fn compute_advantages(&self, buf: &mut Buffer) {
        let n = buf.len();
        let n_envs = buf.n_envs;
        let to64 = |v: Vec<f32>| -> Vec<f64> { v.into_iter().map(f64::from).collect() };
        let values = to64(self.vf.forward(&buf.inputs, n));
        let cvalues = to64(self.cvf.forward(&buf.inputs, n));
        let last_v = to64(self.vf.forward(&buf.last_inputs, n_envs));
        let last_cv = to64(self.cvf.forward(&buf.last_inputs, n_envs));
        let k = buf.terminal_rows.len();
        let mut term_v = vec![0.0; n];
        let mut term_cv = vec![0.0; n];
        if k > 0 {
            let tv = self.vf.forward(&buf.terminal_inputs, k);
            let tcv = self.cvf.forward(&buf.terminal_inputs, k);
            for (j, &row) in buf.terminal_rows.iter().enumerate() {
                term_v[row] = tv[j] as f64;
                term_cv[row] = tcv[j] as f64;
            }
        }
        let (g, l) = (self.cfg.gamma, self.cfg.gae_lambda);
        buf.adv = gae(
            &buf.rewards,
            &values,
            &buf.ends,
            &term_v,
            &last_v,
            n_envs,
            g,
            l,
        );
        let (g, l) = (self.cfg.cost_gamma, self.cfg.cost_gae_lambda);
        buf.cost_adv = gae(
            &buf.critic_costs,
            &cvalues,
            &buf.ends,
            &term_cv,
            &last_cv,
            n_envs,
            g,
            l,
        );
        buf.returns = buf.adv.iter().zip(&values).map(|(a, v)| a + v).collect();
        buf.cost_returns = buf
            .cost_adv
            .iter()
            .zip(&cvalues)
            .map(|(a, v)| a + v)
            .collect();
    }

    /// The PPO epochs over a filled buffer (advantages and targets computed).
    fn update(&mut self, buf: &Buffer) -> Result<UpdateAcc, RlError> {
        let n = buf.len();
        let (in_dim, act_dim) = (buf.in_dim, buf.act_dim);
        let bs = self.cfg.batch_size.min(n).max(1);
        let (clip, nu, ent_coef) = (self.cfg.clip_range, self.nu, self.cfg.ent_coef);
        let (vf_coef, max_norm) = (self.cfg.vf_coef, self.cfg.max_grad_norm);
        let kl_limit = self.cfg.target_kl.map(|k| 1.5 * k);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut x = Vec::with_capacity(bs * in_dim);
        let mut acts = Vec::with_capacity(bs * act_dim);
        let (mut logp_old, mut adv, mut cadv) = (
            Vec::with_capacity(bs),
            Vec::with_capacity(bs),
            Vec::with_capacity(bs),
        );
        let (mut ret, mut cret) = (Vec::with_capacity(bs), Vec::with_capacity(bs));
        let mut mean64: Vec<f64> = Vec::with_capacity(bs * act_dim);
        let mut acc = UpdateAcc::default();
        let non_finite = |what: &str, update: u64| RlError::NonFinite {
            what: what.to_string(),
            update,
        };
        'epochs: for _ in 0..self.cfg.n_epochs {
            acc.epochs += 1;
            shuffle(&mut idx, &mut self.rng);
            for chunk in idx.chunks(bs) {
                let b = chunk.len();
                x.clear();
                acts.clear();
                logp_old.clear();
                adv.clear();
                cadv.clear();
                ret.clear();
                cret.clear();
                for &i in chunk {
                    x.extend_from_slice(&buf.inputs[i * in_dim..(i + 1) * in_dim]);
                    acts.extend_from_slice(&buf.actions[i * act_dim..(i + 1) * act_dim]);
                    logp_old.push(buf.logp[i]);
                    adv.push(buf.adv[i]);
                    cadv.push(buf.cost_adv[i]);
                    ret.push(buf.returns[i]);
                    cret.push(buf.cost_returns[i]);
                }
                if self.cfg.normalise_advantage && b > 1 {
                    let m = adv.iter().sum::<f64>() / b as f64;
                    let var = adv.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (b - 1) as f64;
                    let inv = 1.0 / (var.sqrt() + 1e-8);
                    for a in adv.iter_mut() {
                        *a = (*a - m) * inv;
                    }
                }
                let cm = cadv.iter().sum::<f64>() / b as f64;
                for a in cadv.iter_mut() {
                    *a -= cm;
                }

                // Policy.
                let log_std: Vec<f64> = self.log_std.iter().map(|&s| s as f64).collect();
                let mut out: Option<PolicyLoss> = None;
                let (_, mut g_pi) = self.pi.forward_then_grad(&x, b, |mean| {
                    mean64.clear();
                    mean64.extend(mean.iter().map(|&m| m as f64));
                    let mb = PolicyMinibatch {
                        actions: &acts,
                        logp_old: &logp_old,
                        adv: &adv,
                        cost_adv: &cadv,
                    };
                    let o = policy_loss(&mean64, &log_std, mb, nu, clip, ent_coef);
                    let g = o.d_mean.iter().map(|&d| d as f32).collect();
                    out = Some(o);
                    g
                });
                let Some(o) = out else {
                    return Err(non_finite("policy loss (not computed)", self.updates));
                };
                if !o.loss.is_finite() {
                    return Err(non_finite("policy loss", self.updates));
                }
                acc.evaluated += 1;
                acc.kl += o.approx_kl;
                acc.clip += o.clip_fraction;
                acc.pl += o.loss;
                acc.ent += o.entropy;
                if kl_limit.is_some_and(|lim| o.approx_kl > lim) {
                    acc.early_stop = true;
                    break 'epochs;
                }
                let mut g_ls: Vec<f32> = o.d_log_std.iter().map(|&d| d as f32).collect();
                let norm = clip_grad_norm(&mut [&mut g_pi, &mut g_ls], max_norm);
                if !norm.is_finite() {
                    return Err(non_finite("policy gradient", self.updates));
                }
                self.pi.apply_grad(&g_pi, &mut self.opt_pi)?;
                let mut ls = [std::mem::take(&mut self.log_std)];
                self.opt_log_std.step(&mut ls, &[g_ls]);
                let [ls] = ls;
                self.log_std = ls;

                // Reward and cost values.
                let mut vl = 0.0;
                let (_, mut g_vf) = self.vf.forward_then_grad(&x, b, |v| {
                    let (l, g) = value_loss(v, &ret, vf_coef);
                    vl = l;
                    g
                });
                let mut cvl = 0.0;
                let (_, mut g_cvf) = self.cvf.forward_then_grad(&x, b, |v| {
                    let (l, g) = value_loss(v, &cret, vf_coef);
                    cvl = l;
                    g
                });
                let n1 = clip_grad_norm(&mut [&mut g_vf], max_norm);
                let n2 = clip_grad_norm(&mut [&mut g_cvf], max_norm);
                if !(n1.is_finite() && n2.is_finite()) {
                    return Err(non_finite("value gradient", self.updates));
                }
                self.vf.apply_grad(&g_vf, &mut self.opt_vf)?;
                self.cvf.apply_grad(&g_cvf, &mut self.opt_cvf)?;
                acc.vl += vl;
                acc.cvl += cvl;
                acc.steps += 1;
            }
        }
        self.updates += 1;
        Ok(acc)
    }
}

/// Normalised obs ++ one-hot code (free function so it can borrow the
/// normaliser while the agent's other fields are borrowed mutably).
fn encode_into(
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

/// Fisher–Yates with indices from 53-bit uniforms (pinned by this code and ChaCha8).
fn shuffle(idx: &mut [usize], rng: &mut Rng) {
    for i in (1..idx.len()).rev() {
        let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let j = ((u * (i + 1) as f64) as usize).min(i);
        idx.swap(i, j);
    }
}

impl EpisodeAcc {
    fn add(&mut self, reward: f64, true_cost: f64) {
        if true_cost > 0.0 {
            self.violated = true;
        }
        if !self.violated {
            self.feasible += reward;
        }
        self.reward += reward;
        self.length += 1;
    }

    fn finish(&self, code: usize, env_steps_total: u64, truncated: bool) -> EpisodeStats {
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

fn check_dims(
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

fn check_obs(env: &str, obs: &[f64], obs_dim: usize) -> Result<(), RlError> {
    if obs.len() != obs_dim {
        return Err(RlError::EnvMismatch {
            env: env.to_string(),
            what: format!("observation of length {} (obs_dim {obs_dim})", obs.len()),
        });
    }
    Ok(())
}

fn check_step(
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

/// Both network backends through the agent: determinism, checkpoints, and
/// interchangeable states.
#[cfg(test)]
mod backend_tests {
    use super::bench::{SyntheticEnv, BENCH_ACT_DIM, BENCH_OBS_DIM};
    use super::*;

    const BACKENDS: [NetBackend; 2] = [NetBackend::Native, NetBackend::Dfdx];

    fn cfg(backend: NetBackend) -> PpoConfig {
        PpoConfig {
            n_steps: 64,
            batch_size: 32,
            n_epochs: 2,
            backend,
            ..PpoConfig::default()
        }
    }

    fn agent(backend: NetBackend, seed: u64) -> PpoLagrangian {
        let (lo, hi) = ([-1.0; BENCH_ACT_DIM], [1.0; BENCH_ACT_DIM]);
        PpoLagrangian::new(
            &cfg(backend),
            BENCH_OBS_DIM,
            BENCH_ACT_DIM,
            2,
            &lo,
            &hi,
            seed,
        )
        .expect("valid agent")
    }

    fn learn(a: &mut PpoLagrangian, steps: usize, rng: &mut Rng) {
        let mut envs: Vec<Box<dyn Environment>> = (0..2)
            .map(|_| Box::new(SyntheticEnv::new(50)) as Box<dyn Environment>)
            .collect();
        a.learn(&mut envs, 0, steps, &TrueCost, None, rng, &mut |_| {})
            .expect("learn");
    }

    fn json(a: &PpoLagrangian) -> String {
        serde_json::to_string(&a.state()).expect("state serialises")
    }

    fn max_diff(a: &[f32], b: &[f32]) -> f32 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn same_seed_gives_bit_identical_state_on_both_backends() {
        for backend in BACKENDS {
            let run = |seed: u64| {
                let mut a = agent(backend, seed);
                learn(&mut a, 2 * 64 * 2, &mut Rng::seed_from_u64(11));
                a
            };
            let (a, b, c) = (run(5), run(5), run(6));
            assert_eq!(json(&a), json(&b), "{backend:?}");
            assert_ne!(a.pi.params(), c.pi.params(), "{backend:?}");
            assert_ne!(a.pi.params(), agent(backend, 5).pi.params(), "{backend:?}");
        }
    }

    #[test]
    fn checkpoint_resume_is_bit_identical_on_both_backends() {
        for backend in BACKENDS {
            let mut a = agent(backend, 3);
            let mut rng = Rng::seed_from_u64(4);
            learn(&mut a, 64 * 2, &mut rng);
            let text = json(&a);
            let state: PpoState = serde_json::from_str(&text).expect("state parses");
            assert_eq!(state.config.backend, backend);
            let mut b = PpoLagrangian::from_state(state).expect("valid state");
            assert_eq!(json(&b), text, "{backend:?}: state must round-trip exactly");
            let mut rng_b = rng.clone();
            learn(&mut a, 2 * 64 * 2, &mut rng);
            learn(&mut b, 2 * 64 * 2, &mut rng_b);
            assert_eq!(json(&a), json(&b), "{backend:?}");
        }
    }

    #[test]
    fn backends_share_init_and_states_and_agree_numerically() {
        let (n, d) = (agent(NetBackend::Native, 8), agent(NetBackend::Dfdx, 8));
        assert_eq!(n.pi.params(), d.pi.params());
        assert_eq!(n.vf.params(), d.vf.params());
        assert_eq!(n.cvf.params(), d.cvf.params());
        // Train on one backend, resume on the other: the same agent, up to rounding.
        let mut a = agent(NetBackend::Native, 8);
        let mut b = agent(NetBackend::Dfdx, 8);
        learn(&mut a, 64 * 2, &mut Rng::seed_from_u64(1));
        learn(&mut b, 64 * 2, &mut Rng::seed_from_u64(1));
        assert!(max_diff(&a.pi.params(), &b.pi.params()) < 1e-4);
        assert!(max_diff(&a.vf.params(), &b.vf.params()) < 1e-4);
        let mut s = a.state();
        s.config.backend = NetBackend::Dfdx;
        let c = PpoLagrangian::from_state(s).expect("native state on dfdx");
        assert!(matches!(c.pi, Net::Dfdx(_)));
        assert_eq!(c.pi.params(), a.pi.params());
        let obs: Vec<f64> = (0..3 * BENCH_OBS_DIM)
            .map(|k| (k as f64 * 0.3).sin())
            .collect();
        let mut rng = Rng::seed_from_u64(0);
        let act_a = a.act_batch(&obs, &[0, 1, 1], true, &mut rng).expect("act");
        let act_c = c.act_batch(&obs, &[0, 1, 1], true, &mut rng).expect("act");
        for (x, y) in act_a.iter().zip(&act_c) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
        // States written before the backend field existed load as native.
        let mut v: serde_json::Value = serde_json::to_value(b.state()).expect("ser");
        if let Some(cfg) = v.get_mut("config").and_then(|c| c.as_object_mut()) {
            cfg.remove("backend");
        }
        let old: PpoState = serde_json::from_value(v).expect("old state parses");
        assert_eq!(old.config.backend, NetBackend::Native);
        let back: NetBackend = serde_json::from_str("\"dfdx\"").expect("snake_case");
        assert_eq!(back, NetBackend::Dfdx);
    }
}
