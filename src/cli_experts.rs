//! The `experts` command: build or load a spec's expert datasets and print
//! what each holds.

use crate::cli_args::ExpertsArgs;
use crate::cli_common::{jobs_or_cores, load};
use anyhow::{Context, Result};
use mmicrl_bench::exec;
use mmicrl_bench::experts::{ExpertConfig, ExpertData};
use mmicrl_bench::store::Store;
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write as _};
use std::path::Path;
use std::sync::Arc;

/// Builds (or loads) the expert datasets of a spec and prints their quality;
/// 1 when a dataset failed, 2 when an imported file does not fit.
pub fn experts(db: &Path, a: ExpertsArgs) -> Result<i32> {
    let (_, plan) = load(&a.spec)?;
    let store = Store::open(db)?;
    let mut needed = BTreeMap::new();
    for r in &plan.runs {
        needed
            .entry(r.config.experts.key())
            .or_insert_with(|| r.config.experts.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs_or_cores(a.jobs).max(1))
        .build()?;
    let t = std::time::Instant::now();
    if let Some(from) = &a.from {
        // Opening creates a store; a mistyped path should not.
        if !from.is_file() {
            anyhow::bail!("--from {}: no such store", from.display());
        }
        let other = Store::open_source(from)?;
        let n = exec::copy_experts(&other, &store, &needed)?;
        outln!("copied {n} dataset(s) from {}", from.display());
    }
    let made = exec::ensure_experts(&store, &needed, &pool, std::io::stderr().is_terminal())?;
    outln!(
        "{:<24} {:>5} {:>14} {:>11} {:>8} {:>9}  dataset",
        "environment",
        "type",
        "mean return",
        "violations",
        "ν",
        "final x"
    );
    for (key, cfg) in &needed {
        let Some(d) = made.datasets.get(key) else {
            let why = made
                .errors
                .get(key)
                .map(String::as_str)
                .unwrap_or("not made");
            outln!("{:<24}  FAILED: {why}", cfg.env().label());
            continue;
        };
        print_dataset(key, cfg, d, a.export.as_deref())?;
    }
    let continued = match made.continued {
        0 => String::new(),
        n => format!(" ({n} agent type(s) continued from their training checkpoint)"),
    };
    outln!(
        "{} dataset(s): {} generated now{continued}, {} failed; {:.1} s",
        needed.len(),
        made.generated,
        made.errors.len(),
        t.elapsed().as_secs_f64()
    );
    // An imported file that does not fit its environment is bad input.
    let bad_input = made
        .errors
        .keys()
        .any(|k| matches!(needed.get(k), Some(ExpertConfig::Imported(_))));
    Ok(match (made.errors.is_empty(), bad_input) {
        (true, _) => 0,
        (false, true) => 2,
        (false, false) => 1,
    })
}

/// One dataset's lines, and with `--export` its demonstrations written as `.npz`.
fn print_dataset(
    key: &str,
    cfg: &ExpertConfig,
    d: &Arc<ExpertData>,
    export: Option<&Path>,
) -> Result<()> {
    for line in dataset_lines(key, cfg, d.as_ref()) {
        outln!("{line}");
    }
    if let (Some(dir), ExpertData::Demos { set, .. }) = (export, d.as_ref()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(format!("{}.npz", cfg.env().label()));
        std::fs::write(&path, set.to_bytes()?)
            .with_context(|| format!("writing {}", path.display()))?;
        outln!("  wrote {}", path.display());
    }
    Ok(())
}

/// The `experts` command's lines for one dataset: one per agent type, with
/// an imported file's own returns, violations and final x (ν is a trained
/// expert's only) and its trajectory counts.
pub fn dataset_lines(
    key: &str,
    cfg: &mmicrl_bench::experts::ExpertConfig,
    d: &mmicrl_bench::experts::ExpertData,
) -> Vec<String> {
    use mmicrl_bench::experts::{ExpertConfig, ExpertData};
    let env = cfg.env();
    let imported = matches!(cfg, ExpertConfig::Imported(_));
    let set = match d {
        ExpertData::Demos { set, .. } => Some(set),
        ExpertData::Grid(_) => None,
    };
    let count = |k: Option<usize>| {
        set.map_or(0, |s| match (k, &s.labels) {
            (Some(k), Some(l)) => l.iter().filter(|&&x| x == k).count(),
            _ => s.len(),
        })
    };
    if d.quality().is_empty() {
        let ret = set.map_or(0.0, |s| {
            s.trajectories.iter().map(|t| t.total_reward()).sum::<f64>() / s.len().max(1) as f64
        });
        return vec![format!(
            "{:<24} {:>5} {:>14.2} {:>11} {:>8} {:>9}  {key} (imported, {} trajectories, no agent_type labels)",
            env.label(),
            "-",
            ret,
            "-",
            "-",
            "-",
            count(None)
        )];
    }
    d.quality()
        .iter()
        .map(|q| {
            let x = q
                .mean_final_x
                .map(|x| format!("{x:.2}"))
                .unwrap_or_else(|| "-".into());
            let (nu, note) = if imported {
                (
                    "-".to_string(),
                    format!(" (imported, {} trajectories)", count(Some(q.agent_type))),
                )
            } else {
                (format!("{:.3}", q.nu), String::new())
            };
            format!(
                "{:<24} {:>5} {:>14.2} {:>10.0}% {:>8} {:>9}  {key}{note}",
                env.label(),
                q.agent_type,
                q.mean_return,
                100.0 * q.violation_rate,
                nu,
                x
            )
        })
        .collect()
}
