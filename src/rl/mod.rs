//! Forward solvers: exact (tabular) policy optimisation for known dynamics.

pub mod ppo;
pub mod cmdp;
pub mod forward;
pub mod tabular;
