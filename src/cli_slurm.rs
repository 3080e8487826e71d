//! The `slurm`, `status` and `plan --estimate` commands (see `mmicrl_bench::slurm`).

use anyhow::{bail, Context, Result};
use mmicrl_bench::exec;
use mmicrl_bench::plan::{self, estimate};
use mmicrl_bench::slurm::{self, status, submit, Layout, SlurmOptions};
use mmicrl_bench::store::Store;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::cli_args::SlurmCmdArgs;
use std::io::Write as _;
/// `println!` that hands a failed write (a closed pipe) back as an error.
macro_rules! outln {
    ($($t:tt)*) => {
        writeln!(std::io::stdout(), $($t)*)?
    };
}

/// `print!` that hands a failed write back as an error.
macro_rules! out {
    ($($t:tt)*) => {
        write!(std::io::stdout(), $($t)*)?
    };
}

/// The `slurm` command: writes (and with `--submit` submits) a submission
/// folder, or with `--resubmit` submits again what is left of one.
pub fn slurm(a: SlurmCmdArgs) -> Result<i32> {
    if let Some(dir) = a.resubmit {
        return resubmit(&dir);
    }
    let (Some(spec), Some(out)) = (a.spec, a.out) else {
        bail!("slurm needs SPEC and --out DIR (or --resubmit DIR)");
    };
    let options = mmicrl_bench::slurm::SlurmOptions {
        tasks: a.tasks.unwrap_or(1),
        balance: a.balance,
        cpus_per_task: a.cpus_per_task,
        partition_name: a.partition_name,
        time: a.time,
        mem: a.mem,
        account: a.account,
        qos: a.qos,
        array_limit: a.array_limit,
        sbatch_args: a.sbatch_args,
    };
    let args = SlurmArgs {
        tasks: a.tasks,
        task_hours: a.task_hours,
        options,
        rates: a.rates,
    };
    write_folder(&spec, &out, args, a.submit)
}

/// The rates of `--rates FILE`, or the built-in ones.
pub fn rates(path: Option<&Path>) -> Result<estimate::Rates> {
    let Some(p) = path else {
        return Ok(estimate::Rates::builtin());
    };
    let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    Ok(estimate::Rates::parse(&p.display().to_string(), &text)?)
}

/// Each run's estimated core-seconds (a task the rates miss: an error naming it).
pub fn estimates(runs: &[plan::PlannedRun], rates: &estimate::Rates) -> Result<Vec<f64>> {
    runs.iter()
        .map(|r| {
            estimate::core_seconds(&r.config, rates).with_context(|| {
                format!(
                    "the rates ({}) have no entry for `{}`: measure it with `bench --only nn,physics,ppo,runs --ppo-tasks {} --save-rates FILE` and pass --rates FILE",
                    rates.source, r.env, r.env
                )
            })
        })
        .collect()
}

/// `plan --estimate`: core-hours per environment and method, and the total;
/// with a store (`--db`) that holds finished runs, the estimate against
/// their measured wall time (each run is one thread).
pub fn print_estimate(runs: &[plan::PlannedRun], rates: &estimate::Rates, db: &Path) -> Result<()> {
    let est = estimates(runs, rates)?;
    let mut by: BTreeMap<(&str, &str), (usize, f64, u64)> = BTreeMap::new();
    for (r, s) in runs.iter().zip(&est) {
        let e = by.entry((&r.env, &r.method)).or_default();
        let st = estimate::steps(&r.config);
        e.0 += 1;
        e.1 += s;
        e.2 += st.train + st.rollout;
    }
    outln!(
        "{:<28} {:<18} {:>5} {:>14} {:>11} {:>12}",
        "environment",
        "method",
        "runs",
        "env steps",
        "core-hours",
        "core-s/run"
    );
    for ((env, method), (n, secs, steps)) in &by {
        outln!(
            "{env:<28} {method:<18} {n:>5} {steps:>14} {:>11.2} {:>12.1}",
            secs / 3600.0,
            secs / *n as f64
        );
    }
    let total: f64 = est.iter().sum();
    let longest = est.iter().cloned().fold(0.0, f64::max);
    outln!(
        "{} runs: {:.1} core-hours estimated (longest run {:.2} h); rates: {}",
        runs.len(),
        total / 3600.0,
        longest / 3600.0,
        rates.source
    );
    if db.is_file() {
        let states = Store::open_read_only(db)?.run_states()?;
        let mut ratios: Vec<(f64, &plan::PlannedRun)> = runs
            .iter()
            .zip(&est)
            .filter_map(|(r, e)| {
                let s = states.get(&r.id)?;
                let wall = s.wall_seconds.filter(|w| s.status == "done" && *w > 0.0)?;
                Some((e / wall, r))
            })
            .collect();
        if !ratios.is_empty() {
            ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
            let n = ratios.len();
            let median = if n % 2 == 1 {
                ratios[n / 2].0
            } else {
                (ratios[n / 2 - 1].0 + ratios[n / 2].0) / 2.0
            };
            let worst = ratios
                .iter()
                .max_by(|a, b| a.0.ln().abs().total_cmp(&b.0.ln().abs()))
                .expect("not empty");
            outln!(
                "estimate / measured wall time over the {n} runs done in {}: median {median:.2}, range {:.2}..{:.2}, worst {:.2} ({} {} seed {})",
                db.display(),
                ratios[0].0,
                ratios[n - 1].0,
                worst.0,
                worst.1.env,
                worst.1.method,
                worst.1.seed
            );
        }
    }
    Ok(())
}

