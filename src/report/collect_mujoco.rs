//! Collects the MuJoCo part of a report (paper section 5.2: Table 2, Figures 3–5,
//! and the IQM and constraint-boundary tables) from the store.

use std::collections::BTreeMap;

use super::collect::{
    first_seen, is_mislabel_run, robustness_methods, CollectError, Loaded, ReportOptions,
    IDENT_METRIC,
};
use super::iqm::{bootstrap_rng, iqm_interval, RESAMPLES};
use super::model::{
    BoundaryRow, ContinuousReport, ContinuousRow, Curve, CurvePlot, EnvSteps, ExpertRatio,
    ExpertRow, ExpertStats, ExpertsTable, IqmRow, LearningFigure, MujocoEnv, PositionsFigure,
    PositionsPanel, RobustnessFigure, Stat,
};
use super::names::env_title;
use crate::envs::EnvConfig;
use crate::experts::ExpertQuality;
use crate::store::Store;

/// Figure 3's panels unless `--positions-methods` says otherwise (the paper's two rows).
pub const DEFAULT_POSITIONS_METHODS: [&str; 2] = ["infogail-icrl", "mmicrl"];

/// Histogram bins of Figure 3.
const POSITION_BINS: usize = 60;

const ENV_STEPS_METRIC: &str = "train/env_steps";

#[derive(serde::Deserialize)]
struct PositionsArtifact {
    /// Per true type: the root x of every visited state.
    positions: Vec<Vec<f64>>,
}

/// (env, method, type) index → per-seed final (feasible reward, violation rate).
type Finals = BTreeMap<(usize, usize, usize), (Vec<f64>, Vec<f64>)>;

/// (env, method, metric) → iteration → per-run values.
type Series = BTreeMap<(String, String, String), BTreeMap<i64, Vec<f64>>>;

fn series_of<'a>(rows: impl IntoIterator<Item = &'a crate::store::MetricRow>) -> Series {
    let mut out = Series::new();
    for m in rows {
        out.entry((m.env.clone(), m.method.clone(), m.name.clone()))
            .or_default()
            .entry(m.iteration)
            .or_default()
            .push(m.value);
    }
    out
}

/// The MuJoCo environments of the experiment, in spec order.
fn mujoco_envs(data: &Loaded) -> Result<Vec<MujocoEnv>, CollectError> {
    let mut out = Vec::new();
    for (label, cfg) in data.envs.iter().zip(&data.configs) {
        let EnvConfig::Mujoco(m) = &cfg.env else {
            continue;
        };
        let task = m.task().map_err(|e| CollectError::Bad {
            run: data
                .runs
                .iter()
                .find(|r| &r.env == label)
                .map_or_else(String::new, |r| r.run_id.clone()),
            why: e.to_string(),
        })?;
        out.push(MujocoEnv {
            label: label.clone(),
            title: env_title(label),
            threshold: task.threshold(),
            n_types: cfg.env.n_types(),
        });
    }
    Ok(out)
}

/// Figure 3's methods: the requested ones (each must be a method of the
/// experiment), or the paper's two, those present.
fn positions_methods(data: &Loaded, opts: &ReportOptions) -> Result<Vec<String>, CollectError> {
    match &opts.positions_methods {
        Some(asked) => {
            let mut out = Vec::new();
            for m in asked {
                if !data.methods.contains(m) {
                    return Err(CollectError::UnknownMethod {
                        method: m.clone(),
                        known: data.methods.join(", "),
                    });
                }
                first_seen(&mut out, m);
            }
            Ok(out)
        }
        None => Ok(DEFAULT_POSITIONS_METHODS
            .iter()
            .filter(|m| data.methods.iter().any(|x| x == *m))
            .map(|m| m.to_string())
            .collect()),
    }
}

