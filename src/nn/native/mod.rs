//! A plain-Rust f32 MLP for small networks (PPO's [64, 64] policy and value
//! nets): no dfdx, no tape, no per-op allocation cache.
//!
//! * Same public surface and parameter layout as [`Mlp`]: layer by layer, the
//!   weight `(out, in)` row-major, then the bias; one Adam buffer per tensor,
//!   so parameter vectors, checkpoints and [`Adam`] states are interchangeable.
//!   Initialisation is delegated to [`Mlp`]'s code, hence bit-identical.
//! * Matmuls are register-tiled loops over fixed-size arrays that LLVM
//!   vectorises (4 rows × 8 or 16 columns of accumulators, the left operand
//!   packed per row tile), with a dot-product kernel for narrow outputs
//!   (value heads). On x86-64 with AVX2+FMA (detected at run time) the same
//!   code is compiled 8-wide with fused multiply-adds; elsewhere it is the
//!   baseline SSE2/NEON build without fusion.
//! * Tanh is a rational approximation (max abs error < 1e-6 over all of f32,
//!   checked by the tests), branch-free and vectorised; its backward uses
//!   1 − y² of the forward output. Sigmoid uses the platform `expf`.
//!
//! Determinism: every sum runs in a fixed order on the caller's thread, so
//! results are bit-identical across calls and processes on one machine. The
//! FMA and the non-FMA builds round differently in the last bits (as dfdx's
//! gemm, which also dispatches on the CPU); tanh gives the same bits on both.

use super::{Activation, Adam, Mlp, MlpSpec, NnError};

mod isa;
use isa::*;
mod gemm;
use gemm::*;
mod activation;
pub use activation::*;
#[cfg(test)]
mod tests;

/// Outputs narrower than this use the dot-product kernel in the forward pass.
pub(in crate::nn) const NARROW: usize = 8;

/// The kernels, for the other plain-Rust network of this folder (the CFDE).
pub(in crate::nn) mod kernels {
    pub(in crate::nn) use super::activation::activate;
    pub(in crate::nn) use super::gemm::{column_sums, dot_rows, transpose, weight_grad, Gemm};
    pub(in crate::nn) use super::isa::Isa;
    pub(in crate::nn) use super::NARROW;
}

/// A fully-connected f32 network with runtime sizes, computed in plain Rust.
#[derive(Clone)]
pub struct NativeMlp {
    spec: MlpSpec,
    widths: Vec<usize>,
    /// `[w₀, b₀, w₁, b₁, …]`, each weight `(out, in)` row-major: the order of
    /// [`NativeMlp::params`] and the layout of the Adam moments.
    tensors: Vec<Vec<f32>>,
    /// Each layer's weight transposed, `(in, out)` row-major, kept in sync with `tensors`.
    wt: Vec<Vec<f32>>,
    isa: Isa,
}

impl std::fmt::Debug for NativeMlp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NativeMlp")
            .field("spec", &self.spec)
            .field("num_params", &self.num_params())
            .field("isa", &self.isa)
            .finish()
    }
}

impl NativeMlp {
    /// The same uniform init as [`Mlp::try_new`] (bit-identical parameters).
    pub fn try_new(spec: &MlpSpec, seed: u64) -> Result<NativeMlp, NnError> {
        NativeMlp::try_from_params(spec, &Mlp::try_new(spec, seed)?.params())
    }

    /// The same orthogonal init as [`Mlp::try_new_orthogonal`] (bit-identical parameters).
    pub fn try_new_orthogonal(
        spec: &MlpSpec,
        gains: &[f64],
        seed: u64,
    ) -> Result<NativeMlp, NnError> {
        let params = Mlp::try_new_orthogonal(spec, gains, seed)?.params();
        NativeMlp::try_from_params(spec, &params)
    }

