//! The `bench` command: micro-benchmarks of the networks, physics and PPO
//! figures and timed runs, and the cost model's rates from them.

use crate::cli_args::BenchArgs;
use anyhow::{Context, Result};
use mmicrl_bench::bench;
use mmicrl_bench::store::Provenance;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The sections `--only` may name.
const SECTIONS: [&str; 4] = ["nn", "physics", "ppo", "runs"];

/// Runs the chosen sections and prints them (and writes the rates with `--save-rates`).
pub fn bench(a: BenchArgs) -> Result<i32> {
    if let Some(bad) = a.only.iter().find(|s| !SECTIONS.contains(&s.as_str())) {
        anyhow::bail!(
            "unknown bench section `{bad}` (expected a comma-separated list of: {})",
            SECTIONS.join(", ")
        );
    }
    let r = measure(&a)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        write!(std::io::stdout(), "{}", bench::render(&r))?;
    }
    if let Some(path) = &a.save_rates {
        save_rates(&a, &r, path)?;
    }
    Ok(0)
}

/// The figures of the sections asked for.
fn measure(a: &BenchArgs) -> Result<bench::BenchReport> {
    let want = |s: &str| {
        if a.micro_only {
            s == "nn"
        } else {
            a.only.is_empty() || a.only.iter().any(|o| o == s)
        }
    };
    let micro = if want("nn") {
        bench::micro(a.iters)
    } else {
        Vec::new()
    };
    let physics = if want("physics") || want("ppo") {
        bench::physics(a.physics_seconds, a.batch).map_err(anyhow::Error::msg)?
    } else {
        Vec::new()
    };
    let ppo = if want("ppo") {
        Some(bench::ppo(a.iters, &a.ppo_tasks, a.ppo_steps, &physics).map_err(anyhow::Error::msg)?)
    } else {
        None
    };
    let runs = if !want("runs") {
        Vec::new()
    } else {
        let (path, text) = match &a.spec {
            Some(p) => (
                p.clone(),
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            ),
            None => (
                PathBuf::from("<built-in bench spec>"),
                bench::RUNS_SPEC.to_string(),
            ),
        };
        bench::runs(&path, &text).map_err(anyhow::Error::msg)?
    };
    Ok(bench::BenchReport {
        micro,
        physics,
        ppo,
        runs,
    })
}

/// Writes the cost model's rates from the figures, saying where they were measured.
fn save_rates(a: &BenchArgs, r: &bench::BenchReport, path: &Path) -> Result<()> {
    let source = format!(
        "mmicrl-bench bench --only nn,physics,ppo,runs --ppo-tasks {} --ppo-steps {}, on {} ({} CPUs), {}",
        a.ppo_tasks.join(","),
        a.ppo_steps,
        Provenance::current().host,
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        &mmicrl_bench::store::now_rfc3339()[..10]
    );
    let rates = bench::rates(r, source).map_err(anyhow::Error::msg)?;
    std::fs::write(path, serde_json::to_string_pretty(&rates)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    outln!("wrote the cost model's rates to {}", path.display());
    Ok(())
}
