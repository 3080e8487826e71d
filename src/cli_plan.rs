//! The `plan` command: the selected runs with their status in the store, as a
//! table or JSON, or their estimated cost.

use crate::cli_args::PlanArgs;
use crate::cli_common::{load, selection};
use crate::cli_slurm;
use anyhow::Result;
use mmicrl_bench::exec;
use mmicrl_bench::plan;
use mmicrl_bench::store::{Provenance, Store};
use std::io::Write as _;
use std::path::Path;

/// A selected run and its status.
type Row<'a> = (&'a plan::PlannedRun, exec::Status);

/// A run's kept checkpoint: the iteration after which it was written, and
/// whether this binary resumes from it.
type Note = Option<(i64, bool)>;

/// Prints the plan of a spec (or its cost estimate with `--estimate`).
pub fn plan(db: &Path, a: PlanArgs) -> Result<i32> {
    let (_, plan) = load(&a.spec)?;
    let selected = selection(&plan, &a.only, a.partition.as_deref())?;
    if a.estimate {
        cli_slurm::print_estimate(&selected, &cli_slurm::rates(a.rates.as_deref())?, db)?;
        return Ok(0);
    }
    let (states, training) = if db.exists() {
        let s = Store::open_read_only(db)?;
        (s.run_states()?, s.expert_training_rounds()?)
    } else {
        Default::default()
    };
    let commit = Provenance::current().git_commit;
    let rows: Vec<_> = selected
        .iter()
        .map(|r| (r, exec::status_of(states.get(&r.id), &commit)))
        .collect();
    // Hashing this binary costs a read of it: only when a checkpoint is kept.
    let binary = if states.values().any(|s| s.checkpoint.is_some()) {
        exec::binary_identity()
    } else {
        String::new()
    };
    let note = |r: &plan::PlannedRun| exec::checkpoint_note(states.get(&r.id), &binary);
    if a.json {
        print_json(&plan, &rows, &note)?;
    } else {
        print_table(&rows, &note)?;
        print_training(&selected, &training)?;
    }
    Ok(0)
}

/// The selected runs' expert training in progress: per dataset and agent
/// type, the round its latest checkpoint was written after.
fn print_training(
    selected: &[plan::PlannedRun],
    training: &[(String, usize, usize)],
) -> Result<()> {
    let mut shown = std::collections::BTreeSet::new();
    for r in selected {
        let key = r.config.experts.key();
        if !shown.insert(key.clone()) {
            continue;
        }
        for (_, k, round) in training.iter().filter(|t| t.0 == key) {
            outln!(
                "experts of {} type {k}: training checkpointed after round {round} (the next `experts` or `run` continues it)",
                r.env
            );
        }
    }
    Ok(())
}

/// The plan as one JSON object: the experiment and its runs.
fn print_json(
    plan: &plan::Plan,
    rows: &[Row],
    note: &dyn Fn(&plan::PlannedRun) -> Note,
) -> Result<()> {
    let runs: Vec<_> = rows
        .iter()
        .map(|(r, s)| {
            let checkpoint = note(r).map(
                |(iteration, resumes)| serde_json::json!({"iteration": iteration, "resumes": resumes}),
            );
            serde_json::json!({"id": r.id, "env": r.env, "method": r.method, "seed": r.seed, "status": s.as_str(), "checkpoint": checkpoint, "config": r.config})
        })
        .collect();
    outln!(
        "{}",
        serde_json::to_string_pretty(
            &serde_json::json!({"experiment": plan.experiment, "spec_hash": plan.spec_hash, "runs": runs})
        )?
    );
    Ok(())
}

/// The plan as a table, one line per run, then the counts by status.
fn print_table(rows: &[Row], note: &dyn Fn(&plan::PlannedRun) -> Note) -> Result<()> {
    // Columns as wide as their longest entry, so long labels stay aligned.
    let env_w = rows
        .iter()
        .map(|(r, _)| r.env.len())
        .max()
        .unwrap_or(0)
        .max(24);
    let method_w = rows
        .iter()
        .map(|(r, _)| r.method.len())
        .max()
        .unwrap_or(0)
        .max(16);
    outln!(
        "{:<16}  {:<env_w$}  {:<method_w$}  {:>6}  status",
        "run id",
        "environment",
        "method",
        "seed"
    );
    for (r, s) in rows {
        let ck = match note(r) {
            Some((i, true)) => format!(" (checkpoint after iteration {i}: resumes)"),
            Some((i, false)) => {
                format!(" (checkpoint after iteration {i}, by another build: starts again)")
            }
            None => String::new(),
        };
        outln!(
            "{:<16}  {:<env_w$}  {:<method_w$}  {:>6}  {}{ck}",
            r.id,
            r.env,
            r.method,
            r.seed,
            s.as_str()
        );
    }
    let count = |st: exec::Status| rows.iter().filter(|(_, s)| *s == st).count();
    outln!(
        "{} runs: {} done, {} stale, {} to run",
        rows.len(),
        count(exec::Status::Done),
        count(exec::Status::Stale),
        rows.len() - count(exec::Status::Done) - count(exec::Status::Stale)
    );
    Ok(())
}
