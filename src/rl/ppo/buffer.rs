//! The rollout buffer, interleaved by environment.

use super::*;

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