pub(super) fn collect(
    store: &Store,
    data: &Loaded,
    opts: &ReportOptions,
) -> Result<ContinuousReport, CollectError> {
    let figure3_methods = positions_methods(data, opts)?;
    let envs = mujoco_envs(data)?;
    if envs.is_empty() {
        return Ok(ContinuousReport::default());
    }
    let is_env = |e: &str| envs.iter().any(|x| x.label == e);
    // Table 2 and Figure 4 compare the methods; the mislabel variants are the
    // robustness test (Figure 5), as in the paper.
    let compared = |env: &str, method: &str| {
        !data
            .runs
            .iter()
            .any(|r| r.env == env && r.method == method && is_mislabel_run(r))
    };
    let methods: Vec<String> = data
        .methods
        .iter()
        .filter(|m| {
            data.runs
                .iter()
                .any(|r| &r.method == *m && is_env(&r.env) && compared(&r.env, m))
        })
        .cloned()
        .collect();
    let pos = Loaded::pos;

    // Final-iteration per-seed values, per (env, method, type): Table 2 and the IQMs.
    let mut finals = Finals::new();
    for e in data.evals.iter().filter(|e| is_env(&e.env)) {
        let c = finals
            .entry((
                pos(&data.envs, &e.env),
                pos(&data.methods, &e.method),
                e.agent_type as usize,
            ))
            .or_default();
        c.0.push(e.feasible_reward);
        c.1.push(e.violation_rate);
    }
    let rows = finals
        .iter()
        .filter(|((e, m, _), _)| compared(&data.envs[*e], &data.methods[*m]))
        .map(|(&(e, m, k), (fr, vr))| ContinuousRow {
            env: data.envs[e].clone(),
            method: data.methods[m].clone(),
            agent_type: k,
            feasible_reward: Stat::from_values(fr),
            violation_rate: Stat::from_values(vr),
        })
        .collect();

    let iqm = iqm_rows(data, &finals);
    let boundaries = boundary_rows(data, &envs);
    let experts = experts_table(store, data, &envs, &finals)?;
    let positions = positions_figures(store, data, &envs, &figure3_methods)?;

    // Learning curves against the mean (over seeds) environment steps at each iteration.
    let steps = store.metrics(&data.experiment, ENV_STEPS_METRIC)?;
    let mut mean_steps: BTreeMap<(String, String), BTreeMap<i64, f64>> = BTreeMap::new();
    for ((env, method, _), by_it) in series_of(&steps) {
        let means = by_it
            .into_iter()
            .map(|(it, v)| (it, v.iter().sum::<f64>() / v.len().max(1) as f64))
            .collect();
        mean_steps.insert((env, method), means);
    }
    let series = series_of(data.metric_rows.iter().filter(|m| is_env(&m.env)));
    let curve = |env: &str, method: &str, metric: &str| -> Option<Curve<EnvSteps>> {
        let by_it = series.get(&(env.to_string(), method.to_string(), metric.to_string()))?;
        let x = mean_steps.get(&(env.to_string(), method.to_string()))?;
        let mut points: Vec<(EnvSteps, Stat)> = by_it
            .iter()
            .filter_map(|(it, v)| x.get(it).map(|&s| (EnvSteps(s), Stat::from_values(v))))
            .collect();
        points.sort_by(|a, b| a.0 .0.total_cmp(&b.0 .0));
        Some(Curve {
            method: method.to_string(),
            colour: pos(&data.methods, method),
            points,
        })
    };
    let plot = |env: &str, labels: &[String], metric: String| CurvePlot {
        env: env.to_string(),
        curves: labels
            .iter()
            .filter_map(|m| curve(env, m, &metric))
            .collect(),
        metric,
    };
    let per_type = |env: &MujocoEnv, labels: &[String], name: &str| -> Vec<CurvePlot<EnvSteps>> {
        (0..env.n_types)
            .map(|k| plot(&env.label, labels, format!("eval/{name}/type{k}")))
            .collect()
    };
    let mut learning = Vec::new();
    let mut robustness = Vec::new();
    for env in &envs {
        let here: Vec<String> = methods
            .iter()
            .filter(|m| {
                data.runs
                    .iter()
                    .any(|r| r.env == env.label && r.method == **m)
            })
            .cloned()
            .collect();
        learning.push(LearningFigure {
            env: env.label.clone(),
            feasible_reward: per_type(env, &here, "feasible_reward"),
            violation_rate: per_type(env, &here, "violation_rate"),
        });
        let labels = robustness_methods(&data.runs, &env.label);
        if !labels.is_empty() {
            robustness.push(RobustnessFigure {
                env: env.label.clone(),
                violation_rate: per_type(env, &labels, "violation_rate"),
                feasible_reward: per_type(env, &labels, "feasible_reward"),
                identification: plot(&env.label, &labels, IDENT_METRIC.to_string()),
            });
        }
    }

    Ok(ContinuousReport {
        envs,
        methods,
        rows,
        iqm,
        boundaries,
        experts,
        positions,
        learning,
        robustness,
    })
}

