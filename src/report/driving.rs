//! The driving part of a report (paper §5.4): a Table-2-like table per agent
//! type (feasible reward, violation rate, learned gap boundary against the
//! true minimum gap, identification accuracy), Figure 6 (the gaps of the
//! demonstrations per type) and Figure 7 (the gaps of the states each type's
//! learned policy visits, per method, one figure per setting: environment ×
//! seed).

use std::collections::BTreeMap;

use super::collect::{CollectError, Loaded, IDENT_METRIC};
use super::collect_mujoco::{bin_edges, histogram};
use super::model::{PositionsFigure, PositionsPanel, Stat};
use crate::envs::EnvConfig;
use crate::experts::demos::DemoSet;
use crate::store::Store;
use serde::Serialize;

const GAP_BINS: usize = 60;

/// One (environment, method, agent type) row of the driving table.
#[derive(Debug, Clone, Serialize)]
pub struct DrivingRow {
    /// Environment label.
    pub env: String,
    /// Method label.
    pub method: String,
    /// True agent type (0-based).
    pub agent_type: usize,
    /// The type's true minimum gap d_z.
    pub min_gap: f64,
    /// Feasible reward of the final evaluation.
    pub feasible_reward: Stat,
    /// Violation rate of the final evaluation, in [0, 1].
    pub violation_rate: Stat,
    /// Where φ of the type's code crosses 0.5 along the gap, over the seeds where it does.
    pub boundary: Stat,
    /// Seeds whose final φ crosses 0.5, of `seeds`.
    pub boundary_found: usize,
    /// Seeds with a final evaluation.
    pub seeds: usize,
    /// The identifier's accuracy (methods that identify), over seeds.
    pub identification: Option<Stat>,
}

/// Everything `report` renders for the driving environments; empty otherwise.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DrivingReport {
    /// One row per (environment, method, agent type).
    pub rows: Vec<DrivingRow>,
    /// Figure 6: one per environment, a single `demonstrations` panel.
    pub demos: Vec<PositionsFigure>,
    /// Figure 7: one per environment × seed, a panel per method.
    pub policies: Vec<PositionsFigure>,
}

impl DrivingReport {
    /// Whether the experiment has no driving rows or demonstrations.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty() && self.demos.is_empty()
    }
}

#[derive(serde::Deserialize)]
struct PositionsArtifact {
    positions: Vec<Vec<f64>>,
}

/// The final value of each run's metrics, by (run, metric).
fn finals(data: &Loaded) -> BTreeMap<(&str, &str), f64> {
    let mut last: BTreeMap<(&str, &str), (i64, f64)> = BTreeMap::new();
    for m in &data.metric_rows {
        let e = last
            .entry((m.run_id.as_str(), m.name.as_str()))
            .or_insert((m.iteration, m.value));
        if m.iteration >= e.0 {
            *e = (m.iteration, m.value);
        }
    }
    last.into_iter().map(|(k, (_, v))| (k, v)).collect()
}

fn rows(data: &Loaded, env: &str, gaps: &[f64]) -> Vec<DrivingRow> {
    let fin = finals(data);
    let mut out = Vec::new();
    for method in &data.methods {
        let runs: Vec<&str> = data
            .runs
            .iter()
            .filter(|r| r.env == env && &r.method == method && r.status == "done")
            .map(|r| r.run_id.as_str())
            .collect();
        if runs.is_empty() {
            continue;
        }
        let ident: Vec<f64> = runs
            .iter()
            .filter_map(|r| fin.get(&(*r, IDENT_METRIC)).copied())
            .collect();
        for (k, &d) in gaps.iter().enumerate() {
            let evals = data
                .evals
                .iter()
                .filter(|e| runs.contains(&e.run_id.as_str()) && e.agent_type == k as i64);
            let (fr, vr): (Vec<f64>, Vec<f64>) =
                evals.map(|e| (e.feasible_reward, e.violation_rate)).unzip();
            let found = format!("recovery/boundary_found/type{k}");
            let x = format!("recovery/boundary_x/type{k}");
            let xs: Vec<f64> = runs
                .iter()
                .filter(|r| fin.get(&(**r, found.as_str())).is_some_and(|f| *f > 0.5))
                .filter_map(|r| fin.get(&(*r, x.as_str())).copied())
                .collect();
            out.push(DrivingRow {
                env: env.to_string(),
                method: method.clone(),
                agent_type: k,
                min_gap: d,
                feasible_reward: Stat::from_values(&fr),
                violation_rate: Stat::from_values(&vr),
                boundary: Stat::from_values(&xs),
                boundary_found: xs.len(),
                seeds: runs.len(),
                identification: (!ident.is_empty()).then(|| Stat::from_values(&ident)),
            });
        }
    }
    out
}

fn figure(
    env: String,
    truth: &[f64],
    pooled: Vec<(String, usize, Vec<Vec<f64>>)>,
) -> PositionsFigure {
    let edges = bin_edges(
        pooled
            .iter()
            .flat_map(|(_, _, xs)| xs.iter().flatten())
            .chain(truth)
            .copied()
            .chain(std::iter::once(0.0)),
        GAP_BINS,
    );
    let panels = pooled
        .into_iter()
        .map(|(method, seeds, xs)| PositionsPanel {
            method,
            seeds,
            states: xs.iter().map(Vec::len).collect(),
            density: xs.iter().map(|x| histogram(x, &edges)).collect(),
        })
        .collect();
    PositionsFigure {
        env,
        edges,
        truth: truth.to_vec(),
        panels,
        quantity: Some("gap (m)".into()),
    }
}

