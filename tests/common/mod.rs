//! Helpers shared by the integration tests that drive the real binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary, logging warnings and errors only.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mmicrl-bench"));
    c.env("MMICRL_LOG", "warn");
    c
}

/// Runs the binary to completion.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Stdout then stderr, as text.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Writes `body` as `spec.yaml` in `dir`.
pub fn write_spec(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("spec.yaml");
    std::fs::write(&p, body).unwrap();
    p
}

/// A file of the repository.
pub fn repo_file(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}
