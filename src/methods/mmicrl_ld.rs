//! MMICRL-LD (paper §5, comparison method 1): MMICRL without contrastive
//! estimation; each code's reward is augmented with α₁·log p_ψ(z|s,a) per step,
//! the log-posterior of the flow density (objective 9).

use super::keys::KeyGroup;
use super::kit::augment::Augment;
use super::kit::defaults::{augment_weight, density_defaults, multi_defaults};
use super::kit::identify::{Assignment, Identifier};
use super::kit::loss::ConstraintLossKind;
use super::multi::{run_multi, Design};
use super::params::{MethodParams, MultiParams, ParamError};
use super::{Method, MethodError, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::profile::Profile;

/// MMICRL-LD, the method.
pub struct MmicrlLd;

impl Method for MmicrlLd {
    fn name(&self) -> &'static str {
        "mmicrl-ld"
    }
    fn describe(&self) -> &'static str {
        "MMICRL-LD: MMICRL with the log-density reward term (objective 9) instead of contrastive estimation"
    }
    fn key_groups(&self) -> &'static [KeyGroup] {
        &[
            KeyGroup::Common,
            KeyGroup::Multi,
            KeyGroup::Density,
            KeyGroup::LogPosterior,
        ]
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> Result<MethodParams, ParamError> {
        multi_defaults(
            profile,
            env,
            MultiParams {
                // The reference has no LD config; its one weight knob (1.0) is
                // kept on MuJoCo.
                weight: augment_weight(env),
                n_probings: None,
                contrastive_form: Default::default(),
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
                augment: Augment::LogPosterior,
            },
        )
    }
}
