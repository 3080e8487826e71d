//! Figures with plotters: constraint maps (paper Figure 2 style) and learning curves.
//! Every figure is drawn by one function generic over the backend; the file
//! extension (.png or .svg) picks the backend.

mod output;
pub(super) use output::*;
mod style;
pub use style::*;
mod map;
pub use map::*;
mod curve;
pub use curve::*;
mod robustness;
pub use robustness::*;
#[cfg(test)]
pub(crate) mod tests;
