//! MMICRL (paper Algorithm 2): trajectory-level identification with the
//! conditional flow density (CFDE), one constraint per agent type, and policies
//! trained with the contrastive term L_ce over probing sets (objective 10).
//!
//! With `mislabel: f` in the spec it is the robustness test of §5.3: round 1
//! uses the true labels with a fraction f of trajectories mislabelled.

use super::keys::KeyGroup;
use super::kit::augment::{Augment, ContrastiveForm};
use super::kit::defaults::{density_defaults, multi_defaults, GRIDWORLD_AUGMENT_WEIGHT};
use super::kit::identify::{Assignment, Identifier};
use super::kit::loss::ConstraintLossKind;
use super::kit::mujoco_defaults::{mujoco_probing, Task};
use super::multi::{run_multi, Design};
use super::params::{MethodParams, MultiParams, ParamError};
use super::{Method, MethodError, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::profile::Profile;

/// MMICRL, the method.
pub struct Mmicrl;

impl Method for Mmicrl {
    fn name(&self) -> &'static str {
        "mmicrl"
    }
    fn describe(&self) -> &'static str {
        "MMICRL: flow-density agent identification, per-type constraints, contrastive policies"
    }
    fn key_groups(&self) -> &'static [KeyGroup] {
        &[
            KeyGroup::Common,
            KeyGroup::Multi,
            KeyGroup::Density,
            KeyGroup::Contrastive,
        ]
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> Result<MethodParams, ParamError> {
        // n_probings 10 (train_MMICRL_WGW-v*) and the Gridworld's augmentation
        // weight; the MuJoCo configs' own values there.
        let (n_probings, weight) = match env {
            EnvConfig::Mujoco(_) | EnvConfig::Driving(_) => mujoco_probing(Task::of(env)?),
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
