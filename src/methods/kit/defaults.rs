//! The defaults the methods share: the single-constraint baselines'
//! Gridworld settings and the multi-modal methods' base parameters on every
//! environment.

use super::loss::ConstraintLossKind;
use super::mujoco_defaults::{self as mujoco, Task};
use crate::envs::EnvConfig;
use crate::methods::params::{
    ConstraintParams, CostForm, DensityParams, MethodParams, MultiParams, ParamError, SolverParams,
};
use crate::profile::Profile;
use crate::rl::forward::SolverKind;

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

/// The CFDE of the reference code: 3 MADE blocks of [64, 64]; density lr 3e-3
/// (1e-3 for the three-type map, WGW-v3); 5 × backward_iters = 100 epochs.
pub fn density_defaults(env: &EnvConfig) -> DensityParams {
    DensityParams {
        hidden: vec![64, 64],
        blocks: 3,
        lr: if env.n_types() >= 3 { 1e-3 } else { 3e-3 },
        epochs: 100,
        reinit: false,
        lr_decay: 1.0,
    }
}

/// α₁ of every multi-modal method on the Gridworld. The augmentation is in
/// nats per step (eq. 11's contrastive score reaches ±2·|V_z| = ±20 with ten
/// probing points; the log-posterior is unbounded below), while the task's
/// discounted reward from the start is γ^T ≈ 0.03-0.08 at γ = 0.7. At the
/// reference's weight 1 the augmentation outweighs the task by two to three
/// orders of magnitude and the forward solver trades the goal for
/// identifiability; at 10⁻³ it stays below the reward differences between
/// routes and breaks ties among them (docs/findings/gridworld-solver.md).
pub const GRIDWORLD_AUGMENT_WEIGHT: f64 = 1e-3;

/// The augmentation weight α₁ of MMICRL-LD and InfoGAIL-ICRL: the reference's
/// 1.0 on MuJoCo (whose reward is normalised), [`GRIDWORLD_AUGMENT_WEIGHT`] on
/// the Gridworld.
pub fn augment_weight(env: &EnvConfig) -> f64 {
    match env {
        EnvConfig::Gridworld(_) => GRIDWORLD_AUGMENT_WEIGHT,
        EnvConfig::Mujoco(_) | EnvConfig::Driving(_) => 1.0,
    }
}

/// Base parameters of the multi-modal methods: the baselines' shared settings
/// (uniform settings for all methods, paper §5) plus the multi-modal parts.
/// An error for a continuous environment without presets.
pub fn multi_defaults(
    profile: Profile,
    env: &EnvConfig,
    mut multi: MultiParams,
) -> Result<MethodParams, ParamError> {
    Ok(match env {
        EnvConfig::Gridworld(_) => MethodParams {
            multi: Some(multi),
            ..gridworld_defaults(profile)
        },
        EnvConfig::Mujoco(_) | EnvConfig::Driving(_) => {
            let m = Task::of(env)?;
            // The MuJoCo CFDE, and a classifier sized and trained like it.
            let density = mujoco::mujoco_density(m, profile);
            if multi.density.is_some() {
                multi.density = Some(density.clone());
            }
            if let Some(c) = multi.classifier.as_mut() {
                c.lr = density.lr;
                c.epochs = density.epochs;
            }
            // φ's loss on MuJoCo is the reference's: BCE, with the other
            // codes' experts as negatives where its config uses them.
            // Objective (7)'s gradient saturates φ towards 0 on expert and
            // nominal steps alike here, and Half-Cheetah's type 0 then keeps
            // a forbidden gait (docs/deviations.md item 46).
            multi.constraint_loss = ConstraintLossKind::Bce;
            multi.expert_negatives = mujoco::mujoco_expert_negatives(m);
            // Ant's identification (docs/deviations.md item 57).
            let (inputs, align) = mujoco::identification_defaults(m);
            multi.align_codes = align;
            let mut params = mujoco::mujoco_defaults(profile, m);
            if let Some(c) = params.continuous.as_mut() {
                c.identifier_inputs = inputs;
            }
            MethodParams {
                multi: Some(multi),
                ..params
            }
        }
    })
}
