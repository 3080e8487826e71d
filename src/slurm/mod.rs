//! A sweep as a Slurm workload (`mmicrl-bench slurm`): a submission folder
//! with three batch scripts — the experts stage, one job array whose task K
//! runs share K of N of the plan into its own store, and a merge-and-report
//! job after the array — submitted in that order with dependencies
//! (`afterok`, then `afterany`). Stores are SQLite files on the shared
//! filesystem, one writer each; there is no server. `status` reads the
//! shards; `resubmit` sends again only the array tasks that still have work.
//!
//! The folder (every path in the scripts is absolute):
//!
//! ```text
//! DIR/slurm.json      the manifest: options, shares, every submission's job ids
//! DIR/spec.yaml       the spec, copied (the plan cannot change under the jobs)
//! DIR/bin/mmicrl-bench  this binary (a checkpoint resumes only under the binary that wrote it)
//! DIR/experts.sbatch  DIR/runs.sbatch  DIR/merge.sbatch  DIR/submit.sh
//! DIR/experts.db  DIR/shards/K.db  DIR/merged.db  DIR/report/  DIR/logs/
//! ```

pub mod script;
pub mod status;
pub mod submit;

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a submission folder could not be written, read or submitted.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// A file of the folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file's path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The folder has no readable manifest.
    #[error("{path} is not a submission folder of `mmicrl-bench slurm` ({why})")]
    NotAFolder {
        /// The folder.
        path: PathBuf,
        /// Why the manifest could not be read.
        why: String,
    },
    /// A Slurm command (`sbatch`, `squeue`) failed or could not be started.
    #[error(
        "{command} failed: {why} (is Slurm installed and its controller up? `sinfo` should answer)"
    )]
    Command {
        /// The command.
        command: String,
        /// Why it could not start, or its standard error.
        why: String,
    },
    /// An option is out of range or the folder is already in use; what is wrong.
    #[error("invalid option: {0}")]
    Option(String),
}

/// What the generated scripts ask of Slurm (`sbatch` options).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmOptions {
    /// Array tasks (shares of the plan).
    pub tasks: usize,
    /// `hash` (a run's share depends on its id alone) or `cost` (shares
    /// balanced by the plan's cost estimate).
    pub balance: String,
    /// `--cpus-per-task` of the experts and runs jobs (the merge job takes 1).
    pub cpus_per_task: usize,
    /// `--partition`, where given.
    pub partition_name: Option<String>,
    /// `--time`, where given.
    pub time: Option<String>,
    /// `--mem`, where given.
    pub mem: Option<String>,
    /// `--account`, where given.
    pub account: Option<String>,
    /// `--qos`, where given.
    pub qos: Option<String>,
    /// At most this many array tasks at once (`--array=...%M`).
    pub array_limit: Option<usize>,
    /// Extra `#SBATCH` lines, as given (`--sbatch-arg=--constraint=avx2`).
    pub sbatch_args: Vec<String>,
}

impl SlurmOptions {
    /// Checks the options: at least one task and one CPU, a known `balance`, a positive
    /// array limit and well-formed `sbatch` arguments; the error says which fails.
    pub fn check(&self) -> Result<(), SlurmError> {
        let bad = |s: &str| Err(SlurmError::Option(s.to_string()));
        if self.tasks == 0 {
            return bad("--tasks must be at least 1");
        }
        if self.cpus_per_task == 0 {
            return bad("--cpus-per-task must be at least 1");
        }
        if self.balance != "hash" && self.balance != "cost" {
            return bad("--balance must be `hash` or `cost`");
        }
        if self.array_limit == Some(0) {
            return bad("--array-limit must be at least 1");
        }
        for a in &self.sbatch_args {
            if !a.starts_with('-') || a.contains('\n') {
                return bad(&format!(
                    "--sbatch-arg `{a}`: expected one sbatch option, e.g. --sbatch-arg=--constraint=avx2"
                ));
            }
        }
        Ok(())
    }

    /// The `--partition` of array task `k` (1-based).
    pub fn share(&self, k: usize) -> String {
        format!("{}:{k}/{}", self.balance, self.tasks)
    }
}

/// One `sbatch` round: the initial submission or a resubmission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    /// The job id of the experts stage (none in a resubmission that does not need it).
    pub experts: Option<String>,
    /// The job array (none in a round that only merges).
    pub runs: Option<String>,
    /// The job id of the merge-and-report job.
    pub merge: String,
    /// The array tasks it holds.
    pub tasks: Vec<usize>,
}

/// `DIR/slurm.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The experiment's name.
    pub experiment: String,
    /// Content hash of the spec.
    pub spec_hash: String,
    /// The options the scripts were written with.
    pub options: SlurmOptions,
    /// Every submission so far, in order.
    pub submissions: Vec<Submission>,
}

