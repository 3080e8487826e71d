//! Neural networks (every dfdx call lives here).
//!
//! The public API speaks only plain Rust (`&[f32]`, `Vec<f32>`): no dfdx type
//! leaks out, so the framework can be swapped by touching only this folder.
//! dfdx itself is confined to the private `backend` (MLP) and `made::reference`
//! (the CFDE's dfdx version, the tests' reference) modules.
//! `native` holds [`NativeMlp`], a dfdx-free MLP in plain Rust with the same
//! parameter layout, for small networks trained many times per second (PPO);
//! [`Cfde`] runs on its kernels.
//!
//! Layout conventions (used by `forward`, `params`, checkpoints):
//! * batches are row-major `n × width`;
//! * parameters are flattened layer by layer: the weight, row-major with
//!   shape `(out, in)` (PyTorch / dfdx `Linear` layout), then the bias `(out)`.
//!
//! Determinism: initialisation is generated in plain Rust from a ChaCha8 stream,
//! so it is bit-identical on every machine. The native kernels run on the
//! caller's thread with every sum in a fixed order. The dfdx MLP runs on dfdx's
//! CPU backend, whose only multi-threaded kernel is the matmul (gemm + rayon);
//! gemm splits work over output tiles only and each tile reduces over `k` in a
//! fixed order, so results do not depend on the thread count (checked by
//! `tests::determinism_independent_of_thread_count`). Results are bit-identical
//! across calls and processes on the same CPU; another CPU with a different
//! SIMD feature set (gemm dispatches on it at run time) or another C library
//! (`tanh`/`exp` come from the platform libm) may differ in the last bits.

mod adam;
mod backend;
mod bench;
mod init;
mod made;
mod native;
#[cfg(test)]
mod tests;

pub use adam::{Adam, AdamConfig};
pub use backend::Mlp;
pub use bench::{bench_cfde, bench_mlp, bench_native_mlp, BenchResult};
pub use made::{Cfde, CfdeSpec, DfdxCfde};
pub use native::{tanh_approx, NativeMlp};

/// Element-wise activation applied after a linear layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// f(x) = x.
    Identity,
    /// f(x) = max(0, x).
    Relu,
    /// f(x) = tanh(x).
    Tanh,
    /// f(x) = 1 / (1 + e^(−x)).
    Sigmoid,
}

/// Shape of a fully-connected network: `input → hidden[0] → … → output`.
/// Every hidden layer uses `hidden_activation`; the last layer `output_activation`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MlpSpec {
    /// Width of the input.
    pub input: usize,
    /// Width of each hidden layer, first to last.
    pub hidden: Vec<usize>,
    /// Width of the output.
    pub output: usize,
    /// Activation after every hidden layer.
    pub hidden_activation: Activation,
    /// Activation after the last layer.
    pub output_activation: Activation,
}

impl MlpSpec {
    /// Widths of all layers including input and output: `[input, hidden.., output]`.
    pub fn widths(&self) -> Vec<usize> {
        let mut w = Vec::with_capacity(self.hidden.len() + 2);
        w.push(self.input);
        w.extend_from_slice(&self.hidden);
        w.push(self.output);
        w
    }

    /// Rejects zero widths (they would give empty matrices and an infinite init bound).
    pub fn validate(&self) -> Result<(), NnError> {
        if self.widths().contains(&0) {
            return Err(NnError::InvalidSpec(format!(
                "every layer width must be > 0, got input={} hidden={:?} output={}",
                self.input, self.hidden, self.output
            )));
        }
        Ok(())
    }

    /// Number of scalar parameters of a network with this spec.
    pub fn num_params(&self) -> usize {
        self.widths().windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
}

/// Errors from this module (all caused by caller-supplied data).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum NnError {
    /// A parameter vector's length does not match the network.
    #[error("parameter vector has length {got}, the network has {expected} parameters")]
    ParamLength {
        /// Parameters the network has.
        expected: usize,
        /// Parameters given.
        got: usize,
    },
    /// A spec has a zero width; what it was.
    #[error("invalid network spec: {0}")]
    InvalidSpec(String),
}
