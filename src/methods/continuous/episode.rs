//! One recorded episode of a forward agent, how it is judged by each true
//! type's constraint, and the learned cost the agents train under.

use super::Standardiser;
use crate::envs::{Action, Environment};
use crate::eval;
use crate::methods::params::CostForm;
use crate::methods::MethodError;
use crate::nn::NativeMlp;
use crate::rl::ppo::{CostFn, PpoLagrangian};
use crate::seed::Rng;
use rand::RngCore as _;

/// One recorded episode.
#[derive(Debug, Clone, Default)]
pub struct EpisodeRecord {
    /// T × (obs_dim + act_dim): the raw observation before each step and the
    /// clipped action taken.
    pub x: Vec<f32>,
    /// The environment's reward of each step.
    pub rewards: Vec<f64>,
    /// T × n_types true costs (for evaluation only).
    pub costs: Vec<f64>,
    /// The root x after each step (the observation's first entry).
    pub positions: Vec<f32>,
}

impl EpisodeRecord {
    /// Number of steps T.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    /// Whether the episode has no steps.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
    /// Judged by true type `k`'s constraint, acted by code `agent`.
    pub fn judge(&self, k: usize, n_types: usize, agent: usize) -> eval::Episode {
        let violations: Vec<bool> = (0..self.len())
            .map(|t| self.costs[t * n_types + k] > 0.0)
            .collect();
        eval::Episode {
            agent_type: k,
            agent,
            reward: self.rewards.iter().sum(),
            feasible_reward: eval::feasible_reward(&self.rewards, &violations),
            violated: violations.iter().any(|&v| v),
            reached: false,
            length: self.len(),
        }
    }
}

/// Runs one episode of `agent` acting as `code` (frozen normalisation).
pub fn record_episode(
    agent: &PpoLagrangian,
    env: &mut dyn Environment,
    code: usize,
    deterministic: bool,
    rng: &mut Rng,
) -> Result<EpisodeRecord, MethodError> {
    let mut obs = env.reset(rng.next_u64());
    let mut rec = EpisodeRecord::default();
    let limit = env.horizon().max(1).saturating_mul(1000);
    loop {
        let a = agent
            .act(&obs, code, deterministic, rng)
            .map_err(|e| MethodError::Other(e.to_string()))?;
        rec.x.extend(obs.iter().chain(&a).map(|&v| v as f32));
        let step = env.step(&Action::Continuous(a));
        rec.rewards.push(step.reward);
        rec.costs.extend_from_slice(&step.costs);
        rec.positions
            .push(step.obs.first().copied().unwrap_or(0.0) as f32);
        obs = step.obs;
        if step.done || rec.len() >= limit {
            return Ok(rec);
        }
    }
}

/// The learned cost of one code: c = form(φ(standardised (s, a))).
pub struct PhiCost<'a> {
    pub phi: &'a NativeMlp,
    pub norm: &'a Standardiser,
    pub form: CostForm,
}

impl CostFn for PhiCost<'_> {
    fn cost(&self, obs: &[f64], action: &[f64], _: &[f64], _: &[f64], _: usize) -> f64 {
        let x = self.norm.row(obs, action);
        self.form.cost(self.phi.forward(&x, 1)[0] as f64)
    }
}
