//! The errors of PPO-Lagrangian.

use crate::nn::NnError;

/// Errors of PPO-Lagrangian (bad configuration, mismatched environments, a
/// diverged update, an unreadable state).
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    #[error("invalid PPO config: {0}")]
    InvalidConfig(String),
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    #[error("environment `{env}` does not match the agent: {what}")]
    EnvMismatch { env: String, what: String },
    #[error("non-finite {what} (update {update})")]
    NonFinite { what: String, update: u64 },
    #[error("invalid PPO state: {0}")]
    InvalidState(String),
    #[error(transparent)]
    Nn(#[from] NnError),
}
