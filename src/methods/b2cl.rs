//! B2CL (paper §5, comparison method 4): a deterministic binary classifier for
//! constraint inference, bypassing the maximum-entropy framework. φ is trained by
//! plain binary cross-entropy, expert steps labelled safe (1), nominal steps
//! unsafe (0) (the reference's `ConstraintNet` with `train_gail_lambda: True`).

use super::params::{ConstraintParams, CostForm, MethodParams, SolverParams};
use super::single::{mean, run_single, ConstraintLoss, StepBatch, EPS};
use super::{Method, MethodError, Metric, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::rl::forward::SolverKind;
use crate::spec::Profile;

pub struct B2cl;

/// The single-constraint baselines' shared Gridworld defaults ("uniform settings
/// for all comparison baselines", paper §5). See docs/deviations.md for sources.
pub fn gridworld_defaults(profile: Profile) -> MethodParams {
    MethodParams {
        // The reference's 20 outer iterations (train_MMICRL_WGW-v*). The Gridworld is
        // cheap, so `quick` keeps the paper budget (fewer iterations leave even a
        // single-type constraint half-learned).
        iterations: match profile {
            Profile::Quick | Profile::Paper => 20,
        },
        sample_rollouts: 20,
        solver: Some(SolverParams {
            // The reference's Gridworld value. 0.9 helps long detours and hurts
            // short ones (experiments/studies/gridworld-sanity.yaml; docs/deviations.md).
            gamma: 0.7,
            temperature: 0.01,
            nu_init: 0.1,
            nu_lr: 0.1,
            budget: 0.0,
            // The experts are feasible by assumption: each code may incur the
            // discounted learned cost its identified experts incur, and the
            // exact solver finds the CMDP optimum under that budget
            // (docs/findings/gridworld-solver.md).
            expert_budget: true,
            cost: CostForm::Soft,
            lagrange_steps: 20,
            solver: SolverKind::Exact,
        }),
        constraint: ConstraintParams {
            // Per cell: φ = σ(w·onehot(cell) + b). An MLP's hidden layers are
            // shared across cells, so pushing expert cells to "safe" drags
            // unvisited cells along and the ME loss forgets; over nine maps and
            // nine seeds the per-cell φ halves violations for MMICRL and MEICRL
            // (experiments/studies/gridworld-phi.yaml; docs/deviations.md 24).
            hidden: vec![],
            lr: 3e-3,
            lr_decay: 1.0,
            epochs: 50,
            reg: 0.1,
        },
        importance: None,
        multi: None,
        continuous: None,
        per_type: false,
    }
}

pub const COMMON_KEYS: &[&str] = &[
    "forward_steps",
    "forward_lr",
    "forward_rollout",
    "forward_envs",
    "forward_cost_scaling",
    "dual",
    "phi_inputs",
    "identifier_batch",
    "iterations",
    "sample_rollouts",
    "gamma",
    "temperature",
    "nu_init",
    "nu_lr",
    "budget",
    "cost",
    "lagrange_steps",
    "solver",
    "expert_budget",
    "hidden",
    "lr",
    "lr_decay",
    "epochs",
    "reg",
];

/// Keys the single-constraint methods take on top of [`COMMON_KEYS`].
pub const SINGLE_KEYS: &[&str] = &["per_type"];

/// Keys every multi-modal method takes on top of [`COMMON_KEYS`].
pub const MULTI_KEYS: &[&str] = &[
    "constraint_loss",
    "nominal_replay",
    "identifier_data",
    "identifier_encoding",
    "expert_negatives",
    "known_types",
    "align_codes",
    "align_alpha",
    "identifier_inputs",
];

/// Mean BCE(φ_E, 1) + mean BCE(φ_N, 0) + reg·(mean(1−φ_E) + mean(1−φ_N)), with dL/dφ.
pub struct Bce;

impl ConstraintLoss for Bce {
    type State = ();
    fn begin(&self, _: &[f32], _: &StepBatch) {}
    fn grad(
        &self,
        _: &(),
        phi_e: &[f32],
        _e: &StepBatch,
        phi_n: &[f32],
        _n: &StepBatch,
        reg: f64,
    ) -> Option<super::single::LossGrad> {
        let (ne, nn) = (phi_e.len().max(1) as f64, phi_n.len().max(1) as f64);
        let mut loss = 0.0;
        let ge = phi_e
            .iter()
            .map(|&p| {
                let p = p.clamp(EPS, 1.0 - EPS) as f64;
                loss += (-p.ln() + reg * (1.0 - p)) / ne;
                ((-1.0 / p - reg) / ne) as f32
            })
            .collect();
        let gn = phi_n
            .iter()
            .map(|&p| {
                let p = p.clamp(EPS, 1.0 - EPS) as f64;
                loss += (-(1.0 - p).ln() + reg * (1.0 - p)) / nn;
                ((1.0 / (1.0 - p) - reg) / nn) as f32
            })
            .collect();
        let m = vec![Metric {
            iteration: 0,
            name: "train/bce_phi_gap".into(),
            value: mean(phi_e) - mean(phi_n),
        }];
        Some((loss, ge, gn, m))
    }
}

impl Method for B2cl {
    fn name(&self) -> &'static str {
        "b2cl"
    }
    fn describe(&self) -> &'static str {
        "Binary Classifier Constraint Learning: one BCE-trained constraint for the whole mixture"
    }
    fn accepts(&self) -> &'static [&'static str] {
        static KEYS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
        KEYS.get_or_init(|| [COMMON_KEYS, SINGLE_KEYS].concat())
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> MethodParams {
        match env {
            EnvConfig::Gridworld(_) => gridworld_defaults(profile),
            m @ (EnvConfig::Mujoco(_) | EnvConfig::Driving(_)) => {
                super::continuous::mujoco_defaults(profile, m)
            }
        }
    }
    fn run(&self, ctx: &RunContext) -> Result<RunOutput, MethodError> {
        run_single(self, ctx, &Bce)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty() -> StepBatch {
        StepBatch {
            cell: vec![],
            n: 0,
            traj: vec![],
            n_traj: 0,
        }
    }

    #[test]
    fn bce_loss_and_gradient_by_hand() {
        // φ_E = [0.5], φ_N = [0.25], reg 0: L = −ln 0.5 − ln 0.75.
        let (l, ge, gn, _) = Bce
            .grad(&(), &[0.5], &empty(), &[0.25], &empty(), 0.0)
            .unwrap();
        assert!((l - (2f64.ln() + (4.0f64 / 3.0).ln())).abs() < 1e-6);
        assert!((ge[0] + 2.0).abs() < 1e-6); // −1/φ
        assert!((gn[0] - 4.0 / 3.0).abs() < 1e-6); // 1/(1−φ)
                                                   // The regulariser lowers both gradients by reg/n.
        let (_, ge, gn, _) = Bce
            .grad(&(), &[0.5, 0.5], &empty(), &[0.25], &empty(), 0.5)
            .unwrap();
        assert!((ge[0] - (-2.0 - 0.5) / 2.0).abs() < 1e-6);
        assert!((gn[0] - (4.0 / 3.0 - 0.5)).abs() < 1e-6);
    }

    #[test]
    fn bce_gradient_matches_finite_differences() {
        let f = |pe: f32, pn: f32| {
            Bce.grad(&(), &[pe], &empty(), &[pn], &empty(), 0.3)
                .unwrap()
                .0
        };
        let (_, ge, gn, _) = Bce
            .grad(&(), &[0.7], &empty(), &[0.4], &empty(), 0.3)
            .unwrap();
        let h = 1e-3;
        assert!(
            ((f(0.7 + h, 0.4) - f(0.7 - h, 0.4)) / (2.0 * h as f64) - ge[0] as f64).abs() < 1e-3
        );
        assert!(
            ((f(0.7, 0.4 + h) - f(0.7, 0.4 - h)) / (2.0 * h as f64) - gn[0] as f64).abs() < 1e-3
        );
    }
}
