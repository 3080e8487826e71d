//! The command line's arguments: the global options and one struct of
//! arguments per subcommand.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "mmicrl-bench",
    version,
    about = "Reproduce MMICRL (NeurIPS 2023) and its baselines from a declarative spec"
)]
pub struct Cli {
    /// The store (SQLite file).
    #[arg(long, global = true, default_value = "results/mmicrl.db")]
    pub db: PathBuf,
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Print the plan: one line per run (id, environment, method, seed, status).
    Plan(PlanArgs),
    /// Run every run of the plan that is not done yet.
    Run(RunArgs),
    /// Copy the finished runs of other stores into this one (--db), with their metrics, evaluations and artifacts; runs done in both are compared.
    Merge(MergeArgs),
    /// Build (or load) just the expert datasets of a spec and print their quality.
    Experts(ExpertsArgs),
    /// Micro-benchmarks of the networks (φ, classifier, CFDE) and one timed run per method.
    Bench(BenchArgs),
    /// Write a Slurm submission folder for a spec's sweep: an experts job, a job array over shares of the plan (one store each), a merge-and-report job after it.
    Slurm(SlurmCmdArgs),
    /// Per array task of a `slurm` folder: runs done, running (with iteration and latest metrics), failed (with the error), interrupted.
    Status { dir: PathBuf },
    /// Write the default driving data (a seeded leader-follower simulation, docs/driving.md) as one highD recording.
    DrivingData(DrivingDataArgs),
    /// Render tables and figures of a spec's experiment from the store.
    Report(ReportArgs),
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

// The arguments of `plan`.
#[derive(Args)]
pub struct PlanArgs {
    pub spec: PathBuf,
    /// Machine-readable JSON (one object with the experiment and its runs).
    #[arg(long)]
    pub json: bool,
    /// Only runs matching FILTER: comma-separated key=pattern (keys env, method, seed, id; `*` globs). Repeat to OR.
    #[arg(long = "only", value_name = "FILTER")]
    pub only: Vec<String>,
    /// Only one share of the selected runs: count:M/N (every N-th, in plan order), hash:M/N (by run id), as cargo-nextest's --partition, or cost:M/N (balanced by the cost estimate).
    #[arg(long, value_name = "KIND:M/N")]
    pub partition: Option<String>,
    /// Print the estimated core-hours (per environment and method, and in all) instead of the runs.
    #[arg(long)]
    pub estimate: bool,
    /// The cost model's rates (as `bench --save-rates` writes them) instead of the built-in ones.
    #[arg(long, value_name = "FILE")]
    pub rates: Option<PathBuf>,
}

// The arguments of `run`.
#[derive(Args)]
pub struct RunArgs {
    pub spec: PathBuf,
    /// Parallel runs, 1 to 1024 (default: the number of cores).
    #[arg(long, short, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    #[arg(long = "only", value_name = "FILTER")]
    pub only: Vec<String>,
    /// Only one share of the selected runs: count:M/N (every N-th, in plan order), hash:M/N (by run id), as cargo-nextest's --partition, or cost:M/N (balanced by the cost estimate).
    #[arg(long, value_name = "KIND:M/N")]
    pub partition: Option<String>,
    /// Rerun runs that were finished under another code version.
    #[arg(long)]
    pub rerun_stale: bool,
}

// The arguments of `merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// Stores to merge from, in order.
    #[arg(required = true, value_name = "STORE")]
    pub sources: Vec<PathBuf>,
    /// Only runs matching FILTER (as `run --only`).
    #[arg(long = "only", value_name = "FILTER")]
    pub only: Vec<String>,
}

// The arguments of `experts`.
#[derive(Args)]
pub struct ExpertsArgs {
    pub spec: PathBuf,
    /// Datasets made in parallel, 1 to 1024 (default: the number of cores).
    #[arg(long, short, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Also write each demonstration set as a D4RL-style .npz into this folder.
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// First copy from this other store the datasets it holds and this one lacks.
    #[arg(long, value_name = "STORE")]
    pub from: Option<PathBuf>,
}

