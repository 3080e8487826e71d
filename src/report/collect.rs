//! Collects a [`ReportInput`] from the store: the only place the report reads SQL results.

use super::model::{
    CostGrid, Curve, CurvePlot, MapFigure, MapPanel, Report, ReportInput, RobustnessFigure, Stat,
    TableRow,
};
use crate::envs::EnvConfig;
use crate::experts::ExpertDataset;
use crate::plan::RunConfig;
use crate::store::{MetricRow, RunEvalRow, Store, StoreError, StoredRun};
use std::collections::BTreeMap;

/// Why a report's input cannot be collected from the store.
#[derive(Debug, thiserror::Error)]
pub enum CollectError {
    /// The store could not be read.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The experiment has no runs in the store; its name.
    #[error(
        "experiment `{0}` has no runs in the store (run `mmicrl-bench run` on its spec first)"
    )]
    NoRuns(String),
    /// A run's stored metrics or artifacts do not decode.
    #[error("stored data for run {run} is unreadable: {why}")]
    Bad {
        /// The run's id.
        run: String,
        /// What does not decode.
        why: String,
    },
    /// A method named for the report is not in the experiment.
    #[error("`{method}` is not a method of this experiment (its methods: {known})")]
    UnknownMethod {
        /// The name given.
        method: String,
        /// The experiment's methods, comma-separated.
        known: String,
    },
}

/// Trajectories per type drawn on the ground-truth panel.
const GT_TRAJECTORIES: usize = 10;

#[derive(serde::Deserialize)]
struct ConstraintMap {
    cost: Vec<Vec<f64>>,
}

#[derive(serde::Deserialize)]
struct Trajectories {
    agents: Vec<Vec<Vec<(usize, usize)>>>,
}

pub(super) fn first_seen(order: &mut Vec<String>, s: &str) {
    if !order.iter().any(|x| x == s) {
        order.push(s.to_string());
    }
}

/// The identification accuracy of the multi-modal methods.
pub(super) const IDENT_METRIC: &str = "recovery/ident_accuracy";

/// The method label of the unperturbed reference in the robustness figure.
pub(super) const ROBUSTNESS_REFERENCE: &str = "mmicrl";

fn iou_metric(k: usize) -> String {
    format!("recovery/iou/type{k}")
}

/// Per (env, method, metric name), one value per run.
pub(super) type FinalValues = BTreeMap<(String, String, String), Vec<f64>>;

/// Per (env, method, metric name), one value per run: the metric at the last
/// iteration that run logged it (its final iteration), in store order.
fn final_values(rows: &[MetricRow]) -> FinalValues {
    let mut last: BTreeMap<(&str, &str), &MetricRow> = BTreeMap::new();
    let mut order: Vec<(&str, &str)> = Vec::new();
    for m in rows {
        let key = (m.run_id.as_str(), m.name.as_str());
        match last.get(&key) {
            Some(prev) if prev.iteration > m.iteration => {}
            Some(_) => {
                last.insert(key, m);
            }
            None => {
                order.push(key);
                last.insert(key, m);
            }
        }
    }
    let mut out: BTreeMap<(String, String, String), Vec<f64>> = BTreeMap::new();
    for key in order {
        let m = last[&key];
        out.entry((m.env.clone(), m.method.clone(), m.name.clone()))
            .or_default()
            .push(m.value);
    }
    out
}

/// A robustness-test run: its label says so, or its config mislabels demonstrations.
pub(super) fn is_mislabel_run(r: &StoredRun) -> bool {
    if r.method.contains("mislabel") {
        return true;
    }
    serde_json::from_str::<serde_json::Value>(&r.config_json)
        .ok()
        .and_then(|v| {
            v.pointer("/method/params/multi/mislabel")
                .and_then(serde_json::Value::as_f64)
        })
        .is_some_and(|f| f > 0.0)
}

