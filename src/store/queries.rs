//! Reading an experiment back: its runs, final evaluations and metrics.

use super::*;
use sqlx::Row;

impl Store {
    /// The runs of `experiment`, in the experiment's order.
    pub fn experiment_runs(&self, experiment: &str) -> Result<Vec<StoredRun>, StoreError> {
        self.rt
            .block_on(
                sqlx::query("SELECT r.run_id, r.env, r.method, r.seed, r.status, x.position, r.config_json FROM experiment_runs x JOIN runs r USING (run_id) WHERE x.experiment = ? ORDER BY x.position")
                    .bind(experiment)
                    .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| StoredRun { run_id: r.get(0), env: r.get(1), method: r.get(2), seed: r.get(3), status: r.get(4), position: r.get(5), config_json: r.get(6) })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Per run and type, the means of its last evaluation (the `run_eval` view).
    pub fn final_evals(&self, experiment: &str) -> Result<Vec<RunEvalRow>, StoreError> {
        self.rt
            .block_on(
                sqlx::query(
                    "SELECT v.run_id, v.env, v.method, v.seed, v.agent_type, v.episodes, v.feasible_reward, v.violation_rate, v.reach_rate
                     FROM run_eval v JOIN experiment_runs x USING (run_id)
                     WHERE x.experiment = ? AND v.iteration = (SELECT MAX(iteration) FROM evaluations e WHERE e.run_id = v.run_id)
                     ORDER BY x.position, v.agent_type",
                )
                .bind(experiment)
                .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| RunEvalRow {
                        run_id: r.get(0),
                        env: r.get(1),
                        method: r.get(2),
                        seed: r.get(3),
                        agent_type: r.get(4),
                        episodes: r.get(5),
                        feasible_reward: r.get(6),
                        violation_rate: r.get(7),
                        reach_rate: r.get(8),
                    })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Metrics of an experiment's done runs whose name starts with `prefix`.
    pub fn metrics(&self, experiment: &str, prefix: &str) -> Result<Vec<MetricRow>, StoreError> {
        self.rt
            .block_on(
                sqlx::query(
                    "SELECT m.run_id, r.env, r.method, r.seed, m.iteration, m.name, m.value
                     FROM metrics m JOIN runs r USING (run_id) JOIN experiment_runs x USING (run_id)
                     WHERE x.experiment = ? AND r.status = 'done' AND substr(m.name, 1, length(?)) = ?
                     ORDER BY x.position, m.name, m.iteration",
                )
                .bind(experiment)
                .bind(prefix)
                .bind(prefix)
                .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| MetricRow { run_id: r.get(0), env: r.get(1), method: r.get(2), seed: r.get(3), iteration: r.get(4), name: r.get(5), value: r.get::<Option<f64>, _>(6).unwrap_or(f64::NAN) })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// All metrics of one run, in (iteration, name) order: for determinism checks.
    pub fn run_metrics(&self, run_id: &str) -> Result<Vec<(i64, String, f64)>, StoreError> {
        self.rt
            .block_on(sqlx::query("SELECT iteration, name, value FROM metrics WHERE run_id = ? ORDER BY iteration, name").bind(run_id).fetch_all(&self.pool))
            .map(|rows| rows.into_iter().map(|r| (r.get(0), r.get(1), r.get::<Option<f64>, _>(2).unwrap_or(f64::NAN))).collect())
            .map_err(|e| self.sql(e))
    }
}
