//! Tables and figures, rendered from the store.

pub mod collect;
pub mod collect_decomposition;
pub mod collect_mujoco;
pub mod driving;
pub mod figures;
pub mod figures_mujoco;
pub mod html;
pub mod iqm;
pub mod markdown;
pub mod model;
pub mod names;
pub mod paper_table2;
pub mod render;
pub mod table;
pub mod table2;
pub mod table_boundary;
pub mod table_decomposition;
pub mod table_experts;
pub mod table_iqm;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_decomposition;
#[cfg(test)]
mod tests_gridworld;

pub use collect::{collect_report, ReportOptions};
pub use render::{render, render_report, ReportError};
