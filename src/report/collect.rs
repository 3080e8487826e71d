//! Collects a [`ReportInput`] from the store: the only place the report reads SQL results.

use super::model::{CostGrid, Curve, CurvePlot, MapFigure, MapPanel, ReportInput, Stat, TableRow};
use crate::envs::EnvConfig;
use crate::experts::ExpertDataset;
use crate::plan::RunConfig;
use crate::store::{Store, StoreError};
use std::collections::BTreeMap;

#[derive(Debug, thiserror::Error)]
pub enum CollectError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(
        "experiment `{0}` has no runs in the store (run `mmicrl-bench run` on its spec first)"
    )]
    NoRuns(String),
    #[error("stored data for run {run} is unreadable: {why}")]
    Bad { run: String, why: String },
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

fn first_seen<'a>(order: &mut Vec<String>, s: &'a str) {
    if !order.iter().any(|x| x == s) {
        order.push(s.to_string());
    }
}

pub fn collect(store: &Store, experiment: &str) -> Result<ReportInput, CollectError> {
    let runs = store.experiment_runs(experiment)?;
    if runs.is_empty() {
        return Err(CollectError::NoRuns(experiment.to_string()));
    }
    let (mut envs, mut methods) = (Vec::new(), Vec::new());
    for r in &runs {
        first_seen(&mut envs, &r.env);
        first_seen(&mut methods, &r.method);
    }
    let pos = |v: &[String], s: &str| v.iter().position(|x| x == s).unwrap_or(usize::MAX);

    // The table: per-seed means from the store, then mean ± std over seeds.
    let mut cells: BTreeMap<(usize, usize, i64), [Vec<f64>; 3]> = BTreeMap::new();
    for e in store.final_evals(experiment)? {
        let c = cells
            .entry((pos(&envs, &e.env), pos(&methods, &e.method), e.agent_type))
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
        })
        .collect();

    // Figure-2 maps: ground truth with experts, then each method's first done run.
    let mut maps = Vec::new();
    for env in &envs {
        let Some(first) = runs.iter().find(|r| &r.env == env) else {
            continue;
        };
        let cfg: RunConfig =
            serde_json::from_str(&first.config_json).map_err(|e| CollectError::Bad {
                run: first.run_id.clone(),
                why: e.to_string(),
            })?;
        let EnvConfig::Gridworld(map) = &cfg.env;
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
        for m in &methods {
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

    // Learning curves: every eval/ and recovery/ metric, mean ± std over seeds per iteration.
    let mut series: BTreeMap<(usize, String, usize), BTreeMap<i64, Vec<f64>>> = BTreeMap::new();
    for prefix in ["eval/", "recovery/"] {
        for m in store.metrics(experiment, prefix)? {
            series
                .entry((pos(&envs, &m.env), m.name.clone(), pos(&methods, &m.method)))
                .or_default()
                .entry(m.iteration)
                .or_default()
                .push(m.value);
        }
    }
    let mut curves: Vec<CurvePlot> = Vec::new();
    for ((e, metric, m), pts) in series {
        let curve = Curve {
            method: methods[m].clone(),
            points: pts
                .into_iter()
                .map(|(i, v)| (i as u32, Stat::from_values(&v)))
                .collect(),
        };
        match curves.last_mut() {
            Some(p) if p.env == envs[e] && p.metric == metric => p.curves.push(curve),
            _ => curves.push(CurvePlot {
                env: envs[e].clone(),
                metric,
                curves: vec![curve],
            }),
        }
    }
    Ok(ReportInput {
        experiment: experiment.to_string(),
        table,
        maps,
        curves,
    })
}
