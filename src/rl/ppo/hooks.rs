//! The cost and reward-shaping hooks the learner calls at each step.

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
    /// The bonus of one (observation, action) row under code `code`.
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
