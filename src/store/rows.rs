//! The rows the store hands out: run states, stored runs, final evaluations and metrics, and the run lock.

/// Held while a process runs a store's runs (see [`Store::lock_for_runs`]);
/// dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    pub(super) _file: std::fs::File,
}

/// Where a stored run stands.
#[derive(Debug, Clone, PartialEq)]
pub struct RunState {
    pub status: String,
    pub git_commit: Option<String>,
    pub error: Option<String>,
    pub attempts: i64,
    pub wall_seconds: Option<f64>,
    /// The run's last checkpoint, if one is kept: (iteration, binary).
    pub checkpoint: Option<(i64, String)>,
}

/// A run of an experiment as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRun {
    pub run_id: String,
    pub env: String,
    pub method: String,
    pub seed: i64,
    pub status: String,
    pub position: i64,
    pub config_json: String,
}

/// One row of the `run_eval` view.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEvalRow {
    pub run_id: String,
    pub env: String,
    pub method: String,
    pub seed: i64,
    pub agent_type: i64,
    pub episodes: i64,
    pub feasible_reward: f64,
    pub violation_rate: f64,
    pub reach_rate: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MetricRow {
    pub run_id: String,
    pub env: String,
    pub method: String,
    pub seed: i64,
    pub iteration: i64,
    pub name: String,
    pub value: f64,
}
