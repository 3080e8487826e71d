//! B2CL (paper §5, comparison method 4): a deterministic binary classifier for
//! constraint inference, bypassing the maximum-entropy framework. φ is trained by
//! plain binary cross-entropy, expert steps labelled safe (1), nominal steps
//! unsafe (0) (the reference's `ConstraintNet` with `train_gail_lambda: True`).

use super::keys::KeyGroup;
use super::kit::defaults::gridworld_defaults;
use super::kit::loss::Bce;
use super::kit::mujoco_defaults::{mujoco_defaults, Task};
use super::params::{MethodParams, ParamError};
use super::single::run_single;
use super::{Method, MethodError, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::profile::Profile;

/// B2CL, the method.
pub struct B2cl;

impl Method for B2cl {
    fn name(&self) -> &'static str {
        "b2cl"
    }
    fn describe(&self) -> &'static str {
        "Binary Classifier Constraint Learning: one BCE-trained constraint for the whole mixture"
    }
    fn key_groups(&self) -> &'static [KeyGroup] {
        &[KeyGroup::Common, KeyGroup::PerType]
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> Result<MethodParams, ParamError> {
        Ok(match env {
            EnvConfig::Gridworld(_) => gridworld_defaults(profile),
            EnvConfig::Mujoco(_) | EnvConfig::Driving(_) => {
                mujoco_defaults(profile, Task::of(env)?)
            }
        })
    }
    fn run(&self, ctx: &RunContext) -> Result<RunOutput, MethodError> {
        run_single(self, ctx, &Bce)
    }
}
