//! The budget presets a spec chooses between, read by the methods' and the
//! experts' defaults.

use serde::{Deserialize, Serialize};

/// A budget preset: `quick` for a laptop, `paper` for the paper's budgets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// Budgets sized for a laptop (the default).
    #[default]
    Quick,
    /// The paper's budgets.
    Paper,
}
