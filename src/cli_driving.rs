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
    } = a;
    if recording.is_empty() || !recording.chars().all(|c| c.is_ascii_alphanumeric()) {
        anyhow::bail!("--recording `{recording}`: expected letters and digits, e.g. 01");
    }
    if !(1..=10_000).contains(&pairs_per_type) {
        anyhow::bail!("--pairs-per-type {pairs_per_type}: expected 1 to 10000");
    }
    let cfg = generate::GenConfig {
        seed,
        pairs_per_type,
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