/// The folder's paths.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The folder, absolute.
    pub dir: PathBuf,
}

impl Layout {
    /// The layout of folder `dir`, made absolute; fails if `dir` is empty or the current
    /// directory cannot be read.
    pub fn new(dir: &Path) -> Result<Layout, SlurmError> {
        let dir = std::path::absolute(dir).map_err(|source| SlurmError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(Layout { dir })
    }
    /// The manifest, `DIR/slurm.json`.
    pub fn manifest(&self) -> PathBuf {
        self.dir.join("slurm.json")
    }
    /// The copied spec, `DIR/spec.yaml`.
    pub fn spec(&self) -> PathBuf {
        self.dir.join("spec.yaml")
    }
    /// The copied binary, `DIR/bin/mmicrl-bench`.
    pub fn binary(&self) -> PathBuf {
        self.dir.join("bin").join("mmicrl-bench")
    }
    /// The experts stage's store, `DIR/experts.db`.
    pub fn experts(&self) -> PathBuf {
        self.dir.join("experts.db")
    }
    /// Array task `k`'s store, `DIR/shards/K.db`.
    pub fn shard(&self, k: usize) -> PathBuf {
        self.dir.join("shards").join(format!("{k}.db"))
    }
    /// The merged store, `DIR/merged.db`.
    pub fn merged(&self) -> PathBuf {
        self.dir.join("merged.db")
    }
    /// The batch script of `stage` (`experts`, `runs` or `merge`).
    pub fn script(&self, stage: &str) -> PathBuf {
        self.dir.join(format!("{stage}.sbatch"))
    }

    /// Reads the manifest; a missing or malformed one is [`SlurmError::NotAFolder`].
    pub fn read_manifest(&self) -> Result<Manifest, SlurmError> {
        let p = self.manifest();
        let text = std::fs::read_to_string(&p).map_err(|e| SlurmError::NotAFolder {
            path: self.dir.clone(),
            why: format!("{}: {e}", p.display()),
        })?;
        serde_json::from_str(&text).map_err(|e| SlurmError::NotAFolder {
            path: self.dir.clone(),
            why: format!("{}: {e}", p.display()),
        })
    }

    /// Writes the manifest whole (a temporary file renamed over the old one).
    pub fn write_manifest(&self, m: &Manifest) -> Result<(), SlurmError> {
        let text = serde_json::to_string_pretty(m).expect("a manifest serialises");
        let tmp = self.dir.join("slurm.json.tmp");
        write(&tmp, text.as_bytes())?;
        std::fs::rename(&tmp, self.manifest()).map_err(|source| SlurmError::Io {
            path: self.manifest(),
            source,
        })
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), SlurmError> {
    std::fs::write(path, bytes).map_err(|source| SlurmError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes the submission folder: the spec, this binary, the three scripts,
/// `submit.sh` and the manifest (with no submission yet).
pub fn prepare(
    layout: &Layout,
    spec_text: &str,
    experiment: &str,
    spec_hash: &str,
    opts: &SlurmOptions,
) -> Result<Manifest, SlurmError> {
    opts.check()?;
    if layout.manifest().exists() {
        return Err(SlurmError::Option(format!(
            "{} already holds a submission folder (its jobs may be running): `slurm --resubmit {}` submits its remaining work, or give --out another folder",
            layout.dir.display(),
            layout.dir.display()
        )));
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| SlurmError::Io { path, source }
    };
    for d in ["bin", "shards", "logs"] {
        let p = layout.dir.join(d);
        std::fs::create_dir_all(&p).map_err(io(&p))?;
    }
    write(&layout.spec(), spec_text.as_bytes())?;
    // A hard link when it can (the same file, whatever a later build does), else a copy.
    let exe = std::env::current_exe().map_err(io(Path::new("<this executable>")))?;
    let bin = layout.binary();
    let _ = std::fs::remove_file(&bin);
    if std::fs::hard_link(&exe, &bin).is_err() {
        std::fs::copy(&exe, &bin).map_err(io(&bin))?;
    }
    for stage in script::STAGES {
        write(
            &layout.script(stage),
            script::render(stage, layout, experiment, opts).as_bytes(),
        )?;
    }
    let submit = layout.dir.join("submit.sh");
    write(&submit, script::submit_sh(layout).as_bytes())?;
    let m = Manifest {
        experiment: experiment.to_string(),
        spec_hash: spec_hash.to_string(),
        options: opts.clone(),
        submissions: Vec::new(),
    };
    layout.write_manifest(&m)?;
    Ok(m)
}