/// The method labels of `env`'s robustness figure, in spec order: the plain
/// reference first (when the experiment has it), then every mislabel variant.
/// Empty when `env` has no mislabel variant.
pub(super) fn robustness_methods(runs: &[StoredRun], env: &str) -> Vec<String> {
    let mut variants: Vec<String> = Vec::new();
    for r in runs.iter().filter(|r| r.env == env && is_mislabel_run(r)) {
        first_seen(&mut variants, &r.method);
    }
    if variants.is_empty() {
        return variants;
    }
    let has_reference = runs
        .iter()
        .any(|r| r.env == env && r.method == ROBUSTNESS_REFERENCE);
    let mut out = Vec::new();
    if has_reference && !variants.iter().any(|v| v == ROBUSTNESS_REFERENCE) {
        out.push(ROBUSTNESS_REFERENCE.to_string());
    }
    out.extend(variants);
    out
}

/// What `report` is asked for beyond the spec.
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// The methods (labels) of Figure 3's panels; None: InfoGAIL-ICRL and MMICRL,
    /// those the experiment has.
    pub positions_methods: Option<Vec<String>>,
}

/// An experiment's data, read from the store once for every part of the report.
pub(super) struct Loaded {
    pub experiment: String,
    pub runs: Vec<StoredRun>,
    /// Environment labels in spec order.
    pub envs: Vec<String>,
    /// Method labels in spec order (a method's colour is its index here).
    pub methods: Vec<String>,
    /// The first run's config of each environment, at the env's index.
    pub configs: Vec<RunConfig>,
    /// Every eval/ and recovery/ metric of the done runs.
    pub metric_rows: Vec<MetricRow>,
    /// Per run and type, the means of its final evaluation.
    pub evals: Vec<RunEvalRow>,
}

impl Loaded {
    pub fn load(store: &Store, experiment: &str) -> Result<Loaded, CollectError> {
        let runs = store.experiment_runs(experiment)?;
        if runs.is_empty() {
            return Err(CollectError::NoRuns(experiment.to_string()));
        }
        let (mut envs, mut methods, mut configs) = (Vec::new(), Vec::new(), Vec::new());
        for r in &runs {
            if !envs.contains(&r.env) {
                // An env's first run speaks for its config (all its runs share the env).
                configs.push(
                    serde_json::from_str::<RunConfig>(&r.config_json).map_err(|e| {
                        CollectError::Bad {
                            run: r.run_id.clone(),
                            why: e.to_string(),
                        }
                    })?,
                );
                envs.push(r.env.clone());
            }
            first_seen(&mut methods, &r.method);
        }
        let mut metric_rows: Vec<MetricRow> = Vec::new();
        for prefix in ["eval/", "recovery/"] {
            metric_rows.extend(store.metrics(experiment, prefix)?);
        }
        let evals = store.final_evals(experiment)?;
        Ok(Loaded {
            experiment: experiment.to_string(),
            runs,
            envs,
            methods,
            configs,
            metric_rows,
            evals,
        })
    }

    /// The position of `s` in `v`; usize::MAX (sorting last) when absent.
    pub fn pos(v: &[String], s: &str) -> usize {
        v.iter().position(|x| x == s).unwrap_or(usize::MAX)
    }

    /// A MuJoCo or driving environment: those have tables of their own.
    pub fn is_mujoco(&self, env: &str) -> bool {
        let e = Self::pos(&self.envs, env);
        matches!(
            self.configs.get(e).map(|c| &c.env),
            Some(EnvConfig::Mujoco(_) | EnvConfig::Driving(_))
        )
    }
}

/// The generic and Gridworld parts of the report (the table, maps, curves and
/// robustness figures; MuJoCo environments have their own table and robustness
/// figure in [`collect_report`]).
pub fn collect(store: &Store, experiment: &str) -> Result<ReportInput, CollectError> {
    collect_base(store, &Loaded::load(store, experiment)?)
}

