//! The `driving-data` command: the default driving data as one highD recording.

use crate::cli_args::DrivingDataArgs;
use anyhow::Result;
use mmicrl_bench::envs::driving::generate;
use std::io::Write as _;

/// Writes a seeded leader-follower simulation as one highD recording.
pub fn driving_data(a: DrivingDataArgs) -> Result<i32> {
    let DrivingDataArgs {
        out,
        seed,
        recording,
        pairs_per_type,
        margin,
        hold,
    } = a;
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
        anyhow::bail!(
            "--margin {margin}: expected metres from -{min_gap} (a jam distance of 0) to 50"
        );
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
