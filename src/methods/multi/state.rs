//! What a multi-modal Gridworld run carries from one outer iteration to the
//! next, as one serialisable value: the checkpoint is this state written as
//! JSON, and resuming reads it back into a freshly built run. The networks
//! are kept as their weights (their shapes are the run's configuration's),
//! each code's policy as its action probabilities and ν, and the generators
//! as their exact positions.

use crate::methods::MethodError;
use crate::nn::Adam;
use crate::rl::ppo::RngState;
use serde::{Deserialize, Serialize};

/// The identifier's weights and optimiser.
#[derive(Serialize, Deserialize)]
pub enum SavedModel {
    Density(Vec<f32>, Adam),
    Classifier(Vec<f32>, Adam),
}

/// The loop's state after `iteration` outer iterations. Restoring it and
/// running the remaining iterations gives the same numbers as never
/// stopping (test `interrupted_gridworld_runs_resume_to_identical_results`).
#[derive(Serialize, Deserialize)]
pub struct LoopState {
    /// φ's weights and optimiser per code.
    pub phis: Vec<Vec<f32>>,
    pub phi_opts: Vec<Adam>,
    pub model: SavedModel,
    /// Each code's policy (action probabilities per state) and ν.
    pub probs: Vec<Vec<f64>>,
    pub nu: Vec<f64>,
    pub sample_rng: RngState,
    pub noise_rng: RngState,
    pub eval_rng: RngState,
    pub replay: Vec<Vec<(Vec<usize>, usize)>>,
}

/// The error of a checkpoint that cannot be read or does not fit the run.
pub fn bad(e: &dyn std::fmt::Display) -> MethodError {
    MethodError::Other(format!("checkpoint: {e}"))
}
