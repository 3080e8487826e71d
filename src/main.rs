//! The `mmicrl-bench` command line: parse arguments, call the library, print,
//! set the exit code. The work lives in the library's modules; each
//! subcommand is one function in a `cli_*` file.

/// `println!` that hands a failed write (a closed pipe: `plan | head`) back
/// as an error instead of panicking; `main` ends quietly on a broken pipe.
macro_rules! outln {
    ($($t:tt)*) => {
        writeln!(std::io::stdout(), $($t)*)?
    };
}

mod cli_args;
mod cli_bench;
mod cli_common;
mod cli_driving;
mod cli_experts;
mod cli_plan;
mod cli_report;
mod cli_run;
mod cli_slurm;

use anyhow::Result;
use clap::Parser;
use cli_args::{Cli, Cmd};

fn main() {
    init_logging();
    match run(parse()) {
        Ok(code) => std::process::exit(code),
        // As ripgrep and cargo: the reader has what it wanted.
        Err(e) if is_broken_pipe(&e) => std::process::exit(0),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(2);
        }
    }
}

/// Logs to stderr, at the level `MMICRL_LOG` sets (default `info`).
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("MMICRL_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .without_time()
        .init();
}

/// The command line's arguments (clap prints help or a usage error and exits).
fn parse() -> Cli {
    Cli::parse()
}

/// Runs one subcommand; its exit code.
fn run(cli: Cli) -> Result<i32> {
    let db = &cli.db;
    match cli.cmd {
        Cmd::Plan(a) => cli_plan::plan(db, a),
        Cmd::Run(a) => cli_run::run(db, a),
        Cmd::Merge(a) => cli_run::merge(db, a),
        Cmd::Experts(a) => cli_experts::experts(db, a),
        Cmd::Bench(a) => cli_bench::bench(a),
        Cmd::Slurm(a) => cli_slurm::slurm(a),
        Cmd::Status { dir } => cli_slurm::print_status(&dir),
        Cmd::DrivingData(a) => cli_driving::driving_data(a),
        Cmd::Report(a) => cli_report::report(db, a),
    }
}

/// Whether the error is a write to a pipe whose reader has gone.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