/// The whole report: [`collect`]'s parts and the MuJoCo parts (paper section 5.2).
pub fn collect_report(
    store: &Store,
    experiment: &str,
    opts: &ReportOptions,
) -> Result<Report, CollectError> {
    let data = Loaded::load(store, experiment)?;
    Ok(Report {
        base: collect_base(store, &data)?,
        continuous: super::collect_mujoco::collect(store, &data, opts)?,
        driving: super::driving::collect(store, &data)?,
    })
}

fn collect_base(store: &Store, data: &Loaded) -> Result<ReportInput, CollectError> {
    let (envs, methods) = (&data.envs, &data.methods);
    let pos = Loaded::pos;
    let metric_rows = &data.metric_rows;
    let finals = final_values(metric_rows);
    let final_stat = |env: &str, method: &str, name: &str| {
        let key = (env.to_string(), method.to_string(), name.to_string());
        Stat::from_values(finals.get(&key).map_or(&[][..], Vec::as_slice))
    };

    // The table: per-seed means from the store, then mean ± std over seeds.
    let mut cells: BTreeMap<(usize, usize, i64), [Vec<f64>; 3]> = BTreeMap::new();
    for e in data.evals.iter().filter(|e| !data.is_mujoco(&e.env)) {
        let c = cells
            .entry((pos(envs, &e.env), pos(methods, &e.method), e.agent_type))
            .or_default();
        c[0].push(e.feasible_reward);
        c[1].push(e.violation_rate);
        c[2].push(e.reach_rate);
    }
    let table = cells
        .into_iter()
        .map(|((e, m, k), v)| TableRow {
            env: envs[e].clone(),
            method: methods[m].clone(),
            agent_type: k as usize,
            feasible_reward: Stat::from_values(&v[0]),
            violation_rate: Stat::from_values(&v[1]),
            reach_rate: Stat::from_values(&v[2]),
            violating_seeds: v[1].iter().filter(|&&x| x > 0.0).count(),
            reaching_seeds: v[2].iter().filter(|&&x| x >= 1.0).count(),
            constraint_iou: final_stat(&envs[e], &methods[m], &iou_metric(k as usize)),
            identification: final_stat(&envs[e], &methods[m], IDENT_METRIC),
        })
        .collect();

    // Figure-2 maps: ground truth with experts, then each method's first done run.
    let (maps, n_types_of) = map_figures(store, data)?;

    // Learning curves: every eval/ and recovery/ metric, mean ± std over seeds per iteration.
    let mut series: BTreeMap<(usize, String, usize), BTreeMap<i64, Vec<f64>>> = BTreeMap::new();
    for m in metric_rows {
        series
            .entry((pos(envs, &m.env), m.name.clone(), pos(methods, &m.method)))
            .or_default()
            .entry(m.iteration)
            .or_default()
            .push(m.value);
    }
    let mut curves: Vec<CurvePlot> = Vec::new();
    for ((e, metric, m), pts) in &series {
        let curve = curve_of(methods, *m, pts);
        match curves.last_mut() {
            Some(p) if p.env == envs[*e] && &p.metric == metric => p.curves.push(curve),
            _ => curves.push(CurvePlot {
                env: envs[*e].clone(),
                metric: metric.clone(),
                curves: vec![curve],
            }),
        }
    }

    // Robustness (paper Figure 5): mislabel variants against the plain reference
    // (the MuJoCo ones are drawn against environment steps, in collect_mujoco).
    let robustness = robustness_figures(data, &series, &n_types_of);
    let decomposition = super::collect_decomposition::rows(data, &finals);
    Ok(ReportInput {
        experiment: data.experiment.clone(),
        table,
        maps,
        curves,
        robustness,
        decomposition,
    })
}

/// The series' points as one method's curve, mean ± std over seeds per iteration.
fn curve_of(methods: &[String], m: usize, pts: &BTreeMap<i64, Vec<f64>>) -> Curve {
    Curve {
        method: methods[m].clone(),
        colour: m,
        points: pts
            .iter()
            .map(|(&i, v)| (i as u32, Stat::from_values(v)))
            .collect(),
    }
}

