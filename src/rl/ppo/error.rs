//! The errors of PPO-Lagrangian.

use crate::nn::NnError;

/// Errors of PPO-Lagrangian (bad configuration, mismatched environments, a
/// diverged update, an unreadable state).
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    /// A hyperparameter is out of range; which one and why.
    #[error("invalid PPO config: {0}")]
    InvalidConfig(String),
    /// A call's argument is out of range, e.g. a negative budget.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// An environment's observation or action space does not fit the agent.
    #[error("environment `{env}` does not match the agent: {what}")]
    EnvMismatch {
        /// The environment's name.
        env: String,
        /// What differs.
        what: String,
    },
    /// A loss, gradient, cost or reward bonus is NaN or infinite.
    #[error("non-finite {what} (update {update})")]
    NonFinite {
        /// Which quantity, e.g. `policy loss` or `cost (NaN)`.
        what: String,
        /// The agent's update counter when it happened.
        update: u64,
    },
    /// A saved state does not fit its own configuration; what is wrong.
    #[error("invalid PPO state: {0}")]
    InvalidState(String),
    /// A network operation failed.
    #[error(transparent)]
    Nn(#[from] NnError),
}
