//! Conditional Flow-based Density Estimator (CFDE, MMICRL §4.1): a conditional
//! masked autoregressive flow built from stacked MADE blocks (Germain et al.
//! 2015), in plain Rust on the native kernels, with its forward and backward
//! passes written out (`pass.rs`). `reference/` is the same flow on dfdx's
//! autograd, which the tests check this one against and `bench` times it by.
//!
//! Model. For a one-hot code `z` and `x ∈ R^D`, block `b` computes
//!
//! ```text
//! h_1     = relu((W_1 ⊙ M_1) x + b_1 + C z)        C: hidden[0] × n_codes, no bias, unmasked
//! h_{l+1} = relu((W_l ⊙ M_l) h_l + b_l)
//! m       = (W_m ⊙ M_o) h + b_m,   a = (W_a ⊙ M_o) h + b_a      (two D-wide heads)
//! u       = (x − m) ⊙ exp(−a),     log|det ∂u/∂x| = −Σ_i a_i
//! ```
//!
//! so `m_i, a_i` depend only on `x_0..x_{i-1}` and `z`. Between blocks the
//! variable order is reversed (a D×D anti-identity matmul); the last block's `u`
//! goes to a standard normal base:
//! `log p(x|z) = Σ_i log N(u_i; 0, 1) − Σ_blocks Σ_i a_i`.
//!
//! Masks (0/1 constants multiplied into the weights before every pass, so
//! masked entries never influence the output and get zero gradient): inputs have degrees `1..=D`; hidden unit `k` of every hidden layer
//! has degree `(k mod (D−1)) + 1` (`0` when `D = 1`); a hidden weight `[k, j]`
//! is kept iff `deg(k) ≥ deg(j)`, an output weight `[i, k]` iff `i + 1 > deg(k)`.

mod spec;
pub use spec::*;
mod flow;
mod init;
mod layout;
mod pass;
mod reference;
pub use reference::DfdxCfde;
#[cfg(test)]
mod tests;

use super::native::kernels::Isa;
use super::NnError;

/// Bound on every log-scale a_i: scales lie in [e^-8, e^8] ≈ [3e-4, 3e3], far
/// wider than the data needs, and exp(−a) can no longer overflow.
pub const A_MAX: f32 = 8.0;

/// Initial weights and biases of the two output heads are drawn from
/// U(−HEAD_INIT, HEAD_INIT), so the initial flow is close to the identity.
const HEAD_INIT: f64 = 1e-2;

/// `0.5 · ln(2π)`.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Conditional masked autoregressive flow `p(x | z)` over `x ∈ R^dim`,
/// `z ∈ {0, …, n_codes−1}`.
#[derive(Clone)]
pub struct Cfde {
    spec: CfdeSpec,
    /// The parameters, one buffer per tensor in [`Cfde::params`] order (the
    /// layout of the Adam moments).
    parts: Vec<Vec<f32>>,
    /// The masks, the same for every block.
    masks: init::Masks,
    /// Per block, the masked weights the passes multiply by, kept in step with `parts`.
    weights: Vec<pass::Weights>,
    isa: Isa,
}

impl std::fmt::Debug for Cfde {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cfde")
            .field("spec", &self.spec)
            .field("num_params", &self.num_params())
            .finish()
    }
}