/// Figure-2 maps of the Gridworld environments: ground truth with the
/// experts, then each method's first done run; and every environment's
/// number of agent types.
fn map_figures<'d>(
    store: &Store,
    data: &'d Loaded,
) -> Result<(Vec<MapFigure>, BTreeMap<&'d str, usize>), CollectError> {
    let (runs, envs, methods) = (&data.runs, &data.envs, &data.methods);
    let mut maps = Vec::new();
    let mut n_types_of: BTreeMap<&str, usize> = BTreeMap::new();
    for (env, cfg) in envs.iter().zip(&data.configs) {
        let Some(first) = runs.iter().find(|r| &r.env == env) else {
            continue;
        };
        n_types_of.insert(env.as_str(), cfg.env.n_types());
        // Figure-2 maps exist only for the Gridworld.
        let EnvConfig::Gridworld(map) = &cfg.env else {
            continue;
        };
        let mut expert_paths = vec![Vec::new(); map.n_types()];
        if let Some(bytes) = store.keyed_artifact(&cfg.experts.key())? {
            let ds: ExpertDataset =
                serde_json::from_slice(&bytes).map_err(|e| CollectError::Bad {
                    run: first.run_id.clone(),
                    why: format!("expert dataset: {e}"),
                })?;
            for (t, &l) in ds.trajectories.iter().zip(&ds.labels) {
                if expert_paths[l].len() < GT_TRAJECTORIES {
                    expert_paths[l].push(t.cells.clone());
                }
            }
        }
        let truth = (0..map.n_types())
            .map(|k| CostGrid {
                cost: map
                    .unsafe_mask(k)
                    .into_iter()
                    .map(|u| u as u8 as f64)
                    .collect(),
            })
            .collect();
        let mut panels = vec![MapPanel {
            title: "ground truth".into(),
            costs: truth,
            trajectories: expert_paths,
        }];
        for m in methods {
            let Some(r) = runs
                .iter()
                .find(|r| &r.env == env && &r.method == m && r.status == "done")
            else {
                continue;
            };
            let bad = |why: String| CollectError::Bad {
                run: r.run_id.clone(),
                why,
            };
            let cm: ConstraintMap = match store.run_artifact(&r.run_id, "constraint_map")? {
                Some(b) => serde_json::from_slice(&b).map_err(|e| bad(e.to_string()))?,
                None => continue,
            };
            let tr: Trajectories = match store.run_artifact(&r.run_id, "trajectories")? {
                Some(b) => serde_json::from_slice(&b).map_err(|e| bad(e.to_string()))?,
                None => Trajectories { agents: vec![] },
            };
            panels.push(MapPanel {
                title: format!("{m} (seed {})", r.seed),
                costs: cm.cost.into_iter().map(|cost| CostGrid { cost }).collect(),
                trajectories: tr.agents,
            });
        }
        maps.push(MapFigure {
            env: env.clone(),
            rows: map.rows,
            cols: map.cols,
            start: map.start,
            goal: map.goal,
            panels,
        });
    }

    Ok((maps, n_types_of))
}

