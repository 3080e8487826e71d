//! mmicrl-bench: a reproducible runner for Multi-Modal Inverse Constrained RL
//! (MMICRL, NeurIPS 2023) and the constraint-inference methods it is compared
//! with.
//!
//! Three types carry an experiment from its declaration to its numbers:
//!
//! - a [`spec::Spec`] is the parsed YAML file: environments × methods × seeds,
//!   with per-method parameter overrides. Every error in it is located (file,
//!   line, expected form);
//! - a [`plan::Plan`] is the spec expanded into [`plan::PlannedRun`]s, each a
//!   fully resolved [`plan::RunConfig`] whose content hash is its run id. A
//!   run is a pure function of its config, so the same binary, config and seed
//!   give the same numbers;
//! - a [`store::Store`] is the SQLite file that [`exec::execute`] runs a plan
//!   into (configs, provenance, metrics, evaluations, artifacts and
//!   checkpoints) and that [`report`] renders the paper's tables and figures
//!   from. Runs already done in the store are skipped, and interrupted ones
//!   resume from their checkpoint.
//!
//! The methods live in [`methods`] (one file each, behind the
//! [`methods::Method`] trait), the environments in [`envs`], the forward
//! solvers in [`rl`] and the networks in [`nn`]. ARCHITECTURE.md walks
//! through every module.
//!
//! # Example
//!
//! Two outer iterations of MEICRL on the paper's Gridworld setting 1, run
//! into a fresh store and read back:
//!
//! ```
//! use mmicrl_bench::{exec, plan, spec::Spec, store::Store};
//! use std::sync::{atomic::AtomicBool, Arc};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("demo.yaml");
//! let text = "name: demo\nseeds: [1]\nexpert_rollouts: 10\neval_episodes: 2\n\
//!             environments:\n  - gridworld: {setting: 1}\n\
//!             methods: [{method: meicrl, iterations: 2, epochs: 5}]\n";
//! let spec = Spec::parse(&path, text.to_string())?;
//! let plan = plan::expand(&spec)?;
//! assert_eq!(plan.runs.len(), 1);
//!
//! let store = Store::open(&dir.path().join("demo.db"))?;
//! store.register(&plan, &path, &spec.text)?;
//! let opts = exec::ExecOptions { jobs: 1, rerun_stale: false, filters: vec![], progress: false };
//! let summary = exec::execute(&store, &plan.runs, &opts, Arc::new(AtomicBool::new(false)))?;
//! assert_eq!(summary.done, 1);
//!
//! // Every type's violation rate at the final evaluation, in [0, 1].
//! let rates = store.metrics("demo", "eval/violation_rate/")?;
//! assert!(!rates.is_empty() && rates.iter().all(|m| (0.0..=1.0).contains(&m.value)));
//! # Ok(())
//! # }
//! ```

#![deny(missing_docs)]

pub mod bench;
pub mod envs;
pub mod eval;
pub mod exec;
pub mod experts;
pub mod ids;
pub mod methods;
pub mod nn;
pub mod plan;
pub mod profile;
pub mod report;
pub mod rl;
pub mod seed;
pub mod slurm;
pub mod spec;
pub mod store;
