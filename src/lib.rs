//! mmicrl-bench: a reproducible runner for Multi-Modal Inverse Constrained RL.
//! See ARCHITECTURE.md for a walk through the modules.

pub mod bench;
pub mod envs;
pub mod eval;
pub mod exec;
pub mod experts;
pub mod methods;
pub mod nn;
pub mod plan;
pub mod report;
pub mod rl;
pub mod seed;
pub mod slurm;
pub mod spec;
pub mod store;
