//! Expansion: a spec becomes a plan of fully resolved run configs, one per
//! environment × method variant × seed, each hashed (canonical JSON, SHA-256)
//! into its run id. Two specs that resolve to the same run share its id.

use crate::envs::EnvConfig;
use crate::experts::ExpertConfig;
use crate::methods::MethodConfig;
use serde::{Deserialize, Serialize};

mod demos;
pub mod driving;
pub mod estimate;
pub mod filter;
pub mod limits;
mod rekey;
pub use rekey::{rekey, RekeyError, Rekeyed};
mod resolve;
use resolve::*;
mod expand;
pub use expand::*;
#[cfg(test)]
mod tests;

/// How a run is evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfig {
    /// Evaluation episodes per agent type.
    pub episodes_per_type: usize,
    /// Greedy actions (ties broken at random) as the reference's evaluation.
    pub deterministic: bool,
}

/// The only input of a run. Serialised canonically, it is hashed into the run id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// The config's schema version: [`CONFIG_SCHEMA`] for a planned run, 1 for
    /// a stored config without the field (see [`crate::ids`]).
    #[serde(
        default = "crate::ids::schema1::version",
        skip_serializing_if = "crate::ids::schema1::active"
    )]
    pub schema: u32,
    /// The environment.
    pub env: EnvConfig,
    /// The method and its resolved parameters.
    pub method: MethodConfig,
    /// The run's seed.
    pub seed: u64,
    /// How the expert demonstrations are made or read.
    pub experts: ExpertConfig,
    /// How many expert trajectories the learner gets (split evenly over types).
    pub expert_rollouts: usize,
    /// How the run is evaluated.
    pub eval: EvalConfig,
}

impl RunConfig {
    /// The canonical JSON that the run id hashes.
    pub fn canonical_json(&self) -> String {
        // Struct fields serialise in declaration order and maps are BTreeMaps, so this is canonical.
        serde_json::to_string(self).expect("a RunConfig always serialises")
    }
    /// The run id: 16 hex digits of SHA-256 over the canonical JSON.
    pub fn id(&self) -> String {
        hash_json(self)
    }

    /// The id schema 1 gave this config (schema 1's JSON: no version field,
    /// and the fields it left out at their defaults left out).
    pub fn schema1_id(&self) -> String {
        crate::ids::hash_json_schema1(self)
    }
}

pub use crate::ids::{hash_json, hash_text, CONFIG_SCHEMA};

/// One run of a plan, with the names a listing shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannedRun {
    /// The run id.
    pub id: String,
    /// The environment's label.
    pub env: String,
    /// The method variant's label.
    pub method: String,
    /// The seed.
    pub seed: u64,
    /// The resolved config.
    pub config: RunConfig,
}

/// A spec expanded: every run it asks for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// The experiment's name.
    pub experiment: String,
    /// 16 hex digits of SHA-256 over the spec text.
    pub spec_hash: String,
    /// The runs, environments × variants × seeds.
    pub runs: Vec<PlannedRun>,
}

/// The Gridworld default (the reference's 20 per setting); MuJoCo takes its
/// reference config's count (see `expert_rollouts_for` in [`expand`]).
const DEFAULT_EXPERT_ROLLOUTS: usize = 20;
const DEFAULT_EVAL_EPISODES: usize = 10;
const DEFAULT_EXPERT_SEED: u64 = 123;
