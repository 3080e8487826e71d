//! What several subcommands share: loading a spec into its plan, and the runs
//! `--only` and `--partition` select.

use anyhow::Result;
use mmicrl_bench::plan::{self, filter::Filter, filter::Partition};
use mmicrl_bench::spec::Spec;
use std::path::Path;

/// Loads a spec and expands it into its plan.
pub fn load(spec: &Path) -> Result<(Spec, plan::Plan)> {
    let s = Spec::load(spec)?;
    let p = plan::expand(&s)?;
    Ok((s, p))
}

/// The `--only` filters, parsed.
pub fn filters(only: &[String]) -> Result<Vec<Filter>> {
    only.iter()
        .map(|f| Filter::parse(f).map_err(Into::into))
        .collect()
}

/// The runs `--only` and `--partition` select, in plan order.
pub fn selection(
    plan: &plan::Plan,
    only: &[String],
    partition: Option<&str>,
) -> Result<Vec<plan::PlannedRun>> {
    let fs = filters(only)?;
    let part = partition.map(Partition::parse).transpose()?;
    Ok(plan::filter::select(&plan.runs, &fs, part)
        .into_iter()
        .cloned()
        .collect())
}

/// `--jobs`, else one per core.
pub fn jobs_or_cores(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}
