//! The rows the store hands out: run states, stored runs, final evaluations and metrics, and the run lock.

/// Held while a process runs a store's runs (see [`Store::lock_for_runs`](super::Store::lock_for_runs));
/// dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    pub(super) _file: std::fs::File,
}

/// Where a stored run stands.
#[derive(Debug, Clone, PartialEq)]
pub struct RunState {
    /// `queued`, `running`, `done`, `failed` or `interrupted`.
    pub status: String,
    /// The commit of the binary that last ran it.
    pub git_commit: Option<String>,
    /// Why it failed, for a failed run.
    pub error: Option<String>,
    /// How many times it has been started.
    pub attempts: i64,
    /// Wall time of its last attempt that ended, in seconds.
    pub wall_seconds: Option<f64>,
    /// The run's last checkpoint, if one is kept: (iteration, binary).
    pub checkpoint: Option<(i64, String)>,
}

/// A run of an experiment as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRun {
    /// Content hash of the run's resolved config.
    pub run_id: String,
    /// The environment's label.
    pub env: String,
    /// The method's name.
    pub method: String,
    /// The run's seed.
    pub seed: i64,
    /// `queued`, `running`, `done`, `failed` or `interrupted`.
    pub status: String,
    /// The run's place in the experiment's order.
    pub position: i64,
    /// The resolved run config, as JSON.
    pub config_json: String,
}

/// One row of the `run_eval` view.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEvalRow {
    /// Content hash of the run's resolved config.
    pub run_id: String,
    /// The environment's label.
    pub env: String,
    /// The method's name.
    pub method: String,
    /// The run's seed.
    pub seed: i64,
    /// The true agent type evaluated.
    pub agent_type: i64,
    /// Evaluation episodes averaged.
    pub episodes: i64,
    /// Mean feasible reward over the episodes.
    pub feasible_reward: f64,
    /// Fraction of the episodes that violated the type's true constraint, in [0, 1].
    pub violation_rate: f64,
    /// Fraction of the episodes that reached the goal, in [0, 1].
    pub reach_rate: f64,
}

/// One per-iteration metric of a run, with the run's identity.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricRow {
    /// Content hash of the run's resolved config.
    pub run_id: String,
    /// The environment's label.
    pub env: String,
    /// The method's name.
    pub method: String,
    /// The run's seed.
    pub seed: i64,
    /// The outer iteration the metric is of.
    pub iteration: i64,
    /// The metric's name, e.g. `eval/violation_rate/type0`.
    pub name: String,
    /// Its value.
    pub value: f64,
}
