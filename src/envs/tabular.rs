//! Tabular MDPs as data: the transition structure every tabular solver
//! reads, and the sampling of an action from a tabular policy.

use crate::seed::Rng;
use rand::Rng as _;

/// A deterministic MDP: `next[s * n_actions + a]`; terminal states are absorbing with value 0.
#[derive(Debug, Clone, PartialEq)]
pub struct TabularMdp {
    /// Number of states.
    pub n_states: usize,
    /// Number of actions, the same in every state.
    pub n_actions: usize,
    /// Successor of each (state, action), indexed `s * n_actions + a`.
    pub next: Vec<usize>,
    /// Whether each state is terminal.
    pub terminal: Vec<bool>,
    /// The start state of every episode.
    pub start: usize,
}

/// Samples an action from `probs` at state `s`.
pub fn sample_action(probs: &[f64], n_actions: usize, s: usize, rng: &mut Rng) -> usize {
    let row = &probs[s * n_actions..(s + 1) * n_actions];
    let u: f64 = rng.gen();
    let mut acc = 0.0;
    for (a, &p) in row.iter().enumerate() {
        acc += p;
        if u < acc {
            return a;
        }
    }
    // Rounding left u above the total: take the last action with mass.
    row.iter().rposition(|&p| p > 0.0).unwrap_or(0)
}
