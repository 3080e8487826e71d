//! The phases of the multi-modal methods (MMICRL, MMICRL-LD, InfoGAIL-ICRL)
//! on the Gridworld, run by the engine: Algorithm 2 with one code per agent type.
//!
//! Per outer iteration:
//! 1. sample nominal trajectories from π(·|z), alternating codes (as the reference code does);
//! 2. train the identifier on them: the CFDE p_ψ(s,a|z) by maximum likelihood
//!    (§4.1), or InfoGAIL's posterior classifier q(z|s,a);
//! 3. identify the expert data: each trajectory to argmax_z Σ_t log p_ψ(s_t,a_t|z)
//!    (full log-density, Jacobians included), or each step to argmax_z q(z|s,a);
//!    in the robustness test, round 1 instead uses the true labels with a
//!    fraction mislabelled at random, and the diagnostic `known_types` uses the
//!    true labels in every round;
//! 4. train φ_z per code with the gradient of objective (7): expert pairs of D_z
//!    against nominal pairs of π(·|z);
//! 5. build the policy's reward per code: r + α₁·L_ce(s,a; V) with probing sets
//!    from Algorithm 1 (MMICRL, objective 10), or r + α₁·log p(z|s,a) (objective
//!    9, per step: MMICRL-LD with the CFDE, InfoGAIL with q);
//! 6. solve each code's constrained problem exactly (soft policy iteration with
//!    dual ascent on ν_z) under its learned cost 1 − φ_z;
//! 7. evaluate each true type with the code matched to it (best one-to-one
//!    matching of the current identification against the hidden labels, which
//!    the method itself never reads except for the robustness test's round 1
//!    and the `known_types` diagnostic).

mod run;
mod setup;
mod state;

use super::engine::{self, Shared};
use super::kit::augment::Augment;
use super::kit::identify::Identifier;
use super::{MethodError, RunContext, RunOutput};
use crate::envs::gridworld::GridMap;
use crate::envs::EnvConfig;
use serde::Serialize;

// The spec and the plan name these types by their paths in this module.
pub use super::kit::augment::{ContrastiveForm, ContrastiveScale};
pub use super::kit::identify::{Assignment, IdentifierData, TrajectoryScore};
pub use super::kit::loss::ConstraintLossKind;

/// Which identifier and augmentation a multi-modal method uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Design {
    /// How expert steps are given codes.
    pub identifier: Identifier,
    /// What is added to each code's reward.
    pub augment: Augment,
}

/// The stored map of a multi-modal run: one learned cost grid per true type,
/// taken from the code matched to that type.
#[derive(Debug, Serialize)]
pub struct MultiMapArtifact<'a> {
    /// Rows of the map.
    pub rows: usize,
    /// Columns of the map.
    pub cols: usize,
    /// Per true type, the learned cost 1 − φ of each cell (as the next state), row-major.
    pub cost: Vec<Vec<f64>>,
    /// Per true type, the Lagrange multiplier ν of the code acting for it.
    pub nu: Vec<f64>,
    /// Code acting for each true type.
    pub agent_for_type: Vec<Option<usize>>,
    /// The map the run learned on.
    pub map: &'a GridMap,
    /// Per true type, the oracle's set (evaluation only).
    pub oracle: &'a [Vec<bool>],
}

/// Runs a multi-modal method of design `design` on `ctx`'s environment (the continuous
/// loop for MuJoCo and driving); fails for an unsupported environment, missing
/// multi-modal parameters, a checkpoint that does not fit, or a cancelled run.
pub fn run_multi(ctx: &RunContext, design: Design) -> Result<RunOutput, MethodError> {
    if ctx.env.is_continuous() {
        return super::continuous::run_multi_modal(ctx, design);
    }
    let EnvConfig::Gridworld(map) = ctx.env else {
        return Err(MethodError::UnsupportedEnv {
            method: ctx.method.name.clone(),
            env: ctx.env.label().to_string(),
        });
    };
    let s = setup::Setup::new(ctx, map, design)?;
    let run = run::Run::new(&s)?;
    let shared = Shared::new(&ctx.seeds, s.experts.len(), s.n_codes, s.n_types);
    engine::run(ctx, run, shared, s.p.iterations, engine::Hooks::of(ctx))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::kit::grid::features;

    #[test]
    fn features_are_centred_and_scaled() {
        let map = GridMap::setting(1).unwrap();
        assert_eq!(features(&map, (0, 0), 0), [-1.0, -1.0, 0.0, 1.0]);
        assert_eq!(features(&map, (6, 6), 2), [1.0, 1.0, 1.0, 0.0]);
        assert_eq!(features(&map, (3, 3), 4)[..2], [0.0, 0.0]);
    }
}
