//! What a loop hands to the store besides its evaluations: the JSON
//! artifacts every loop writes (φ's weights, evaluation trajectories, the
//! identification per round) and the rows of one iteration's metrics.

use crate::methods::{ArtifactOut, MethodError, Metric};
use crate::nn::MlpSpec;
use serde::Serialize;

/// One named JSON artifact.
pub fn json<T: Serialize>(name: &str, kind: &str, v: &T) -> Result<ArtifactOut, MethodError> {
    let bytes = serde_json::to_vec(v)
        .map_err(|e| MethodError::Other(format!("serialising {name}: {e}")))?;
    Ok(ArtifactOut {
        name: name.into(),
        kind: kind.into(),
        bytes,
    })
}

/// The stored evaluation trajectories of a Gridworld run.
#[derive(Debug, Serialize)]
pub struct TrajectoriesArtifact {
    /// Per learned agent: its evaluation trajectories as cell paths.
    pub agents: Vec<Vec<Vec<(usize, usize)>>>,
}

/// A stored network: its shape and its weights.
#[derive(Debug, Serialize)]
pub struct ModelArtifact {
    /// The network's shape.
    pub spec: MlpSpec,
    /// Its weights, in the network's parameter order.
    pub params: Vec<f32>,
}

/// The stored identification of a multi-modal run, round by round.
#[derive(Debug, Serialize)]
pub struct IdentificationArtifact {
    /// Per iteration, per expert trajectory: the code it was given (per step
    /// for a step-level identifier, majority of its steps).
    pub codes: Vec<Vec<usize>>,
    /// The true labels; absent for imported demonstrations without them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub labels: Option<Vec<usize>>,
}

/// Appends one iteration's metrics, in order, to the run's.
pub fn push_iteration(out: &mut Vec<Metric>, iteration: u32, metrics: Vec<(String, f64)>) {
    out.extend(metrics.into_iter().map(|(name, value)| Metric {
        iteration,
        name,
        value,
    }));
}