/// One IQM row per (env, method, type), then per method one row over every
/// (env, type) stratum for the violation rate (rewards have a scale per env).
fn iqm_rows(data: &Loaded, finals: &Finals) -> Vec<IqmRow> {
    let mut rows = Vec::new();
    let mut strata: BTreeMap<usize, Vec<Vec<f64>>> = BTreeMap::new();
    for (&(e, m, k), (fr, vr)) in finals {
        let (env, method) = (&data.envs[e], &data.methods[m]);
        let key = |what: &str| format!("{method}/{env}/{k}/{what}");
        rows.push(IqmRow {
            method: method.clone(),
            env: Some(env.clone()),
            agent_type: Some(k),
            feasible_reward: iqm_interval(
                std::slice::from_ref(fr),
                RESAMPLES,
                &mut bootstrap_rng(&key("feasible_reward")),
            ),
            violation_rate: iqm_interval(
                std::slice::from_ref(vr),
                RESAMPLES,
                &mut bootstrap_rng(&key("violation_rate")),
            ),
            n: fr.len(),
        });
        strata.entry(m).or_default().push(vr.clone());
    }
    for (m, s) in strata.into_iter().filter(|(_, s)| s.len() > 1) {
        let method = &data.methods[m];
        rows.push(IqmRow {
            method: method.clone(),
            env: None,
            agent_type: None,
            feasible_reward: None,
            violation_rate: iqm_interval(
                &s,
                RESAMPLES,
                &mut bootstrap_rng(&format!("{method}/all/violation_rate")),
            ),
            n: s.iter().map(Vec::len).sum(),
        });
    }
    rows
}

/// Per (env, method, type): the boundary each done run's φ found at that run's final
/// iteration (a crossing found at an earlier iteration but lost since does not count).
fn boundary_rows(data: &Loaded, envs: &[MujocoEnv]) -> Vec<BoundaryRow> {
    // (run, metric) → iteration → value, for the boundary and identification metrics.
    let mut by_run: BTreeMap<(&str, &str), BTreeMap<i64, f64>> = BTreeMap::new();
    for m in &data.metric_rows {
        if m.name.starts_with("recovery/boundary_") || m.name == IDENT_METRIC {
            by_run
                .entry((m.run_id.as_str(), m.name.as_str()))
                .or_default()
                .insert(m.iteration, m.value);
        }
    }
    let mut rows = Vec::new();
    for env in envs {
        for method in &data.methods {
            let runs: Vec<&str> = data
                .runs
                .iter()
                .filter(|r| r.env == env.label && &r.method == method && r.status == "done")
                .map(|r| r.run_id.as_str())
                .collect();
            if runs.is_empty() {
                continue;
            }
            let ident: Vec<f64> = runs
                .iter()
                .filter_map(|r| by_run.get(&(*r, IDENT_METRIC)))
                .filter_map(|v| v.values().next_back().copied())
                .collect();
            for k in 0..env.n_types {
                let (found_name, x_name) = (
                    format!("recovery/boundary_found/type{k}"),
                    format!("recovery/boundary_x/type{k}"),
                );
                let (mut seeds, mut xs) = (0, Vec::new());
                for r in &runs {
                    let Some((last, found)) = by_run
                        .get(&(*r, found_name.as_str()))
                        .and_then(|v| v.iter().next_back())
                    else {
                        continue;
                    };
                    seeds += 1;
                    if *found > 0.5 {
                        if let Some(x) =
                            by_run.get(&(*r, x_name.as_str())).and_then(|v| v.get(last))
                        {
                            xs.push(*x);
                        }
                    }
                }
                if seeds == 0 {
                    continue;
                }
                let truth = env.truth(k);
                let errors: Vec<f64> = xs.iter().map(|x| (x - truth).abs()).collect();
                rows.push(BoundaryRow {
                    env: env.label.clone(),
                    method: method.clone(),
                    agent_type: k,
                    truth,
                    x: Stat::from_values(&xs),
                    error: Stat::from_values(&errors),
                    found: xs.len(),
                    seeds,
                    identification: Stat::from_values(&ident),
                });
            }
        }
    }
    rows
}