// The arguments of `bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Iterations per micro-benchmark.
    #[arg(long, default_value_t = 300)]
    pub iters: usize,
    /// Only the network micro-benchmarks (same as `--only nn`).
    #[arg(long)]
    pub micro_only: bool,
    /// Sections to run, comma-separated: nn, physics, ppo, runs (default: all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Seconds of stepping per physics figure.
    #[arg(long, default_value_t = 1.0)]
    pub physics_seconds: f64,
    /// Environments stepped in lockstep for the batched physics figure.
    #[arg(long, default_value_t = 5)]
    pub batch: usize,
    /// MuJoCo tasks of the end-to-end PPO-Lagrangian training figure.
    #[arg(long, value_delimiter = ',', default_value = "blocked-half-cheetah")]
    pub ppo_tasks: Vec<String>,
    /// Environment steps of each end-to-end training figure.
    #[arg(long, default_value_t = 40_960)]
    pub ppo_steps: usize,
    /// Time whole runs of this spec instead of the built-in one (setting 1, every method).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Machine-readable JSON.
    #[arg(long)]
    pub json: bool,
    /// Also write the cost model's rates (for `plan --estimate --rates FILE`); needs the physics, ppo and runs sections.
    #[arg(long, value_name = "FILE")]
    pub save_rates: Option<PathBuf>,
}

// The arguments of `slurm`.
#[derive(Args)]
pub struct SlurmCmdArgs {
    #[arg(required_unless_present = "resubmit")]
    pub spec: Option<PathBuf>,
    /// The submission folder (on a filesystem every node sees).
    #[arg(long, value_name = "DIR", required_unless_present = "resubmit")]
    pub out: Option<PathBuf>,
    /// Array tasks (default: enough for --task-hours each, from the cost estimate).
    #[arg(long)]
    pub tasks: Option<usize>,
    /// Target wall time of one task, hours, when --tasks is not given.
    #[arg(long, default_value_t = 8.0)]
    pub task_hours: f64,
    /// How runs are shared out: cost (balanced by the estimate) or hash (by run id).
    #[arg(long, default_value = "cost")]
    pub balance: String,
    /// CPUs of each task (its runs in parallel).
    #[arg(long, default_value_t = 4)]
    pub cpus_per_task: usize,
    /// sbatch --partition.
    #[arg(long)]
    pub partition_name: Option<String>,
    /// sbatch --time of an array task (e.g. 08:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// sbatch --mem.
    #[arg(long)]
    pub mem: Option<String>,
    /// sbatch --account.
    #[arg(long)]
    pub account: Option<String>,
    /// sbatch --qos.
    #[arg(long)]
    pub qos: Option<String>,
    /// At most this many array tasks at once (--array=...%M).
    #[arg(long)]
    pub array_limit: Option<usize>,
    /// One more sbatch option for every script, e.g. --sbatch-arg=--constraint=avx2 (repeatable).
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// The cost model's rates (as `bench --save-rates` writes them).
    #[arg(long, value_name = "FILE")]
    pub rates: Option<PathBuf>,
    /// Submit it (sbatch) once written.
    #[arg(long)]
    pub submit: bool,
    /// Submit again the array tasks of DIR that still have work (and Slurm no longer holds), then a merge job.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["spec", "out", "submit"])]
    pub resubmit: Option<PathBuf>,
}

// The arguments of `driving-data`.
#[derive(Args)]
pub struct DrivingDataArgs {
    /// The folder of the three CSV files.
    pub out: PathBuf,
    /// The simulation's seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The recording's name (its files' prefix).
    #[arg(long, default_value = "01")]
    pub recording: String,
    /// Leader-follower pairs per follower type.
    #[arg(long, default_value_t = 24)]
    pub pairs_per_type: usize,
    /// The followers' IDM jam distance above their minimum gap, metres (negative: below it, so that they would follow closer than they may).
    #[arg(long, default_value_t = mmicrl_bench::envs::driving::generate::MARGIN, allow_negative_numbers = true)]
    pub margin: f64,
    /// The buffer above the minimum gap that the followers' brake keeps, metres.
    #[arg(long, default_value_t = mmicrl_bench::envs::driving::generate::HOLD)]
    pub hold: f64,
}

// The arguments of `report`.
#[derive(Args)]
pub struct ReportArgs {
    pub spec: PathBuf,
    /// Output folder (default: results/<experiment name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Methods (labels, comma-separated) of the MuJoCo position histograms
    /// (paper Figure 3), one panel each [default: infogail-icrl,mmicrl, those present].
    #[arg(long, value_delimiter = ',', value_name = "METHODS")]
    pub positions_methods: Option<Vec<String>>,
}
