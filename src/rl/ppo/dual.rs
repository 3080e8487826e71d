//! The Lagrange multiplier ν: its budget and its projected-ascent or Adam update.

use super::*;
use serde::{Deserialize, Serialize};

/// The dual variable's update rule (see [`PpoConfig::dual`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DualRule {
    /// Adam on θ with ν = softplus(θ) (see [`DualAdam`]).
    #[default]
    Adam,
    /// Projected gradient ascent ν ← max(0, ν + lr·(cost − budget)).
    Sgd,
}

/// Adam on θ with ν = softplus(θ) (torch's defaults β 0.9/0.999, ε 1e-8).
/// Adam normalises the step, so ν moves by about lr per rollout however small
/// the cost: plain ascent barely moves on a rare, short violation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DualAdam {
    /// The unconstrained parameter θ, ν = softplus(θ).
    pub theta: f64,
    /// Adam's first-moment estimate.
    pub m: f64,
    /// Adam's second-moment estimate.
    pub v: f64,
    /// Adam steps taken.
    pub t: u64,
}

impl DualAdam {
    /// The state at ν = `nu` (θ = softplus⁻¹(ν); about −20 for ν ≈ 0), with zero moments.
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
    /// The current ν = softplus(θ).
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

impl PpoLagrangian {
    /// Moves the dual's budget (a learned-cost method's per-iteration budget).
    /// Fails unless `budget` is finite and ≥ 0.
    pub fn set_budget(&mut self, budget: f64) -> Result<(), RlError> {
        if !(budget.is_finite() && budget >= 0.0) {
            return Err(RlError::InvalidArgument(format!(
                "a budget must be finite and ≥ 0, got {budget}"
            )));
        }
        self.cfg.budget = budget;
        Ok(())
    }

    /// One dual step on the mean raw per-step cost of a rollout, by
    /// [`PpoConfig::dual`]: with `sgd`, ν ← max(0, ν + ν_lr·(mean_cost − budget));
    /// with `adam`, an Adam step of [`DualAdam`] (none when ν_lr is 0). No floor
    /// at ν_init. Returns the new ν.
    pub fn dual_update(&mut self, mean_cost: f64) -> f64 {
        let excess = mean_cost - self.cfg.budget;
        self.nu = match self.cfg.dual {
            DualRule::Sgd => (self.nu + self.cfg.nu_lr * excess).max(0.0),
            DualRule::Adam if self.cfg.nu_lr == 0.0 => self.nu,
            DualRule::Adam => self.dual_adam.step(excess, self.cfg.nu_lr),
        };
        self.nu
    }
}