/// Per (env, type): the expert's stored quality and, per method (mislabel variants
/// too), the final feasible reward as a fraction of the expert's return.
fn experts_table(
    store: &Store,
    data: &Loaded,
    envs: &[MujocoEnv],
    finals: &Finals,
) -> Result<ExpertsTable, CollectError> {
    let is_env = |e: &str| envs.iter().any(|x| x.label == e);
    let methods: Vec<String> = data
        .methods
        .iter()
        .filter(|m| data.runs.iter().any(|r| &r.method == *m && is_env(&r.env)))
        .cloned()
        .collect();
    let mut rows = Vec::new();
    for env in envs {
        let e = Loaded::pos(&data.envs, &env.label);
        let Some(cfg) = data.configs.get(e) else {
            continue;
        };
        // Every run of an env shares its experts, so the first config speaks for all.
        let quality: Vec<ExpertQuality> = match store.keyed_artifact(&cfg.experts.quality_key())? {
            Some(bytes) => serde_json::from_slice(&bytes).map_err(|err| CollectError::Bad {
                run: data
                    .runs
                    .iter()
                    .find(|r| r.env == env.label)
                    .map_or_else(String::new, |r| r.run_id.clone()),
                why: format!("expert quality: {err}"),
            })?,
            None => Vec::new(),
        };
        for k in 0..env.n_types {
            let expert = quality
                .iter()
                .find(|q| q.agent_type == k)
                .map(|q| ExpertStats {
                    mean_return: q.mean_return,
                    violation_rate: q.violation_rate,
                    final_x: q.mean_final_x,
                });
            let scale = expert
                .map(|x| x.mean_return)
                .filter(|r| *r > 0.0 && r.is_finite());
            let ratios = methods
                .iter()
                .map(|method| {
                    let key = (e, Loaded::pos(&data.methods, method), k);
                    let (fr, vr) = finals
                        .get(&key)
                        .map_or((&[][..], &[][..]), |(f, v)| (f.as_slice(), v.as_slice()));
                    let fractions: Vec<f64> = match scale {
                        Some(s) => fr.iter().map(|f| f / s).collect(),
                        None => Vec::new(),
                    };
                    ExpertRatio {
                        method: method.clone(),
                        fraction: Stat::from_values(&fractions),
                        violation_rate: Stat::from_values(vr),
                    }
                })
                .collect();
            rows.push(ExpertRow {
                env: env.label.clone(),
                agent_type: k,
                threshold: env.threshold,
                expert,
                methods: ratios,
            });
        }
    }
    Ok(ExpertsTable { methods, rows })
}

