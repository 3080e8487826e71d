//! `status DIR`: per array task (share), how many of its runs are done,
//! running, failed, interrupted or not started, each failed run's error,
//! and each running run's iteration and latest metrics (from the checkpoint
//! it wrote last). Shards are opened read-only (`Store::open_read_only`),
//! beside the tasks that write them.

use super::{Layout, SlurmError};
use crate::plan::{filter, PlannedRun};
use crate::store::{Progress, RunState, Store, StoreError};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One share's runs as its store has them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShardStatus {
    /// The array task (1-based).
    pub task: usize,
    /// Runs of the plan in this share.
    pub runs: usize,
    /// Runs done.
    pub done: usize,
    /// Runs marked running, with their last checkpoint's progress where one is kept.
    pub running: Vec<(PlannedRun, Option<Progress>)>,
    /// Runs that failed, with their error.
    pub failed: Vec<(PlannedRun, String)>,
    /// Runs interrupted.
    pub interrupted: usize,
    /// Queued, or not in the store yet.
    pub not_started: usize,
    /// Whether the shard's store exists.
    pub started: bool,
}

impl ShardStatus {
    /// Runs that a (re)submitted task would still run.
    pub fn has_work(&self) -> bool {
        self.done < self.runs
    }
}

/// The runs of share `task` (1-based) of `plan_runs` under the folder's options.
pub fn share_runs(
    plan_runs: &[PlannedRun],
    opts: &super::SlurmOptions,
    task: usize,
) -> Result<Vec<PlannedRun>, SlurmError> {
    let p = filter::Partition::parse(&opts.share(task))
        .map_err(|e| SlurmError::Option(e.to_string()))?;
    Ok(filter::select(plan_runs, &[], Some(p))
        .into_iter()
        .cloned()
        .collect())
}

fn count(
    task: usize,
    runs: Vec<PlannedRun>,
    states: &BTreeMap<String, RunState>,
    progress: &BTreeMap<String, Progress>,
) -> ShardStatus {
    let mut s = ShardStatus {
        task,
        runs: runs.len(),
        ..Default::default()
    };
    for r in runs {
        match states.get(&r.id).map(|s| s.status.as_str()) {
            Some("done") => s.done += 1,
            Some("running") => {
                let p = progress.get(&r.id).cloned();
                s.running.push((r, p));
            }
            Some("failed") => {
                let e = states[&r.id].error.clone().unwrap_or_default();
                s.failed.push((r, e));
            }
            Some("interrupted") => s.interrupted += 1,
            _ => s.not_started += 1,
        }
    }
    s
}

/// Every share's status, in task order.
pub fn shards(layout: &Layout, plan_runs: &[PlannedRun]) -> Result<Vec<ShardStatus>, SlurmError> {
    let m = layout.read_manifest()?;
    (1..=m.options.tasks)
        .map(|k| shard(layout, plan_runs, &m.options, k))
        .collect()
}

/// The status of share `k` (1-based), read from its store.
pub fn shard(
    layout: &Layout,
    plan_runs: &[PlannedRun],
    opts: &super::SlurmOptions,
    k: usize,
) -> Result<ShardStatus, SlurmError> {
    let runs = share_runs(plan_runs, opts, k)?;
    let path = layout.shard(k);
    let (states, progress) = if path.is_file() {
        let store = Store::open_read_only(&path).map_err(store_err)?;
        (
            store.run_states().map_err(store_err)?,
            store.progress().map_err(store_err)?,
        )
    } else {
        Default::default()
    };
    let mut s = count(k, runs, &states, &progress);
    s.started = path.is_file();
    Ok(s)
}

fn store_err(e: StoreError) -> SlurmError {
    SlurmError::Option(e.to_string())
}

/// The text `status` prints.
pub fn render(shards: &[ShardStatus], merged: Option<(usize, usize)>) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{:>5}  {:>5}  {:>5}  {:>7}  {:>6}  {:>11}  {:>11}",
        "task", "runs", "done", "running", "failed", "interrupted", "not started"
    );
    for s in shards {
        let _ = writeln!(
            t,
            "{:>5}  {:>5}  {:>5}  {:>7}  {:>6}  {:>11}  {:>11}{}",
            s.task,
            s.runs,
            s.done,
            s.running.len(),
            s.failed.len(),
            s.interrupted,
            s.not_started,
            if s.started { "" } else { "  (no store yet)" }
        );
    }
    for s in shards {
        for (r, p) in &s.running {
            let _ = write!(
                t,
                "task {} running {} {} {} seed {}",
                s.task, r.id, r.env, r.method, r.seed
            );
            match p {
                Some(p) => {
                    let _ = write!(
                        t,
                        ": after iteration {}/{}",
                        p.iteration, r.config.method.params.iterations
                    );
                    for (name, v) in p.metrics.iter().filter(|(n, _)| n.starts_with("eval/")) {
                        let _ = write!(t, " {name}={v:.3}");
                    }
                }
                None => t.push_str(": no checkpoint yet"),
            }
            t.push('\n');
        }
        for (r, e) in &s.failed {
            let _ = writeln!(
                t,
                "task {} failed {} {} {} seed {}: {e}",
                s.task, r.id, r.env, r.method, r.seed
            );
        }
    }
    let total: usize = shards.iter().map(|s| s.runs).sum();
    let done: usize = shards.iter().map(|s| s.done).sum();
    let with_work: Vec<String> = shards
        .iter()
        .filter(|s| s.has_work())
        .map(|s| s.task.to_string())
        .collect();
    let _ = writeln!(
        t,
        "{done} of {total} runs done in the shards; tasks with work left: {}",
        if with_work.is_empty() {
            "none".to_string()
        } else {
            with_work.join(",")
        }
    );
    if let Some((have, of)) = merged {
        let _ = writeln!(t, "merged.db: {have} of {of} runs done");
    }
    t
}
