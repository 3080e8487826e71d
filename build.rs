//! Records the git commit and dirty flag of the build, for run provenance and
//! for telling which stored runs are stale.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    // Only tracked files count: results/ and target/ are ignored or untracked.
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .map(|s| !s.is_empty())
        .unwrap_or(false);
    println!("cargo:rustc-env=MMICRL_GIT_COMMIT={commit}");
    println!("cargo:rustc-env=MMICRL_GIT_DIRTY={}", dirty as u8);
    for p in [".git/HEAD", ".git/index", ".git/refs"] {
        if std::path::Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    mujoco_rpath();
    println!("cargo:rerun-if-changed=migrations");
    println!("cargo:rerun-if-changed=src");
}

// mujoco-rs links libmujoco from MUJOCO_DYNAMIC_LINK_DIR (set by
// .cargo/config.toml to the folder `make mujoco` fills). An rpath to the same
// folder lets every binary, test and bench find it without LD_LIBRARY_PATH.
fn mujoco_rpath() {
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo:rerun-if-env-changed=MMICRL_MUJOCO_MODELS");
    let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") else {
        return;
    };
    if !std::path::Path::new(&dir).join("libmujoco.so").exists() {
        panic!(
            "MuJoCo not found: {dir}/libmujoco.so does not exist. Run `make mujoco` \
             (it unpacks MuJoCo 3.17.0 from its PyPI wheel into vendor/), or set \
             MUJOCO_DYNAMIC_LINK_DIR to the lib/ folder of your own MuJoCo 3.17.0."
        );
    }
    println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    if let Ok(models) = std::env::var("MMICRL_MUJOCO_MODELS") {
        println!("cargo:rustc-env=MMICRL_MUJOCO_MODELS_DEFAULT={models}");
    }
}