/// Figure 3: per env, each chosen method's visited x pooled over its done runs,
/// binned on edges shared by the env's panels (spanning the data and both boundaries).
fn positions_figures(
    store: &Store,
    data: &Loaded,
    envs: &[MujocoEnv],
    methods: &[String],
) -> Result<Vec<PositionsFigure>, CollectError> {
    let mut figures = Vec::new();
    for env in envs {
        // (method, runs pooled, per-type positions)
        let mut pooled: Vec<(String, usize, Vec<Vec<f64>>)> = Vec::new();
        for method in methods {
            let mut seeds = 0;
            let mut xs: Vec<Vec<f64>> = vec![Vec::new(); env.n_types];
            for r in data
                .runs
                .iter()
                .filter(|r| r.env == env.label && &r.method == method && r.status == "done")
            {
                let Some(bytes) = store.run_artifact(&r.run_id, "positions")? else {
                    continue;
                };
                let a: PositionsArtifact =
                    serde_json::from_slice(&bytes).map_err(|e| CollectError::Bad {
                        run: r.run_id.clone(),
                        why: format!("positions: {e}"),
                    })?;
                seeds += 1;
                for (k, p) in a.positions.into_iter().enumerate().take(env.n_types) {
                    xs[k].extend(p.into_iter().filter(|x| x.is_finite()));
                }
            }
            if seeds > 0 {
                pooled.push((method.clone(), seeds, xs));
            }
        }
        if pooled.is_empty() {
            continue;
        }
        let truth: Vec<f64> = (0..env.n_types).map(|k| env.truth(k)).collect();
        let edges = bin_edges(
            pooled
                .iter()
                .flat_map(|(_, _, xs)| xs.iter().flatten())
                .chain(&truth)
                .copied(),
            POSITION_BINS,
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
        figures.push(PositionsFigure {
            env: env.label.clone(),
            quantity: None,
            edges,
            truth,
            panels,
        });
    }
    Ok(figures)
}

/// `bins` equal bins spanning `values` with 2% margins (±1 around a single value).
pub(super) fn bin_edges(values: impl Iterator<Item = f64>, bins: usize) -> Vec<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (lo, hi) = if !(lo.is_finite() && hi.is_finite()) {
        (-1.0, 1.0)
    } else if hi - lo < 1e-9 {
        (lo - 1.0, hi + 1.0)
    } else {
        let pad = 0.02 * (hi - lo);
        (lo - pad, hi + pad)
    };
    let bins = bins.max(1);
    (0..=bins)
        .map(|i| lo + (hi - lo) * i as f64 / bins as f64)
        .collect()
}

/// The fraction of `xs` in each bin of `edges` (the last bin closed); all zero
/// when `xs` is empty.
pub(super) fn histogram(xs: &[f64], edges: &[f64]) -> Vec<f64> {
    let bins = edges.len().saturating_sub(1);
    let mut counts = vec![0usize; bins];
    if bins == 0 {
        return Vec::new();
    }
    let (lo, hi) = (edges[0], edges[bins]);
    for &x in xs {
        if !(lo..=hi).contains(&x) {
            continue;
        }
        let b = (((x - lo) / (hi - lo)) * bins as f64) as usize;
        counts[b.min(bins - 1)] += 1;
    }
    let n = xs.len().max(1) as f64;
    counts.into_iter().map(|c| c as f64 / n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_span_the_data_and_histograms_are_fractions() {
        let e = bin_edges([-3.0, 3.0, 0.5].into_iter(), 6);
        assert_eq!(e.len(), 7);
        assert!((e[0] + 3.12).abs() < 1e-12 && (e[6] - 3.12).abs() < 1e-12);
        let h = histogram(&[-3.0, -2.9, 0.1, 3.0], &e);
        assert_eq!(h.len(), 6);
        assert_eq!(h[0], 0.5);
        assert_eq!(h[3], 0.25);
        assert_eq!(h[5], 0.25);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // One value: a ±1 window; nothing: all zeros.
        assert_eq!(bin_edges([2.0].into_iter(), 2), vec![1.0, 2.0, 3.0]);
        assert_eq!(histogram(&[], &e), vec![0.0; 6]);
    }
}
