//! Tables and figures, rendered from the store.

pub mod collect;
pub mod figures;
pub mod model;
pub mod render;
pub mod table;

pub use render::{render, ReportError};
