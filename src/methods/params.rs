//! Resolved method parameters: every default filled, as stored in a run config.

use crate::spec::ParamsPatch;
use serde::{Deserialize, Serialize};

/// The forward solver (exact soft policy iteration with a Lagrange multiplier).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    pub gamma: f64,
    pub temperature: f64,
    pub nu_init: f64,
    pub nu_lr: f64,
    pub budget: f64,
    pub lagrange_steps: usize,
}

/// The constraint (permissibility) network φ and its training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintParams {
    pub hidden: Vec<usize>,
    pub lr: f64,
    pub lr_decay: f64,
    pub epochs: usize,
    pub reg: f64,
}

/// MEICRL's importance-sampling early stop (Malik et al. 2021).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportanceParams {
    pub kl_forward: f64,
    pub kl_backward: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodParams {
    pub iterations: u32,
    pub sample_rollouts: usize,
    pub solver: SolverParams,
    pub constraint: ConstraintParams,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub importance: Option<ImportanceParams>,
}

/// A parameter a patch may not set, or a value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ParamError(pub String);

impl MethodParams {
    /// Applies a patch's values. Keys the method does not take are rejected by the caller.
    pub fn apply(&mut self, p: &ParamsPatch) {
        macro_rules! set {
            ($dst:expr, $src:expr) => {
                if let Some(v) = $src.clone() {
                    $dst = v;
                }
            };
        }
        set!(self.iterations, p.iterations);
        set!(self.sample_rollouts, p.sample_rollouts);
        set!(self.solver.gamma, p.gamma);
        set!(self.solver.temperature, p.temperature);
        set!(self.solver.nu_init, p.nu_init);
        set!(self.solver.nu_lr, p.nu_lr);
        set!(self.solver.budget, p.budget);
        set!(self.solver.lagrange_steps, p.lagrange_steps);
        set!(self.constraint.hidden, p.hidden);
        set!(self.constraint.lr, p.lr);
        set!(self.constraint.lr_decay, p.lr_decay);
        set!(self.constraint.epochs, p.epochs);
        set!(self.constraint.reg, p.reg);
        if let Some(imp) = self.importance.as_mut() {
            set!(imp.kl_forward, p.kl_forward);
            set!(imp.kl_backward, p.kl_backward);
        }
    }

    /// Range checks, with the expected form in the message.
    pub fn validate(&self) -> Result<(), ParamError> {
        let s = &self.solver;
        let c = &self.constraint;
        let bad = |m: &str| Err(ParamError(m.to_string()));
        if self.iterations == 0 {
            return bad("`iterations` must be at least 1");
        }
        if self.sample_rollouts == 0 {
            return bad("`sample_rollouts` must be at least 1");
        }
        if !(s.gamma > 0.0 && s.gamma < 1.0) {
            return bad("`gamma` must lie in (0, 1)");
        }
        if !(s.temperature >= 0.0 && s.temperature.is_finite()) {
            return bad("`temperature` must be a finite number ≥ 0");
        }
        if !(s.nu_init >= 0.0 && s.nu_lr >= 0.0 && s.budget >= 0.0) {
            return bad("`nu_init`, `nu_lr` and `budget` must be ≥ 0");
        }
        if !(c.lr > 0.0 && c.lr.is_finite()) || !(c.lr_decay > 0.0 && c.lr_decay <= 1.0) {
            return bad("`lr` must be > 0 and `lr_decay` in (0, 1]");
        }
        if c.hidden.iter().any(|&h| h == 0) {
            return bad("`hidden` layer sizes must be ≥ 1");
        }
        if c.epochs == 0 {
            return bad("`epochs` must be at least 1");
        }
        if c.reg < 0.0 {
            return bad("`reg` must be ≥ 0");
        }
        if let Some(i) = &self.importance {
            if !(i.kl_forward > 0.0 && i.kl_backward > 0.0) {
                return bad("`kl_forward` and `kl_backward` must be > 0");
            }
        }
        Ok(())
    }
}
