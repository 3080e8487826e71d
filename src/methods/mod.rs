//! Constraint-inference methods. Each is one file behind [`Method`] plus one
//! line in [`registry`]; the shared loops are `single.rs` (one constraint for
//! the mixture) and `multi.rs` (identification + one constraint per type) on
//! the Gridworld and `continuous` on MuJoCo and driving, built from the
//! pieces in `kit`.

pub mod b2cl;
pub mod continuous;
pub mod grid_encoding;
#[cfg(test)]
mod grid_resume_tests;
pub mod infogail_icrl;
pub mod keys;
pub mod kit;
pub mod meicrl;
pub mod mmicrl;
pub mod mmicrl_ld;
pub mod multi;
pub mod params;
pub mod per_type;
pub mod single;

use crate::envs::EnvConfig;
use crate::eval::Episode;
use crate::experts::Mixture;
use crate::seed::SeedTree;
use crate::spec::Profile;
pub use keys::KeyGroup;
pub use params::{MethodParams, ParamError};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// A resolved method: which algorithm, under which label, with which parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    pub name: String,
    pub label: String,
    pub params: MethodParams,
}

/// One scalar per iteration, e.g. `eval/violation_rate/type0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    pub iteration: u32,
    pub name: String,
    pub value: f64,
}

/// A named output blob (JSON), stored content-addressed.
#[derive(Debug, Clone, PartialEq)]
pub struct ArtifactOut {
    pub name: String,
    pub kind: String,
    pub bytes: Vec<u8>,
}

/// Everything a finished run hands to the store, written in one transaction.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOutput {
    pub metrics: Vec<Metric>,
    /// Final evaluation episodes, tagged with the iteration they were taken at.
    pub evaluations: Vec<(u32, Episode)>,
    pub artifacts: Vec<ArtifactOut>,
}

#[derive(Debug, thiserror::Error)]
pub enum MethodError {
    #[error("interrupted")]
    Interrupted,
    #[error("method {method} does not support environment {env}")]
    UnsupportedEnv { method: String, env: String },
    #[error("numerical failure: {0}")]
    Numerical(String),
    #[error("{0}")]
    Other(String),
}

/// Where a run's checkpoints go: (iteration, state, the iteration's metrics).
pub type CheckpointSink<'a> = dyn Fn(u32, Vec<u8>, Vec<(String, f64)>) + Sync + 'a;

/// What a run gets: its config, its seeds, the unlabeled experts, a progress
/// callback and a cancel flag, the state to resume from and a sink for new
/// checkpoints. Nothing else (no store, no spec, no globals).
pub struct RunContext<'a> {
    pub env: &'a EnvConfig,
    pub method: &'a MethodConfig,
    pub seeds: SeedTree,
    pub experts: &'a Mixture,
    pub eval_episodes: usize,
    pub eval_deterministic: bool,
    pub progress: &'a (dyn Fn(u32, u32) + Sync),
    pub cancel: &'a AtomicBool,
    /// A checkpoint this run wrote earlier (same run id, same binary).
    pub resume: Option<&'a [u8]>,
    /// Called with (iteration, state, that iteration's metrics) after each
    /// outer iteration but the last.
    pub checkpoint: &'a CheckpointSink<'a>,
}

impl RunContext<'_> {
    pub fn check_cancel(&self) -> Result<(), MethodError> {
        if self.cancel.load(std::sync::atomic::Ordering::Relaxed) {
            Err(MethodError::Interrupted)
        } else {
            Ok(())
        }
    }
}

pub trait Method: Sync {
    fn name(&self) -> &'static str;
    fn describe(&self) -> &'static str;
    /// The groups of spec keys this method takes; any other key in a patch
    /// is an error.
    fn key_groups(&self) -> &'static [KeyGroup];
    /// The spec keys this method takes: its groups' keys, in order.
    fn accepts(&self) -> Vec<&'static str> {
        keys::accepted(self.key_groups())
    }
    /// The method's parameters on `env` before a spec's patches; an error
    /// for an environment without presets.
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> Result<MethodParams, ParamError>;
    fn run(&self, ctx: &RunContext) -> Result<RunOutput, MethodError>;
}

/// Every method, by name.
pub fn registry() -> &'static [&'static dyn Method] {
    &[
        &mmicrl::Mmicrl,
        &mmicrl_ld::MmicrlLd,
        &infogail_icrl::InfogailIcrl,
        &meicrl::Meicrl,
        &b2cl::B2cl,
    ]
}

pub fn lookup(name: &str) -> Option<&'static dyn Method> {
    registry().iter().copied().find(|m| m.name() == name)
}

pub fn names() -> Vec<&'static str> {
    registry().iter().map(|m| m.name()).collect()
}