    /// A network with the given flat parameters (the layout of [`Mlp::params`]).
    pub fn try_from_params(spec: &MlpSpec, params: &[f32]) -> Result<NativeMlp, NnError> {
        spec.validate()?;
        let widths = spec.widths();
        let mut tensors = Vec::with_capacity(2 * (widths.len() - 1));
        let mut wt = Vec::with_capacity(widths.len() - 1);
        for io in widths.windows(2) {
            tensors.push(vec![0.0; io[0] * io[1]]);
            tensors.push(vec![0.0; io[1]]);
            wt.push(vec![0.0; io[0] * io[1]]);
        }
        let mut net = NativeMlp {
            spec: spec.clone(),
            widths,
            tensors,
            wt,
            isa: Isa::detect(),
        };
        net.set_params(params)?;
        Ok(net)
    }

    /// The same network on this backend (parameters copied).
    pub fn from_mlp(mlp: &Mlp) -> NativeMlp {
        match NativeMlp::try_from_params(mlp.spec(), &mlp.params()) {
            Ok(n) => n,
            // An `Mlp` only exists for a valid spec and its own parameter count.
            Err(e) => unreachable!("NativeMlp::from_mlp: {e}"),
        }
    }

    /// The same network on the dfdx backend (parameters copied).
    pub fn to_mlp(&self) -> Mlp {
        let mut m = Mlp::new(&self.spec, 0);
        if let Err(e) = m.set_params(&self.params()) {
            unreachable!("NativeMlp::to_mlp: {e}");
        }
        m
    }

    /// The network's shape.
    pub fn spec(&self) -> &MlpSpec {
        &self.spec
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.spec.num_params()
    }

    /// All parameters, layer by layer: weight `(out, in)` row-major, then bias.
    pub fn params(&self) -> Vec<f32> {
        self.tensors.concat()
    }

    /// Inverse of [`NativeMlp::params`].
    pub fn set_params(&mut self, p: &[f32]) -> Result<(), NnError> {
        let expected = self.num_params();
        if p.len() != expected {
            return Err(NnError::ParamLength {
                expected,
                got: p.len(),
            });
        }
        let mut rest = p;
        for t in self.tensors.iter_mut() {
            let (head, tail) = rest.split_at(t.len());
            t.copy_from_slice(head);
            rest = tail;
        }
        self.sync_transposed();
        Ok(())
    }

    /// Runs the network on a row-major batch of `n` rows × `spec.input`;
    /// returns `n × spec.output`, row-major.
    ///
    /// # Panics
    /// If `x.len() != n * spec.input`.
    pub fn forward(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.check_len("x", x.len(), n, self.spec.input);
        if n == 0 {
            return Vec::new();
        }
        let mut h = self.layer_forward(0, x, n);
        for l in 1..self.n_layers() {
            h = self.layer_forward(l, &h, n);
        }
        h
    }

    /// One forward pass, then the gradient of `L = Σ_ij y_ij · g_ij` w.r.t. all
    /// parameters (flattened as [`NativeMlp::params`]), where `g = grad_of_output(y)`
    /// is computed by the caller from this very output. Returns `(y, grad)`; no update.
    ///
    /// # Panics
    /// If `x.len() != n * spec.input` or the closure returns a buffer whose
    /// length is not `n * spec.output`.
    pub fn forward_then_grad<F>(
        &self,
        x: &[f32],
        n: usize,
        grad_of_output: F,
    ) -> (Vec<f32>, Vec<f32>)
    where
        F: FnOnce(&[f32]) -> Vec<f32>,
    {
        self.check_len("x", x.len(), n, self.spec.input);
        let n_layers = self.n_layers();
        if n == 0 {
            let g = grad_of_output(&[]);
            self.check_len("grad_out", g.len(), 0, self.spec.output);
            return (Vec::new(), vec![0.0; self.num_params()]);
        }
        // acts[l] = output of layer l (after its activation).
        let mut acts: Vec<Vec<f32>> = Vec::with_capacity(n_layers);
        for l in 0..n_layers {
            let h = self.layer_forward(l, acts.last().map_or(x, |v| v.as_slice()), n);
            acts.push(h);
        }
        let y = acts[n_layers - 1].clone();
        let mut dy = grad_of_output(&y);
        self.check_len("grad_out", dy.len(), n, self.spec.output);

        let mut grad = vec![0.0f32; self.num_params()];
        let mut end = grad.len();
        for l in (0..n_layers).rev() {
            let (fan_in, out) = (self.widths[l], self.widths[l + 1]);
            // dy becomes dL/dz (pre-activation).
            act_backward(self.activation(l), &acts[l], &mut dy);
            let input: &[f32] = if l == 0 { x } else { &acts[l - 1] };
            let start = end - out * fan_in - out;
            let (gw, gb) = grad[start..end].split_at_mut(out * fan_in);
            end = start;
            column_sums(&dy, out, gb);
            weight_grad(self.isa, &dy, input, n, out, fan_in, gw);
            if l > 0 {
                // dX = dZ·W, (n × in).
                let mut dx = vec![0.0f32; n * fan_in];
                Gemm {
                    m: n,
                    k: out,
                    q: fan_in,
                    a: &dy,
                    rs: out,
                    ks: 1,
                    b: &self.tensors[2 * l],
                    bias: None,
                }
                .run(self.isa, &mut dx);
                dy = dx;
            }
        }
        (y, grad)
    }

