//! The `run` and `merge` commands: running a plan's runs into the store, and
//! copying finished runs from other stores.

use crate::cli_args::{MergeArgs, RunArgs};
use crate::cli_common::{filters, jobs_or_cores, load, selection};
use anyhow::{bail, Context, Result};
use mmicrl_bench::exec::{self, ExecOptions};
use mmicrl_bench::store::Store;
use std::io::{IsTerminal, Write as _};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Runs every selected run of the plan that is not done yet; 1 when a run
/// failed, the stop signal's code when interrupted.
pub fn run(db: &Path, a: RunArgs) -> Result<i32> {
    let (s, plan) = load(&a.spec)?;
    let selected = selection(&plan, &a.only, a.partition.as_deref())?;
    let store = Store::open(db)?;
    store.register(&plan, &a.spec, &s.text)?;
    let cancel = Arc::new(AtomicBool::new(false));
    exec::signals::install(cancel.clone()).context("installing the stop-signal handlers")?;
    let opts = ExecOptions {
        jobs: jobs_or_cores(a.jobs),
        rerun_stale: a.rerun_stale,
        filters: Vec::new(),
        progress: std::io::stderr().is_terminal(),
    };
    let sum = exec::execute(&store, &selected, &opts, cancel.clone())?;
    let ran = sum.done + sum.failed.len() + sum.interrupted;
    if ran == 0 {
        outln!("{}: all {} selected runs are done; nothing to do ({} stale kept; --rerun-stale reruns them)", plan.experiment, sum.selected, sum.stale_kept);
        if sum.stale_kept == 0 {
            outln!("(store: {})", db.display());
        }
        return Ok(0);
    }
    outln!(
        "{}: {} runs selected: {} done now, {} already done, {} failed, {} interrupted, {} stale kept; {} expert dataset(s) generated; {:.1} s",
        plan.experiment, sum.selected, sum.done, sum.already_done, sum.failed.len(), sum.interrupted, sum.stale_kept, sum.experts_generated, sum.wall_seconds
    );
    if sum.resumed > 0 {
        outln!("  {} run(s) continued from their checkpoint", sum.resumed);
    }
    for (id, e) in &sum.failed {
        outln!("  failed {id}: {e}");
    }
    if cancel.load(Ordering::SeqCst) || sum.interrupted > 0 {
        outln!("interrupted: run the same command again to finish the remaining runs");
        return Ok(exec::signals::stop_exit_code());
    }
    Ok(if sum.failed.is_empty() { 0 } else { 1 })
}

/// Copies the finished runs of other stores into this one, comparing the runs
/// done in both.
pub fn merge(db: &Path, a: MergeArgs) -> Result<i32> {
    let fs = filters(&a.only)?;
    for src in &a.sources {
        // Opening creates a store; a mistyped path should not.
        if !src.is_file() {
            bail!("merge {}: no such store", src.display());
        }
    }
    let store = Store::open(db)?;
    // Merging writes runs: the same lock as `run`, so that a sweep
    // running into this store cannot redo and overwrite merged runs.
    let _lock = store.lock_for_runs()?;
    let mut differing = 0;
    for src in &a.sources {
        let other = Store::open_source(src)?;
        let sum = store.merge_from(&other, &|r| {
            fs.is_empty()
                || fs
                    .iter()
                    .any(|f| f.matches_fields(&r.run_id, &r.env, &r.method, r.seed))
        })?;
        outln!(
            "{}: {} runs selected: {} copied, {} already here with identical numbers, {} here with different numbers (kept), {} not done there; {} expert quality row(s) copied",
            src.display(),
            sum.selected,
            sum.copied,
            sum.identical,
            sum.differing.len(),
            sum.not_done,
            sum.expert_quality
        );
        for id in &sum.differing {
            outln!("  differs: {id} (this store's numbers kept)");
        }
        differing += sum.differing.len();
    }
    store.close()?;
    if differing > 0 {
        outln!("{differing} run(s) differ between the stores: expected when a run was redone under other code, a determinism failure if under the same commit");
    }
    Ok(0)
}