/// Robustness figures of the Gridworld environments: the mislabel variants'
/// curves against the plain reference's.
fn robustness_figures(
    data: &Loaded,
    series: &BTreeMap<(usize, String, usize), BTreeMap<i64, Vec<f64>>>,
    n_types_of: &BTreeMap<&str, usize>,
) -> Vec<RobustnessFigure> {
    let (runs, envs, methods) = (&data.runs, &data.envs, &data.methods);
    let pos = Loaded::pos;
    let mut robustness = Vec::new();
    for (e, env) in envs.iter().enumerate() {
        if data.is_mujoco(env) {
            continue;
        }
        let labels = robustness_methods(runs, env);
        if labels.is_empty() {
            continue;
        }
        let plot = |metric: String| CurvePlot {
            env: env.clone(),
            curves: labels
                .iter()
                .filter_map(|l| {
                    let m = pos(methods, l);
                    series
                        .get(&(e, metric.clone(), m))
                        .map(|pts| curve_of(methods, m, pts))
                })
                .collect(),
            metric,
        };
        let n_types = n_types_of.get(env.as_str()).copied().unwrap_or(0);
        robustness.push(RobustnessFigure {
            env: env.clone(),
            violation_rate: (0..n_types)
                .map(|k| plot(format!("eval/violation_rate/type{k}")))
                .collect(),
            feasible_reward: (0..n_types)
                .map(|k| plot(format!("eval/feasible_reward/type{k}")))
                .collect(),
            identification: plot(IDENT_METRIC.to_string()),
        });
    }
    robustness
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metric(run: &str, method: &str, it: i64, name: &str, value: f64) -> MetricRow {
        MetricRow {
            run_id: run.into(),
            env: "g".into(),
            method: method.into(),
            seed: 0,
            iteration: it,
            name: name.into(),
            value,
        }
    }

    fn stored(run: &str, env: &str, method: &str, config_json: &str) -> StoredRun {
        StoredRun {
            run_id: run.into(),
            env: env.into(),
            method: method.into(),
            seed: 1,
            status: "done".into(),
            position: 0,
            config_json: config_json.into(),
        }
    }

    #[test]
    fn final_values_take_each_runs_last_iteration() {
        let rows = vec![
            metric("r1", "mmicrl", 0, IDENT_METRIC, 0.5),
            metric("r1", "mmicrl", 19, IDENT_METRIC, 0.9),
            metric("r1", "mmicrl", 3, IDENT_METRIC, 0.6),
            metric("r2", "mmicrl", 19, IDENT_METRIC, 0.7),
            metric("r1", "mmicrl", 19, "recovery/iou/type0", 0.25),
            metric("r3", "b2cl", 19, "recovery/iou/type0", 0.5),
        ];
        let f = final_values(&rows);
        let key = |m: &str, n: &str| ("g".to_string(), m.to_string(), n.to_string());
        assert_eq!(f[&key("mmicrl", IDENT_METRIC)], vec![0.9, 0.7]);
        assert_eq!(f[&key("mmicrl", "recovery/iou/type0")], vec![0.25]);
        assert_eq!(f[&key("b2cl", "recovery/iou/type0")], vec![0.5]);
        assert!(!f.contains_key(&key("b2cl", IDENT_METRIC)));
        assert_eq!(f.len(), 3);
    }

    #[test]
    fn robustness_variants_by_label_or_config() {
        let cfg = |f: f64| format!(r#"{{"method":{{"params":{{"multi":{{"mislabel":{f}}}}}}}}}"#);
        let runs = vec![
            stored("a", "g1", "b2cl", "{}"),
            stored("b", "g1", "mmicrl", &cfg(0.0)),
            stored("c", "g1", "mmicrl-mislabel", &cfg(0.2)),
            stored("d", "g2", "mmicrl", &cfg(0.0)),
            stored("e", "g2", "noisy", &cfg(0.1)),
            stored("f", "g3", "mmicrl", &cfg(0.0)),
            stored("g", "g4", "mmicrl-mislabel", "not json"),
        ];
        assert!(
            is_mislabel_run(&runs[2]) && is_mislabel_run(&runs[4]) && is_mislabel_run(&runs[6])
        );
        assert!(!is_mislabel_run(&runs[0]) && !is_mislabel_run(&runs[1]));
        assert_eq!(
            robustness_methods(&runs, "g1"),
            ["mmicrl", "mmicrl-mislabel"]
        );
        assert_eq!(robustness_methods(&runs, "g2"), ["mmicrl", "noisy"]);
        assert!(robustness_methods(&runs, "g3").is_empty());
        // No plain reference in g4: the variant alone.
        assert_eq!(robustness_methods(&runs, "g4"), ["mmicrl-mislabel"]);
    }
}
