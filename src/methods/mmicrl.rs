//! MMICRL (paper Algorithm 2): trajectory-level identification with the
//! conditional flow density (CFDE), one constraint per agent type, and policies
//! trained with the contrastive term L_ce over probing sets (objective 10).
//!
//! With `mislabel: f` in the spec it is the robustness test of §5.3: round 1
//! uses the true labels with a fraction f of trajectories mislabelled.

use super::b2cl::{gridworld_defaults, COMMON_KEYS, MULTI_KEYS};
use super::multi::{
    run_multi, Assignment, Augment, ConstraintLossKind, ContrastiveForm, Design, Identifier,
};
use super::params::{DensityParams, MethodParams, MultiParams};
use super::{continuous, Method, MethodError, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::spec::Profile;

pub struct Mmicrl;

/// The CFDE of reference-facts §5: 3 MADE blocks of [64, 64]; density lr 3e-3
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

/// Base parameters of the multi-modal methods: the baselines' shared settings
/// (uniform settings for all methods, paper §5) plus the multi-modal parts.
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

pub fn multi_defaults(profile: Profile, env: &EnvConfig, mut multi: MultiParams) -> MethodParams {
    match env {
        EnvConfig::Gridworld(_) => MethodParams {
            multi: Some(multi),
            ..gridworld_defaults(profile)
        },
        m @ (EnvConfig::Mujoco(_) | EnvConfig::Driving(_)) => {
            // The MuJoCo CFDE, and a classifier sized and trained like it.
            let density = continuous::mujoco_density(m, profile);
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
            multi.expert_negatives = continuous::mujoco_expert_negatives(m);
            // Ant's identification (docs/deviations.md item 57).
            let (inputs, align) = continuous::identification_defaults(m);
            multi.align_codes = align;
            let mut params = continuous::mujoco_defaults(profile, m);
            if let Some(c) = params.continuous.as_mut() {
                c.identifier_inputs = inputs;
            }
            MethodParams {
                multi: Some(multi),
                ..params
            }
        }
    }
}

pub const DENSITY_KEYS: &[&str] = &[
    "density_hidden",
    "density_blocks",
    "density_lr",
    "density_epochs",
    "density_reinit",
    "density_lr_decay",
    "mislabel",
    "assignment",
    "trajectory_score",
];

impl Method for Mmicrl {
    fn name(&self) -> &'static str {
        "mmicrl"
    }
    fn describe(&self) -> &'static str {
        "MMICRL: flow-density agent identification, per-type constraints, contrastive policies"
    }
    fn accepts(&self) -> &'static [&'static str] {
        static KEYS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
        KEYS.get_or_init(|| {
            [
                COMMON_KEYS,
                MULTI_KEYS,
                DENSITY_KEYS,
                &[
                    "contrastive_weight",
                    "n_probings",
                    "contrastive_form",
                    "contrastive_scale",
                ],
            ]
            .concat()
        })
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> MethodParams {
        // n_probings 10 (train_MMICRL_WGW-v*) and the Gridworld's augmentation
        // weight; the MuJoCo configs' own values there.
        let (n_probings, weight) = match env {
            m @ (EnvConfig::Mujoco(_) | EnvConfig::Driving(_)) => continuous::mujoco_probing(m),
            EnvConfig::Gridworld(_) => (10, GRIDWORLD_AUGMENT_WEIGHT),
        };
        multi_defaults(
            profile,
            env,
            MultiParams {
                weight,
                n_probings: Some(n_probings),
                contrastive_form: ContrastiveForm::Sum,
                contrastive_scale: Default::default(),
                mislabel: 0.0,
                known_types: false,
                align_codes: false,
                align_alpha: None,
                constraint_loss: ConstraintLossKind::Me,
                nominal_replay: 0,
                expert_negatives: 0.0,
                identifier_data: Default::default(),
                identifier_encoding: Default::default(),
                assignment: Assignment::Balanced,
                trajectory_score: Default::default(),
                density: Some(density_defaults(env)),
                classifier: None,
            },
        )
    }
    fn run(&self, ctx: &RunContext) -> Result<RunOutput, MethodError> {
        run_multi(
            ctx,
            Design {
                identifier: Identifier::Density,
                augment: Augment::Contrastive,
            },
        )
    }
}
