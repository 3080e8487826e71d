//! The `mmicrl-bench` command line: parse arguments, call the library, print,
//! set the exit code. The work lives in the library's modules.

mod cli_experts;
mod cli_slurm;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use mmicrl_bench::bench;
use mmicrl_bench::envs::driving::generate;
use mmicrl_bench::exec::{self, ExecOptions};
use mmicrl_bench::plan::{self, filter::Filter, filter::Partition};
use mmicrl_bench::report;
use mmicrl_bench::spec::Spec;
use mmicrl_bench::store::{Provenance, Store};
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "mmicrl-bench",
    version,
    about = "Reproduce MMICRL (NeurIPS 2023) and its baselines from a declarative spec"
)]
struct Cli {
    /// The store (SQLite file).
    #[arg(long, global = true, default_value = "results/mmicrl.db")]
    db: PathBuf,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Print the plan: one line per run (id, environment, method, seed, status).
    Plan {
        spec: PathBuf,
        /// Machine-readable JSON (one object with the experiment and its runs).
        #[arg(long)]
        json: bool,
        /// Only runs matching FILTER: comma-separated key=pattern (keys env, method, seed, id; `*` globs). Repeat to OR.
        #[arg(long = "only", value_name = "FILTER")]
        only: Vec<String>,
        /// Only one share of the selected runs: count:M/N (every N-th, in plan order), hash:M/N (by run id), as cargo-nextest's --partition, or cost:M/N (balanced by the cost estimate).
        #[arg(long, value_name = "KIND:M/N")]
        partition: Option<String>,
        /// Print the estimated core-hours (per environment and method, and in all) instead of the runs.
        #[arg(long)]
        estimate: bool,
        /// The cost model's rates (as `bench --save-rates` writes them) instead of the built-in ones.
        #[arg(long, value_name = "FILE")]
        rates: Option<PathBuf>,
    },
    /// Run every run of the plan that is not done yet.
    Run {
        spec: PathBuf,
        /// Parallel runs, 1 to 1024 (default: the number of cores).
        #[arg(long, short, value_parser = parse_jobs)]
        jobs: Option<usize>,
        #[arg(long = "only", value_name = "FILTER")]
        only: Vec<String>,
        /// Only one share of the selected runs: count:M/N (every N-th, in plan order), hash:M/N (by run id), as cargo-nextest's --partition, or cost:M/N (balanced by the cost estimate).
        #[arg(long, value_name = "KIND:M/N")]
        partition: Option<String>,
        /// Rerun runs that were finished under another code version.
        #[arg(long)]
        rerun_stale: bool,
    },
    /// Copy the finished runs of other stores into this one (--db), with their metrics, evaluations and artifacts; runs done in both are compared.
    Merge {
        /// Stores to merge from, in order.
        #[arg(required = true, value_name = "STORE")]
        sources: Vec<PathBuf>,
        /// Only runs matching FILTER (as `run --only`).
        #[arg(long = "only", value_name = "FILTER")]
        only: Vec<String>,
    },
    /// Build (or load) just the expert datasets of a spec and print their quality.
    Experts {
        spec: PathBuf,
        /// Datasets made in parallel, 1 to 1024 (default: the number of cores).
        #[arg(long, short, value_parser = parse_jobs)]
        jobs: Option<usize>,
        /// Also write each demonstration set as a D4RL-style .npz into this folder.
        #[arg(long)]
        export: Option<PathBuf>,
        /// First copy from this other store the datasets it holds and this one lacks.
        #[arg(long, value_name = "STORE")]
        from: Option<PathBuf>,
    },
    /// Micro-benchmarks of the networks (φ, classifier, CFDE) and one timed run per method.
    Bench {
        /// Iterations per micro-benchmark.
        #[arg(long, default_value_t = 300)]
        iters: usize,
        /// Only the network micro-benchmarks (same as `--only nn`).
        #[arg(long)]
        micro_only: bool,
        /// Sections to run, comma-separated: nn, physics, ppo, runs (default: all).
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// Seconds of stepping per physics figure.
        #[arg(long, default_value_t = 1.0)]
        physics_seconds: f64,
        /// Environments stepped in lockstep for the batched physics figure.
        #[arg(long, default_value_t = 5)]
        batch: usize,
        /// MuJoCo tasks of the end-to-end PPO-Lagrangian training figure.
        #[arg(long, value_delimiter = ',', default_value = "blocked-half-cheetah")]
        ppo_tasks: Vec<String>,
        /// Environment steps of each end-to-end training figure.
        #[arg(long, default_value_t = 40_960)]
        ppo_steps: usize,
        /// Time whole runs of this spec instead of the built-in one (setting 1, every method).
        #[arg(long)]
        spec: Option<PathBuf>,
        /// Machine-readable JSON.
        #[arg(long)]
        json: bool,
        /// Also write the cost model's rates (for `plan --estimate --rates FILE`); needs the physics, ppo and runs sections.
        #[arg(long, value_name = "FILE")]
        save_rates: Option<PathBuf>,
    },
    /// Write a Slurm submission folder for a spec's sweep: an experts job, a job array over shares of the plan (one store each), a merge-and-report job after it.
    Slurm {
        #[arg(required_unless_present = "resubmit")]
        spec: Option<PathBuf>,
        /// The submission folder (on a filesystem every node sees).
        #[arg(long, value_name = "DIR", required_unless_present = "resubmit")]
        out: Option<PathBuf>,
        /// Array tasks (default: enough for --task-hours each, from the cost estimate).
        #[arg(long)]
        tasks: Option<usize>,
        /// Target wall time of one task, hours, when --tasks is not given.
        #[arg(long, default_value_t = 8.0)]
        task_hours: f64,
        /// How runs are shared out: cost (balanced by the estimate) or hash (by run id).
        #[arg(long, default_value = "cost")]
        balance: String,
        /// CPUs of each task (its runs in parallel).
        #[arg(long, default_value_t = 4)]
        cpus_per_task: usize,
        /// sbatch --partition.
        #[arg(long)]
        partition_name: Option<String>,
        /// sbatch --time of an array task (e.g. 08:00:00).
        #[arg(long)]
        time: Option<String>,
        /// sbatch --mem.
        #[arg(long)]
        mem: Option<String>,
        /// sbatch --account.
        #[arg(long)]
        account: Option<String>,
        /// sbatch --qos.
        #[arg(long)]
        qos: Option<String>,
        /// At most this many array tasks at once (--array=...%M).
        #[arg(long)]
        array_limit: Option<usize>,
        /// One more sbatch option for every script, e.g. --sbatch-arg=--constraint=avx2 (repeatable).
        #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
        sbatch_args: Vec<String>,
        /// The cost model's rates (as `bench --save-rates` writes them).
        #[arg(long, value_name = "FILE")]
        rates: Option<PathBuf>,
        /// Submit it (sbatch) once written.
        #[arg(long)]
        submit: bool,
        /// Submit again the array tasks of DIR that still have work (and Slurm no longer holds), then a merge job.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["spec", "out", "submit"])]
        resubmit: Option<PathBuf>,
    },
    /// Per array task of a `slurm` folder: runs done, running (with iteration and latest metrics), failed (with the error), interrupted.
    Status { dir: PathBuf },
    /// Write the default driving data (a seeded leader-follower simulation, docs/driving.md) as one highD recording.
    DrivingData {
        /// The folder of the three CSV files.
        out: PathBuf,
        /// The simulation's seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The recording's name (its files' prefix).
        #[arg(long, default_value = "01")]
        recording: String,
        /// Leader-follower pairs per follower type.
        #[arg(long, default_value_t = 24)]
        pairs_per_type: usize,
        /// The followers' IDM jam distance above their minimum gap, metres (negative: below it, so that they would follow closer than they may).
        #[arg(long, default_value_t = generate::MARGIN, allow_negative_numbers = true)]
        margin: f64,
        /// The buffer above the minimum gap that the followers' brake keeps, metres.
        #[arg(long, default_value_t = generate::HOLD)]
        hold: f64,
    },
    /// Render tables and figures of a spec's experiment from the store.
    Report {
        spec: PathBuf,
        /// Output folder (default: results/<experiment name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Methods (labels, comma-separated) of the MuJoCo position histograms
        /// (paper Figure 3), one panel each [default: infogail-icrl,mmicrl, those present].
        #[arg(long, value_delimiter = ',', value_name = "METHODS")]
        positions_methods: Option<Vec<String>>,
    },
}

