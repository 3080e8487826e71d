//! The Gridworld's forward problem behind one call: the exact CMDP solver
//! ([`super::cmdp`], the default) or the fixed number of dual-ascent rounds of
//! [`super::tabular::lagrangian`] (kept for comparison).

use super::cmdp::{self, Certificate, ExactSettings, Status};
use super::tabular::{self, DualSettings, SolverSettings, TabularMdp};
use serde::{Deserialize, Serialize};

/// Which tabular forward solver a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// The entropy-regularised CMDP optimum, with a certificate.
    Exact,
    /// `lagrange_steps` rounds of ν ← max(0, ν + ν_lr·(J_c − ε)).
    #[default]
    DualAscent,
}

impl SolverKind {
    /// The solver of a stored config that predates the choice.
    pub fn dual_ascent() -> SolverKind {
        SolverKind::DualAscent
    }
}

/// What either solver returns.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardSolution {
    /// The policy π(a|s), indexed `s * n_actions + a`.
    pub probs: Vec<f64>,
    /// The Lagrange multiplier ν the solver ended at.
    pub nu: f64,
    /// Discounted learned cost from the start.
    pub cost: f64,
    /// Discounted reward from the start.
    pub value: f64,
    /// The exact solver's certificate (none for dual ascent).
    pub certificate: Option<Certificate>,
}

impl ForwardSolution {
    /// The solver's metrics, named `solver/<what><suffix>`.
    pub fn metrics(&self, suffix: &str) -> Vec<(String, f64)> {
        let mut m = vec![
            (format!("solver/nu{suffix}"), self.nu),
            (format!("solver/discounted_cost{suffix}"), self.cost),
            (format!("solver/discounted_reward{suffix}"), self.value),
        ];
        if let Some(c) = &self.certificate {
            let feasible = !matches!(c.status, Status::Infeasible);
            m.push((format!("solver/feasible{suffix}"), feasible as u8 as f64));
            m.push((format!("solver/violation{suffix}"), c.violation));
            // With no feasible policy the dual is unbounded below: no gap to report.
            if feasible {
                m.push((format!("solver/gap{suffix}"), c.gap));
            }
            m.push((format!("solver/least_cost{suffix}"), c.least_cost));
        }
        m
    }
}

/// One forward problem: maximise `reward` on `mdp` with the discounted `cost`
/// from the start at most `budget`.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    /// The known dynamics.
    pub mdp: &'a TabularMdp,
    /// Reward of each (state, action).
    pub reward: &'a [f64],
    /// The (learned) cost of each (state, action).
    pub cost: &'a [f64],
    /// Budget ε on the discounted cost from the start.
    pub budget: f64,
}

/// Solves `p`. `warm` is the previous policy and ν (dual ascent starts from
/// both; the exact solver uses ν only as a bracketing guess).
pub fn solve(
    kind: SolverKind,
    p: &Problem,
    settings: &SolverSettings,
    dual: &DualSettings,
    warm: Option<(Vec<f64>, f64)>,
) -> ForwardSolution {
    let Problem {
        mdp,
        reward,
        cost,
        budget,
    } = *p;
    match kind {
        SolverKind::Exact => {
            let nu = warm.as_ref().map_or(dual.nu_init, |w| w.1);
            let s = cmdp::solve(
                mdp,
                reward,
                cost,
                budget,
                settings,
                &ExactSettings::default(),
                nu,
            );
            ForwardSolution {
                cost: s.certificate.cost,
                value: s.value,
                nu: s.nu,
                probs: s.probs,
                certificate: Some(s.certificate),
            }
        }
        SolverKind::DualAscent => {
            let (probs, nu) = match warm {
                Some((p, nu)) => (Some(p), nu),
                None => (None, dual.nu_init),
            };
            let d = DualSettings {
                nu_init: nu,
                budget,
                ..*dual
            };
            let s = tabular::lagrangian(mdp, reward, cost, settings, &d, probs);
            ForwardSolution {
                probs: s.solution.probs,
                nu: s.nu,
                cost: s.cost,
                value: s.value,
                certificate: None,
            }
        }
    }
}
