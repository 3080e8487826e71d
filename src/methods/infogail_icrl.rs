//! InfoGAIL-ICRL (paper §5, comparison method 2): agents identified step by
//! step by a posterior classifier q(z|s,a) trained on the generated pairs and
//! their codes (as InfoGAIL's posterior), per-type constraints as in MMICRL,
//! and each code's reward augmented with α₁·log q(z|s,a) (InfoGAIL's
//! mutual-information term).

use super::keys::KeyGroup;
use super::kit::augment::Augment;
use super::kit::defaults::{augment_weight, multi_defaults};
use super::kit::identify::{Assignment, Identifier};
use super::kit::loss::ConstraintLossKind;
use super::multi::{run_multi, Design};
use super::params::{ClassifierParams, MethodParams, MultiParams, ParamError};
use super::{Method, MethodError, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::profile::Profile;

/// InfoGAIL-ICRL, the method.
pub struct InfogailIcrl;

impl Method for InfogailIcrl {
    fn name(&self) -> &'static str {
        "infogail-icrl"
    }
    fn describe(&self) -> &'static str {
        "InfoGAIL-ICRL: per-step posterior classifier for identification, per-type constraints"
    }
    fn key_groups(&self) -> &'static [KeyGroup] {
        &[
            KeyGroup::Common,
            KeyGroup::Multi,
            KeyGroup::LogPosterior,
            KeyGroup::Classifier,
        ]
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> Result<MethodParams, ParamError> {
        multi_defaults(
            profile,
            env,
            MultiParams {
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
                // Unused: q assigns each step to its argmax code.
                assignment: Assignment::Argmax,
                trajectory_score: Default::default(),
                density: None,
                // Sized and trained like the CFDE (uniform settings across methods).
                classifier: Some(ClassifierParams {
                    hidden: vec![64, 64],
                    lr: 3e-3,
                    epochs: 100,
                }),
            },
        )
    }
    fn run(&self, ctx: &RunContext) -> Result<RunOutput, MethodError> {
        run_multi(
            ctx,
            Design {
                identifier: Identifier::Classifier,
                augment: Augment::LogPosterior,
            },
        )
    }
}