/// The options of `slurm` that shape the folder.
pub struct SlurmArgs {
    pub tasks: Option<usize>,
    pub task_hours: f64,
    pub options: SlurmOptions,
    pub rates: Option<PathBuf>,
}

/// `slurm SPEC --out DIR [--submit]`.
pub fn write_folder(spec: &Path, out: &Path, a: SlurmArgs, do_submit: bool) -> Result<i32> {
    let s = mmicrl_bench::spec::Spec::load(spec)?;
    let p = plan::expand(&s)?;
    let rates = rates(a.rates.as_deref())?;
    let est = estimates(&p.runs, &rates)?;
    let total: f64 = est.iter().sum();
    let mut o = a.options;
    if !(a.task_hours.is_finite() && a.task_hours > 0.0) {
        bail!("--task-hours must be a positive number of hours");
    }
    o.tasks = match a.tasks {
        Some(n) => n,
        None => {
            let per_task = o.cpus_per_task.max(1) as f64 * a.task_hours * 3600.0;
            ((total / per_task).ceil() as usize).max(1)
        }
    }
    .min(p.runs.len().max(1));
    let layout = Layout::new(out)?;
    let mut m = slurm::prepare(&layout, &s.text, &p.experiment, &p.spec_hash, &o)?;
    let mut worst: f64 = 0.0;
    for k in 1..=o.tasks {
        let ids: std::collections::BTreeSet<String> = status::share_runs(&p.runs, &o, k)?
            .into_iter()
            .map(|r| r.id)
            .collect();
        let secs: f64 = p
            .runs
            .iter()
            .zip(&est)
            .filter(|(r, _)| ids.contains(&r.id))
            .map(|(_, s)| s)
            .sum();
        worst = worst.max(secs);
    }
    outln!(
        "{}: {} runs, {:.1} core-hours estimated; {} array tasks of {} CPUs ({}:K/{}), the fullest {:.1} core-hours (≈ {:.1} h of wall time if its runs keep every CPU busy)",
        p.experiment,
        p.runs.len(),
        total / 3600.0,
        o.tasks,
        o.cpus_per_task,
        o.balance,
        o.tasks,
        worst / 3600.0,
        worst / 3600.0 / o.cpus_per_task as f64
    );
    outln!("wrote {}", layout.dir.display());
    for st in slurm::script::STAGES {
        outln!("  {}", layout.script(st).display());
    }
    if do_submit {
        let tasks: Vec<usize> = (1..=o.tasks).collect();
        let sub = submit::submit(&layout, &mut m, &tasks, true, &[])?;
        outln!(
            "submitted: experts {}, runs {} (array 1-{}), merge {}",
            sub.experts.as_deref().unwrap_or("-"),
            sub.runs.as_deref().unwrap_or("-"),
            o.tasks,
            sub.merge
        );
    } else {
        outln!(
            "submit with: mmicrl-bench slurm --resubmit {} (or bash {}/submit.sh)",
            layout.dir.display(),
            layout.dir.display()
        );
    }
    Ok(0)
}

fn folder_plan(layout: &Layout) -> Result<plan::Plan> {
    let s = mmicrl_bench::spec::Spec::load(&layout.spec())?;
    Ok(plan::expand(&s)?)
}