/// The most threads `--jobs` may ask for: far above any core count, and
/// refused at once rather than spending minutes spawning threads.
const MAX_JOBS: usize = 1024;

fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_JOBS).contains(&n) => Ok(n),
        _ => Err(format!(
            "expected a whole number of parallel jobs from 1 to {MAX_JOBS} (leave --jobs out for one per core)"
        )),
    }
}

fn load(spec: &Path) -> Result<(Spec, plan::Plan)> {
    let s = Spec::load(spec)?;
    let p = plan::expand(&s)?;
    Ok((s, p))
}

fn filters(only: &[String]) -> Result<Vec<Filter>> {
    only.iter()
        .map(|f| Filter::parse(f).map_err(Into::into))
        .collect()
}

/// The runs `--only` and `--partition` select, in plan order.
fn selection(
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

/// `println!` that hands a failed write (a closed pipe: `plan | head`) back
/// as an error instead of panicking; `main` ends quietly on a broken pipe.
macro_rules! outln {
    ($($t:tt)*) => {
        writeln!(std::io::stdout(), $($t)*)?
    };
}

/// Whether the error is a write to a pipe whose reader has gone.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn main() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("MMICRL_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .without_time()
        .init();
    match real_main() {
        Ok(code) => std::process::exit(code),
        // As ripgrep and cargo: the reader has what it wanted.
        Err(e) if is_broken_pipe(&e) => std::process::exit(0),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(2);
        }
    }
}

