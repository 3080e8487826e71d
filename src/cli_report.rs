//! The `report` command: tables and figures of an experiment from the store.

use crate::cli_args::ReportArgs;
use crate::cli_common::load;
use anyhow::{bail, Result};
use mmicrl_bench::report;
use mmicrl_bench::store::Store;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Renders a spec's experiment into its folder and prints its tables.
pub fn report(db: &Path, a: ReportArgs) -> Result<i32> {
    let (_, plan) = load(&a.spec)?;
    if !db.exists() {
        bail!(
            "no store at {} (run `mmicrl-bench run {}` first)",
            db.display(),
            a.spec.display()
        );
    }
    let store = Store::open_read_only(db)?;
    let opts = report::ReportOptions {
        positions_methods: a.positions_methods,
    };
    let r = report::collect_report(&store, &plan.experiment, &opts)?;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("results").join(&plan.experiment));
    let files = report::render_report(&r, &dir)?;
    // The tables written: the Gridworld one, paper Table 2, or both.
    if !r.base.table.is_empty() || r.continuous.is_empty() {
        outln!("{}", report::table::markdown(&r.base.table));
    }
    if !r.continuous.is_empty() {
        outln!("{}", report::table2::markdown(&r.continuous));
    }
    outln!("wrote {} files to {}", files.len(), dir.display());
    Ok(0)
}