/// Figure 6: the gap (first observation dim) of every demonstration step, per type.
fn demos_figure(
    store: &Store,
    env: &str,
    cfg: &crate::plan::RunConfig,
    gaps: &[f64],
) -> Result<Option<PositionsFigure>, CollectError> {
    let Some(bytes) = store.keyed_artifact(&cfg.experts.key())? else {
        return Ok(None);
    };
    let set = DemoSet::from_bytes(&bytes).map_err(|e| CollectError::Bad {
        run: cfg.experts.key(),
        why: e.to_string(),
    })?;
    let mut xs = vec![Vec::new(); gaps.len()];
    let labels = set.labels.clone().unwrap_or_default();
    for (t, &k) in set.trajectories.iter().zip(&labels) {
        if let Some(v) = xs.get_mut(k) {
            v.extend((0..t.len()).map(|s| t.obs_row(s)[0] as f64));
        }
    }
    Ok(Some(figure(
        format!("{env}: demonstrations"),
        gaps,
        vec![("demonstrations".into(), 1, xs)],
    )))
}

/// Figure 7 for one environment: per seed, each method's visited gaps per type.
fn policy_figures(
    store: &Store,
    data: &Loaded,
    env: &str,
    gaps: &[f64],
) -> Result<Vec<PositionsFigure>, CollectError> {
    let mut seeds: Vec<i64> = data
        .runs
        .iter()
        .filter(|r| r.env == env)
        .map(|r| r.seed)
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut out = Vec::new();
    for seed in seeds {
        let mut pooled = Vec::new();
        for method in &data.methods {
            let Some(r) = data.runs.iter().find(|r| {
                r.env == env && &r.method == method && r.seed == seed && r.status == "done"
            }) else {
                continue;
            };
            let Some(bytes) = store.run_artifact(&r.run_id, "positions")? else {
                continue;
            };
            let a: PositionsArtifact =
                serde_json::from_slice(&bytes).map_err(|e| CollectError::Bad {
                    run: r.run_id.clone(),
                    why: format!("positions: {e}"),
                })?;
            let xs = a
                .positions
                .into_iter()
                .take(gaps.len())
                .map(|p| p.into_iter().filter(|x| x.is_finite()).collect())
                .collect();
            pooled.push((method.clone(), 1, xs));
        }
        if !pooled.is_empty() {
            out.push(figure(format!("{env} seed {seed}"), gaps, pooled));
        }
    }
    Ok(out)
}

/// The driving report of the experiment's driving environments.
pub(super) fn collect(store: &Store, data: &Loaded) -> Result<DrivingReport, CollectError> {
    let mut rep = DrivingReport::default();
    for (env, cfg) in data.envs.iter().zip(&data.configs) {
        let EnvConfig::Driving(d) = &cfg.env else {
            continue;
        };
        rep.rows.extend(rows(data, env, &d.min_gaps));
        rep.demos
            .extend(demos_figure(store, env, cfg, &d.min_gaps)?);
        rep.policies
            .extend(policy_figures(store, data, env, &d.min_gaps)?);
    }
    Ok(rep)
}

fn cell(s: &Stat, digits: usize) -> String {
    if s.n == 0 || !s.mean.is_finite() {
        return "–".into();
    }
    format!("{:.digits$} ± {:.digits$}", s.mean, s.std)
}

/// The driving table as Markdown.
pub fn markdown(rows: &[DrivingRow]) -> String {
    let mut s = String::from(
        "| env | method | type | d_z (m) | feasible reward | violation rate | φ boundary (m) | found | boundary error (m) | identification |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let err = if r.boundary.n > 0 {
            format!("{:.1}", (r.boundary.mean - r.min_gap).abs())
        } else {
            "–".into()
        };
        s.push_str(&format!(
            "| {} | {} | z{} | {} | {} | {} | {} | {}/{} | {} | {} |\n",
            r.env,
            r.method,
            r.agent_type,
            r.min_gap,
            cell(&r.feasible_reward, 1),
            cell(&r.violation_rate, 2),
            cell(&r.boundary, 1),
            r.boundary_found,
            r.seeds,
            err,
            r.identification.as_ref().map_or("–".into(), |i| cell(i, 2)),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stat(v: &[f64]) -> Stat {
        Stat::from_values(v)
    }

    #[test]
    fn the_driving_table_snapshot() {
        let rows = vec![
            DrivingRow {
                env: "driving".into(),
                method: "mmicrl".into(),
                agent_type: 0,
                min_gap: 20.0,
                feasible_reward: stat(&[80.5, 82.25, 79.0]),
                violation_rate: stat(&[0.0, 0.1, 0.0]),
                boundary: stat(&[21.5, 18.25]),
                boundary_found: 2,
                seeds: 3,
                identification: Some(stat(&[0.9, 1.0, 0.95])),
            },
            DrivingRow {
                env: "driving".into(),
                method: "b2cl".into(),
                agent_type: 1,
                min_gap: 40.0,
                feasible_reward: stat(&[]),
                violation_rate: stat(&[1.0, 1.0, 0.8]),
                boundary: stat(&[]),
                boundary_found: 0,
                seeds: 3,
                identification: None,
            },
        ];
        insta::assert_snapshot!(markdown(&rows));
    }
}