fn real_main() -> Result<i32> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Plan {
            spec,
            json,
            only,
            partition,
            estimate,
            rates,
        } => {
            let (_, plan) = load(&spec)?;
            let selected = selection(&plan, &only, partition.as_deref())?;
            if estimate {
                cli_slurm::print_estimate(
                    &selected,
                    &cli_slurm::rates(rates.as_deref())?,
                    &cli.db,
                )?;
                return Ok(0);
            }
            let states = if cli.db.exists() {
                Store::open_read_only(&cli.db)?.run_states()?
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
            if json {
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
            } else {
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
                for (r, s) in &rows {
                    let ck = match note(r) {
                        Some((i, true)) => format!(" (checkpoint after iteration {i}: resumes)"),
                        Some((i, false)) => format!(
                            " (checkpoint after iteration {i}, by another build: starts again)"
                        ),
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
            }
            Ok(0)
        }
        Cmd::Experts {
            spec,
            jobs,
            export,
            from,
        } => {
            let (_, plan) = load(&spec)?;
            let store = Store::open(&cli.db)?;
            let mut needed = std::collections::BTreeMap::new();
            for r in &plan.runs {
                needed
                    .entry(r.config.experts.key())
                    .or_insert_with(|| r.config.experts.clone());
            }
            let jobs = jobs.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(jobs.max(1))
                .build()?;
            let t = std::time::Instant::now();
            if let Some(from) = &from {
                // Opening creates a store; a mistyped path should not.
                if !from.is_file() {
                    anyhow::bail!("--from {}: no such store", from.display());
                }
                let other = Store::open_source(from)?;
                let n = exec::copy_experts(&other, &store, &needed)?;
                outln!("copied {n} dataset(s) from {}", from.display());
            }
            let made =
                exec::ensure_experts(&store, &needed, &pool, std::io::stderr().is_terminal())?;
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
                let env = cfg.env();
                let Some(d) = made.datasets.get(key) else {
                    let why = made
                        .errors
                        .get(key)
                        .map(String::as_str)
                        .unwrap_or("not made");
                    outln!("{:<24}  FAILED: {why}", env.label());
                    continue;
                };
                for line in cli_experts::dataset_lines(key, cfg, d.as_ref()) {
                    outln!("{line}");
                }
                if let (Some(dir), mmicrl_bench::experts::ExpertData::Demos { set, .. }) =
                    (&export, d.as_ref())
                {
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("creating {}", dir.display()))?;
                    let path = dir.join(format!("{}.npz", env.label()));
                    std::fs::write(&path, set.to_bytes()?)
                        .with_context(|| format!("writing {}", path.display()))?;
                    outln!("  wrote {}", path.display());
                }
            }
            outln!(
                "{} dataset(s): {} generated now, {} failed; {:.1} s",
                needed.len(),
                made.generated,
                made.errors.len(),
                t.elapsed().as_secs_f64()
            );
            // An imported file that does not fit its environment is bad input.
            let bad_input = made.errors.keys().any(|k| {
                matches!(
                    needed.get(k),
                    Some(mmicrl_bench::experts::ExpertConfig::Imported(_))
                )
            });
            Ok(match (made.errors.is_empty(), bad_input) {
                (true, _) => 0,
                (false, true) => 2,
                (false, false) => 1,
            })
        }
        Cmd::Run {
            spec,
            jobs,
            only,
            partition,
            rerun_stale,
        } => {
            let (s, plan) = load(&spec)?;
            let selected = selection(&plan, &only, partition.as_deref())?;
            let store = Store::open(&cli.db)?;
            store.register(&plan, &spec, &s.text)?;
            let cancel = Arc::new(AtomicBool::new(false));
            exec::signals::install(cancel.clone())
                .context("installing the stop-signal handlers")?;
            let jobs = jobs.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            let opts = ExecOptions {
                jobs,
                rerun_stale,
                filters: Vec::new(),
                progress: std::io::stderr().is_terminal(),
            };
            let sum = exec::execute(&store, &selected, &opts, cancel.clone())?;
            let ran = sum.done + sum.failed.len() + sum.interrupted;
            if ran == 0 {
                outln!("{}: all {} selected runs are done; nothing to do ({} stale kept; --rerun-stale reruns them)", plan.experiment, sum.selected, sum.stale_kept);
                if sum.stale_kept == 0 {
                    outln!("(store: {})", cli.db.display());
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
        Cmd::Merge { sources, only } => {
            let fs = filters(&only)?;
            for src in &sources {
                // Opening creates a store; a mistyped path should not.
                if !src.is_file() {
                    bail!("merge {}: no such store", src.display());
                }
            }
            let store = Store::open(&cli.db)?;
            // Merging writes runs: the same lock as `run`, so that a sweep
            // running into this store cannot redo and overwrite merged runs.
            let _lock = store.lock_for_runs()?;
            let mut differing = 0;
            for src in &sources {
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
        Cmd::Bench {
            iters,
            micro_only,
            only,
            physics_seconds,
            batch,
            ppo_tasks,
            ppo_steps,
            spec,
            json,
            save_rates,
        } => {
            const SECTIONS: [&str; 4] = ["nn", "physics", "ppo", "runs"];
            if let Some(bad) = only.iter().find(|s| !SECTIONS.contains(&s.as_str())) {
                anyhow::bail!(
                    "unknown bench section `{bad}` (expected a comma-separated list of: {})",
                    SECTIONS.join(", ")
                );
            }
            let want = |s: &str| {
                if micro_only {
                    s == "nn"
                } else {
                    only.is_empty() || only.iter().any(|o| o == s)
                }
            };
            let micro = if want("nn") {
                bench::micro(iters)
            } else {
                Vec::new()
            };
            let physics = if want("physics") || want("ppo") {
                bench::physics(physics_seconds, batch).map_err(anyhow::Error::msg)?
            } else {
                Vec::new()
            };
            let ppo = if want("ppo") {
                Some(
                    bench::ppo(iters, &ppo_tasks, ppo_steps, &physics)
                        .map_err(anyhow::Error::msg)?,
                )
            } else {
                None
            };
            let runs = if !want("runs") {
                Vec::new()
            } else {
                let (path, text) = match &spec {
                    Some(p) => (
                        p.clone(),
                        std::fs::read_to_string(p)
                            .with_context(|| format!("reading {}", p.display()))?,
                    ),
                    None => (
                        PathBuf::from("<built-in bench spec>"),
                        bench::RUNS_SPEC.to_string(),
                    ),
                };
                bench::runs(&path, &text).map_err(anyhow::Error::msg)?
            };
            let r = bench::BenchReport {
                micro,
                physics,
                ppo,
                runs,
            };
            if json {
                outln!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                write!(std::io::stdout(), "{}", bench::render(&r))?;
            }
            if let Some(path) = save_rates {
                let source = format!(
                    "mmicrl-bench bench --only physics,ppo,runs --ppo-tasks {} --ppo-steps {ppo_steps}, on {} ({} CPUs), {}",
                    ppo_tasks.join(","),
                    Provenance::current().host,
                    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
                    &mmicrl_bench::store::now_rfc3339()[..10]
                );
                let rates = bench::rates(&r, source).map_err(anyhow::Error::msg)?;
                std::fs::write(&path, serde_json::to_string_pretty(&rates)? + "\n")
                    .with_context(|| format!("writing {}", path.display()))?;
                outln!("wrote the cost model's rates to {}", path.display());
            }
            Ok(0)
        }
        Cmd::Slurm {
            spec,
            out,
            tasks,
            task_hours,
            balance,
            cpus_per_task,
            partition_name,
            time,
            mem,
            account,
            qos,
            array_limit,
            sbatch_args,
            rates,
            submit,
            resubmit,
        } => {
            if let Some(dir) = resubmit {
                return cli_slurm::resubmit(&dir);
            }
            let (Some(spec), Some(out)) = (spec, out) else {
                bail!("slurm needs SPEC and --out DIR (or --resubmit DIR)");
            };
            let options = mmicrl_bench::slurm::SlurmOptions {
                tasks: tasks.unwrap_or(1),
                balance,
                cpus_per_task,
                partition_name,
                time,
                mem,
                account,
                qos,
                array_limit,
                sbatch_args,
            };
            let args = cli_slurm::SlurmArgs {
                tasks,
                task_hours,
                options,
                rates,
            };
            cli_slurm::write_folder(&spec, &out, args, submit)
        }
        Cmd::Status { dir } => cli_slurm::print_status(&dir),
        Cmd::DrivingData {
            out,
            seed,
            recording,
            pairs_per_type,
            margin,
            hold,
        } => {
            if recording.is_empty() || !recording.chars().all(|c| c.is_ascii_alphanumeric()) {
                anyhow::bail!("--recording `{recording}`: expected letters and digits, e.g. 01");
            }
            if !(1..=10_000).contains(&pairs_per_type) {
                anyhow::bail!("--pairs-per-type {pairs_per_type}: expected 1 to 10000");
            }
            let min_gap = generate::GenConfig::default()
                .min_gaps
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            if !(margin.is_finite() && -min_gap <= margin && margin <= 50.0) {
                anyhow::bail!("--margin {margin}: expected metres from -{min_gap} (a jam distance of 0) to 50");
            }
            if !(0.0..=10.0).contains(&hold) {
                anyhow::bail!("--hold {hold}: expected metres from 0 to 10");
            }
            let cfg = generate::GenConfig {
                seed,
                pairs_per_type,
                margin,
                hold,
                ..generate::GenConfig::default()
            };
            generate::write(&cfg, &out, &recording)?;
            outln!(
                "wrote recording {recording} ({} leader-follower pairs, seed {seed}) into {}",
                pairs_per_type * cfg.classes.len(),
                out.display()
            );
            Ok(0)
        }
        Cmd::Report {
            spec,
            out,
            positions_methods,
        } => {
            let (_, plan) = load(&spec)?;
            if !cli.db.exists() {
                bail!(
                    "no store at {} (run `mmicrl-bench run {}` first)",
                    cli.db.display(),
                    spec.display()
                );
            }
            let store = Store::open_read_only(&cli.db)?;
            let opts = report::ReportOptions { positions_methods };
            let r = report::collect_report(&store, &plan.experiment, &opts)?;
            let dir = out.unwrap_or_else(|| PathBuf::from("results").join(&plan.experiment));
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
    }
}