/// `status DIR`.
pub fn print_status(dir: &Path) -> Result<i32> {
    let layout = Layout::new(dir)?;
    layout.read_manifest()?;
    let p = folder_plan(&layout)?;
    let shards = status::shards(&layout, &p.runs)?;
    let merged = if layout.merged().is_file() {
        let st = Store::open_read_only(&layout.merged())?.run_states()?;
        let missing: Vec<&plan::PlannedRun> = p
            .runs
            .iter()
            .filter(|r| st.get(&r.id).is_none_or(|s| s.status != "done"))
            .collect();
        Some((p.runs.len() - missing.len(), p.runs.len(), missing))
    } else {
        None
    };
    out!(
        "{}",
        status::render(&shards, merged.as_ref().map(|(a, b, _)| (*a, *b)))
    );
    if let Some((_, _, missing)) = &merged {
        for r in missing.iter().take(50) {
            outln!(
                "  missing from merged.db: {} {} {} seed {}",
                r.id,
                r.env,
                r.method,
                r.seed
            );
        }
        if missing.len() > 50 {
            outln!("  ... and {} more", missing.len() - 50);
        }
    }
    Ok(0)
}

/// `slurm --resubmit DIR`: the array tasks with work that Slurm no longer
/// holds, again (with the experts stage first if `experts.db` lacks a
/// dataset), and a merge job after them.
pub fn resubmit(dir: &Path) -> Result<i32> {
    let layout = Layout::new(dir)?;
    let mut m = layout.read_manifest()?;
    let p = folder_plan(&layout)?;
    if p.spec_hash != m.spec_hash {
        bail!(
            "{}: the spec changed since the folder was written; write a new folder",
            layout.spec().display()
        );
    }
    // Only the shards of tasks Slurm no longer holds are read: nothing writes them.
    let live = submit::live_tasks(&m)?;
    let mut tasks = Vec::new();
    for k in (1..=m.options.tasks).filter(|k| !live.contains_key(k)) {
        if status::shard(&layout, &p.runs, &m.options, k)?.has_work() {
            tasks.push(k);
        }
    }
    if !live.is_empty() {
        let l: Vec<String> = live.keys().map(usize::to_string).collect();
        outln!(
            "still queued or running in Slurm (left alone): tasks {}",
            l.join(",")
        );
    }
    if tasks.is_empty() && live.is_empty() && merged_complete(&layout, &p)? {
        outln!("every run is done and in merged.db: nothing to submit");
        return Ok(0);
    }
    let experts = !tasks.is_empty() && !experts_complete(&layout, &p)?;
    let after: Vec<String> = live.values().cloned().collect();
    let sub = submit::submit(&layout, &mut m, &tasks, experts, &after)?;
    let l: Vec<String> = tasks.iter().map(usize::to_string).collect();
    outln!(
        "resubmitted tasks {}: runs {}, merge {} (after them{}){}",
        if l.is_empty() {
            "none".to_string()
        } else {
            l.join(",")
        },
        sub.runs.as_deref().unwrap_or("-"),
        sub.merge,
        if after.is_empty() {
            String::new()
        } else {
            format!(" and {}", after.join(", "))
        },
        sub.experts
            .map(|e| format!(", experts {e} first"))
            .unwrap_or_default()
    );
    Ok(0)
}

/// Whether `merged.db` holds every run of the plan, done.
fn merged_complete(layout: &Layout, p: &plan::Plan) -> Result<bool> {
    if !layout.merged().is_file() {
        return Ok(false);
    }
    let st = Store::open_read_only(&layout.merged())?.run_states()?;
    Ok(p.runs
        .iter()
        .all(|r| st.get(&r.id).is_some_and(|s| s.status == "done")))
}

/// Whether `experts.db` holds every dataset of the plan.
fn experts_complete(layout: &Layout, p: &plan::Plan) -> Result<bool> {
    if !layout.experts().is_file() {
        return Ok(false);
    }
    let store = Store::open_read_only(&layout.experts())?;
    let needed: BTreeMap<String, _> = p
        .runs
        .iter()
        .map(|r| (r.config.experts.key(), &r.config.experts))
        .collect();
    for cfg in needed.values() {
        if exec::stored_experts(&store, cfg)?.is_none() {
            return Ok(false);
        }
    }
    Ok(true)
}
