//! The phases every method runs on the continuous (MuJoCo and driving)
//! environments, run by the engine: Algorithm 2 with PPO-Lagrangian as the
//! forward solver (the reference code).
//!
//! Per outer iteration:
//! 1. each code's policy π(·|z) trains for `forward_steps` with PPO-Lagrangian
//!    under its learned cost c = −log φ_z(s,a) (budget of objective (7)), its
//!    reward shaped by the method's augmentation from the previous iteration;
//! 2. `sample_rollouts` nominal episodes, codes alternating (i mod L), stochastic;
//! 3. the identifier (CFDE p(s,a|z) or posterior classifier q(z|s,a)) trains
//!    on the nominal pairs and their codes, then splits the experts: each
//!    trajectory to a code by its summed log-density (balanced capacities), or
//!    each step by argmax q; the robustness test's round 1 uses the true labels
//!    with a fraction mislabelled, and the `known_types` diagnostic the true
//!    labels in every round;
//! 4. φ_z trains per code on the experts identified as z against the nominal
//!    pairs of code z, with the method's loss (objective (7), MEICRL's
//!    importance-weighted form, or BCE);
//! 5. the augmentation for the next forward phase: eq. (11)'s contrastive score
//!    over probing sets (MMICRL) or the per-step log-posterior (MMICRL-LD,
//!    InfoGAIL-ICRL);
//! 6. each true type is evaluated with the code matched to it: deterministic
//!    episodes judged by that type's true constraint.
//!
//! The single-constraint baselines (B2CL, MEICRL) are the same loop with one
//! code, no identifier and no augmentation.
//!
//! Every vector the learned models see is (observation, action) standardised
//! by the expert mixture's own mean and std, fixed for the run (the reference
//! feeds φ raw observations; see docs/deviations.md).

mod boundary;
mod episode;
mod evaluate;
mod model;
mod phases;
mod phi;
mod run;
mod setup;
mod standardiser;
mod state;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_parts;

pub use boundary::{crossing_nearest, ConstraintAxis};
pub use episode::{record_episode, EpisodeRecord};
pub use standardiser::{between_trajectory_dims, between_trajectory_share, Standardiser};
// The plan and the bench name these by their paths in this module.
pub use crate::methods::kit::mujoco_defaults::{reference_expert_rollouts, DRIVING};

use super::engine::{self, Shared};
use super::kit::augment::Augment;
use super::kit::identify::Identifier;
use super::kit::loss::{Bce, ConstraintLoss, ConstraintLossKind, Eq7};
use super::{MethodError, RunContext, RunOutput};
use model::Model;

/// Which identifier and augmentation a method uses; `None` for both is a
/// single-constraint baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ContinuousDesign {
    /// How expert steps are given codes; `None` for a single-constraint baseline.
    pub identifier: Option<Identifier>,
    /// What is added to each code's reward; `None` for none.
    pub augment: Option<Augment>,
}

/// The multi-modal methods on MuJoCo: φ's loss from `constraint_loss`.
pub fn run_multi_modal(
    ctx: &RunContext,
    design: super::multi::Design,
) -> Result<RunOutput, MethodError> {
    let mp = ctx
        .method
        .params
        .multi
        .as_ref()
        .ok_or_else(|| MethodError::Other("multi-modal parameters missing".into()))?;
    let d = ContinuousDesign {
        identifier: Some(design.identifier),
        augment: Some(design.augment),
    };
    match mp.constraint_loss {
        ConstraintLossKind::Me => run_continuous(ctx, d, &Eq7),
        ConstraintLossKind::Bce => run_continuous(ctx, d, &Bce),
    }
}

/// The single-constraint baselines on MuJoCo.
pub fn run_single_constraint<L: ConstraintLoss>(
    ctx: &RunContext,
    loss: &L,
) -> Result<RunOutput, MethodError> {
    let d = ContinuousDesign {
        identifier: None,
        augment: None,
    };
    run_continuous(ctx, d, loss)
}

/// The continuous loop. `loss` is φ's objective (the same for every code).
pub fn run_continuous<L: ConstraintLoss>(
    ctx: &RunContext,
    design: ContinuousDesign,
    loss: &L,
) -> Result<RunOutput, MethodError> {
    let Some(axis) = ConstraintAxis::of(ctx.env).map_err(|e| setup::other(&e))? else {
        return Err(MethodError::UnsupportedEnv {
            method: ctx.method.name.clone(),
            env: ctx.env.label().to_string(),
        });
    };
    let (s, envs) = setup::Setup::new(ctx, design, axis)?;
    let run = run::Run {
        s: &s,
        envs,
        loss,
        st: state::LoopState::new(&s)?,
        last_eval: Vec::new(),
        out: RunOutput::default(),
    };
    let shared = Shared::new(&ctx.seeds, s.n_demos, s.n_codes, s.n_types);
    engine::run(ctx, run, shared, s.p.iterations, engine::Hooks::of(ctx))
}
