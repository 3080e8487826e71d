//! mmicrl-bench: a reproducible runner for Multi-Modal Inverse Constrained RL.
//! See ARCHITECTURE.md for a walk through the modules.

pub mod nn;
pub mod report;
pub mod envs;
pub mod rl;
pub mod seed;
pub mod spec;
pub mod eval;
pub mod experts;
pub mod methods;
pub mod plan;
pub mod store;
pub mod exec;
