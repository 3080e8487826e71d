//! Constraint-inference methods. Each is one file behind [`Method`] plus one
//! line in [`registry`]. Every method runs Algorithm 2 in [`engine`], over one
//! environment family's phases: `single.rs` (one constraint for the mixture)
//! and `multi` (identification + one constraint per type) on the Gridworld,
//! `continuous` on MuJoCo and driving, built from the pieces in `kit`.

pub mod b2cl;
pub mod continuous;
pub mod engine;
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
use crate::profile::Profile;
use crate::seed::SeedTree;
pub use keys::KeyGroup;
pub use params::{MethodParams, ParamError};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// A resolved method: which algorithm, under which label, with which parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    /// The method's name in the registry, e.g. `mmicrl`.
    pub name: String,
    /// The variant's label (the method's name unless the spec gives one).
    pub label: String,
    /// Every parameter, resolved.
    pub params: MethodParams,
}

/// One scalar per iteration, e.g. `eval/violation_rate/type0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// The outer iteration it was taken at.
    pub iteration: u32,
    /// The metric's name, e.g. `eval/violation_rate/type0`.
    pub name: String,
    /// Its value.
    pub value: f64,
}

/// A named output blob (JSON), stored content-addressed.
#[derive(Debug, Clone, PartialEq)]
pub struct ArtifactOut {
    /// The artifact's name.
    pub name: String,
    /// What it holds, e.g. `constraint`.
    pub kind: String,
    /// Its JSON bytes.
    pub bytes: Vec<u8>,
}

/// Everything a finished run hands to the store, written in one transaction.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOutput {
    /// Every metric of every iteration.
    pub metrics: Vec<Metric>,
    /// Final evaluation episodes, tagged with the iteration they were taken at.
    pub evaluations: Vec<(u32, Episode)>,
    /// The output blobs.
    pub artifacts: Vec<ArtifactOut>,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum MethodError {
    /// The cancel flag was raised.
    #[error("interrupted")]
    Interrupted,
    /// The method has no loop for the run's environment.
    #[error("method {method} does not support environment {env}")]
    UnsupportedEnv {
        /// The method.
        method: String,
        /// The environment's label.
        env: String,
    },
    /// A computation gave a non-finite or impossible value.
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// Anything else, described.
    #[error("{0}")]
    Other(String),
}

/// Where a run's checkpoints go: (iteration, state, the iteration's metrics).
pub type CheckpointSink<'a> = dyn Fn(u32, Vec<u8>, Vec<(String, f64)>) + Sync + 'a;

/// What a run gets: its config, its seeds, the unlabeled experts, a progress
/// callback and a cancel flag, the state to resume from and a sink for new
/// checkpoints. Nothing else (no store, no spec, no globals).
pub struct RunContext<'a> {
    /// The run's environment.
    pub env: &'a EnvConfig,
    /// The run's method and its parameters.
    pub method: &'a MethodConfig,
    /// The run's seeds.
    pub seeds: SeedTree,
    /// The expert demonstrations, unlabelled for the learner.
    pub experts: &'a Mixture,
    /// Evaluation episodes per agent type.
    pub eval_episodes: usize,
    /// Whether evaluation takes each policy's most likely action.
    pub eval_deterministic: bool,
    /// Called with (iteration, iterations) as the run proceeds.
    pub progress: &'a (dyn Fn(u32, u32) + Sync),
    /// Raised to stop the run at the next iteration.
    pub cancel: &'a AtomicBool,
    /// A checkpoint this run wrote earlier (same run id, same binary).
    pub resume: Option<&'a [u8]>,
    /// Called with (iteration, state, that iteration's metrics) after each
    /// outer iteration but the last.
    pub checkpoint: &'a CheckpointSink<'a>,
}

impl RunContext<'_> {
    /// `Interrupted` once the cancel flag is raised.
    pub fn check_cancel(&self) -> Result<(), MethodError> {
        if self.cancel.load(std::sync::atomic::Ordering::Relaxed) {
            Err(MethodError::Interrupted)
        } else {
            Ok(())
        }
    }
}

/// A constraint-inference method: one file and one line in [`registry`].
pub trait Method: Sync {
    /// Its name in specs and the registry.
    fn name(&self) -> &'static str;
    /// One line on what it does.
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
    /// Runs it: the outer loop from `ctx`, to its metrics, evaluations and artifacts.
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

/// The method of that name.
pub fn lookup(name: &str) -> Option<&'static dyn Method> {
    registry().iter().copied().find(|m| m.name() == name)
}

/// Every method's name, in registry order.
pub fn names() -> Vec<&'static str> {
    registry().iter().map(|m| m.name()).collect()
}
