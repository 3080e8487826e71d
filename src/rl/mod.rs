//! Forward solvers: exact (tabular) policy optimisation for known dynamics.

pub mod cmdp;
pub mod forward;
pub mod ppo;
pub mod tabular;
