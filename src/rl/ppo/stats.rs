//! Statistics of episodes, rollouts and `learn` calls.

use serde::{Deserialize, Serialize};

/// One finished episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// The code the policy was conditioned on (the agent type whose true cost is tracked).
    pub code: usize,
    /// Sum of the environment's rewards (no shaping bonus, unnormalised).
    pub reward: f64,
    /// Sum of the rewards strictly before the first step whose true cost for `code` is > 0.
    pub feasible_reward: f64,
    /// Some step had true cost > 0 for `code`.
    pub violated: bool,
    /// Steps in the episode.
    pub length: usize,
    /// The agent's env-step counter when the episode ended (this step included).
    pub env_steps_total: u64,
    /// It ended by the horizon (rather than a termination).
    pub truncated: bool,
}

/// Diagnostics of one rollout and the update after it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutStats {
    /// The agent's env-step counter after this rollout.
    pub env_steps_total: u64,
    /// Mean raw per-step cost of the rollout (what the dual sees).
    pub mean_cost: f64,
    /// ν used by this update (after the dual step).
    pub nu: f64,
    /// Mean approximate KL divergence between the old and new policy over the update's minibatches.
    pub approx_kl: f64,
    /// Mean fraction of samples whose probability ratio was clipped.
    pub clip_fraction: f64,
    /// Mean policy loss over the update's minibatches.
    pub policy_loss: f64,
    /// Mean reward-value loss over the update's minibatches.
    pub value_loss: f64,
    /// Mean cost-value loss over the update's minibatches.
    pub cost_value_loss: f64,
    /// Mean policy entropy over the update's minibatches.
    pub entropy: f64,
    /// Minibatch gradient steps taken.
    pub minibatch_steps: u64,
    /// Epochs started (the last one possibly cut by the KL stop).
    pub epochs: u64,
    /// Whether the KL stop cut the epoch loop short.
    pub early_stop: bool,
}

/// What [`PpoLagrangian::learn`](super::PpoLagrangian::learn) did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnStats {
    /// Env steps of this call.
    pub env_steps: u64,
    /// The agent's env-step counter at the end of the call.
    pub env_steps_total: u64,
    /// Rollouts = PPO updates of this call.
    pub updates: u64,
    /// Episodes finished during this call.
    pub episodes: u64,
    /// Minibatch gradient steps of this call.
    pub minibatch_steps: u64,
    /// Updates whose epoch loop the KL stop cut short.
    pub early_stops: u64,
    /// Means over this call's minibatches (approx-KL, clip fraction, losses).
    pub approx_kl: f64,
    /// Mean clip fraction over this call's minibatches.
    pub clip_fraction: f64,
    /// Mean policy loss over this call's minibatches.
    pub policy_loss: f64,
    /// Mean reward-value loss over this call's minibatches.
    pub value_loss: f64,
    /// Mean cost-value loss over this call's minibatches.
    pub cost_value_loss: f64,
    /// ν at the end.
    pub nu: f64,
    /// Mean raw per-step cost over this call's rollouts, and of the last one.
    pub mean_rollout_cost: f64,
    /// Mean raw per-step cost of the last rollout.
    pub last_rollout_cost: f64,
    /// Wall time collecting rollouts (policy forward + env steps), computing
    /// values/GAE, and in the PPO updates.
    pub rollout_seconds: f64,
    /// Wall time computing values and GAE, in seconds.
    pub advantage_seconds: f64,
    /// Wall time in the PPO updates, in seconds.
    pub update_seconds: f64,
    /// One row per rollout of this call.
    pub per_rollout: Vec<RolloutStats>,
}