    /// Gradient of `L = Σ_ij y_ij · grad_out_ij` w.r.t. all parameters; no update.
    ///
    /// # Panics
    /// On a length mismatch of `x` or `grad_out`.
    pub fn param_grad(&self, x: &[f32], n: usize, grad_out: &[f32]) -> Vec<f32> {
        self.forward_then_grad(x, n, |_| grad_out.to_vec()).1
    }

    /// One Adam step with a caller-supplied flat gradient, in the order of
    /// [`NativeMlp::params`] (the same moments layout as [`Mlp::apply_grad`]).
    ///
    /// # Panics
    /// If `opt` was used with a model of another layout.
    pub fn apply_grad(&mut self, grad: &[f32], opt: &mut Adam) -> Result<(), NnError> {
        let expected = self.num_params();
        if grad.len() != expected {
            return Err(NnError::ParamLength {
                expected,
                got: grad.len(),
            });
        }
        let mut rest = grad;
        let grads: Vec<Vec<f32>> = self
            .tensors
            .iter()
            .map(|t| {
                let (head, tail) = rest.split_at(t.len());
                rest = tail;
                head.to_vec()
            })
            .collect();
        opt.step(&mut self.tensors, &grads);
        self.sync_transposed();
        Ok(())
    }

    // ----- internals -----

    fn n_layers(&self) -> usize {
        self.widths.len() - 1
    }

    fn activation(&self, layer: usize) -> Activation {
        if layer + 1 == self.n_layers() {
            self.spec.output_activation
        } else {
            self.spec.hidden_activation
        }
    }

    fn check_len(&self, what: &str, len: usize, n: usize, width: usize) {
        assert_eq!(
            Some(len),
            n.checked_mul(width),
            "NativeMlp: `{what}` has length {len}, expected n ({n}) × {width}"
        );
    }

    fn sync_transposed(&mut self) {
        for (l, wt) in self.wt.iter_mut().enumerate() {
            let (fan_in, out) = (self.widths[l], self.widths[l + 1]);
            transpose(&self.tensors[2 * l], out, fan_in, wt);
        }
    }

    /// `act(h·Wᵀ + b)` for layer `l` on `n` rows.
    fn layer_forward(&self, l: usize, h: &[f32], n: usize) -> Vec<f32> {
        let (fan_in, out) = (self.widths[l], self.widths[l + 1]);
        let (w, b) = (&self.tensors[2 * l], &self.tensors[2 * l + 1]);
        let mut z = vec![0.0f32; n * out];
        if out < NARROW {
            dot_rows(self.isa, h, w, b, fan_in, &mut z);
        } else {
            Gemm {
                m: n,
                k: fan_in,
                q: out,
                a: h,
                rs: fan_in,
                ks: 1,
                b: &self.wt[l],
                bias: Some(b),
            }
            .run(self.isa, &mut z);
        }
        activate(self.isa, self.activation(l), &mut z);
        z
    }

    #[cfg(test)]
    pub(crate) fn with_portable_kernels(mut self) -> NativeMlp {
        self.isa = Isa::Portable;
        self
    }

    #[cfg(test)]
    pub(crate) fn uses_simd_kernels(&self) -> bool {
        self.isa != Isa::Portable
    }
}

// ---------- instruction-set dispatch ----------
