//! The dfdx-backed MLP. With `made.rs` (the CFDE), the only files that touch dfdx;
//! tensors have runtime (`usize`) shapes because layer sizes come from a YAML spec.

use dfdx::shapes::{Axes2, Axis, HasShape, Rank0};
use dfdx::tensor::{Cpu, Gradients, Merge, NoneTape, Tape, Tensor, TensorFromVec, Trace};
use dfdx::tensor_ops::{Backward, BroadcastTo, PermuteTo, SumTo, TryMatMul};
use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Activation, Adam, MlpSpec, NnError};

type Mat<T = NoneTape> = Tensor<(usize, usize), f32, Cpu, T>;
type Vector = Tensor<(usize,), f32, Cpu>;

#[derive(Clone)]
struct Layer {
    /// Shape `(out, in)`, like PyTorch / dfdx `Linear`.
    w: Mat,
    /// Shape `(out,)`.
    b: Vector,
}

/// A fully-connected network with runtime-sized layers.
///
/// Cloning is cheap (tensors are reference-counted; a clone is copied on first write).
#[derive(Clone)]
pub struct Mlp {
    spec: MlpSpec,
    dev: Cpu,
    layers: Vec<Layer>,
}

impl std::fmt::Debug for Mlp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mlp")
            .field("spec", &self.spec)
            .field("num_params", &self.num_params())
            .finish()
    }
}

/// Uniform sample in `[-bound, bound)` from 53 random bits. Written out by hand
/// (rather than `rand::distributions::Uniform`) so the stream is pinned by this
/// code and ChaCha8 alone, hence identical on every machine and rand release.
fn uniform(rng: &mut ChaCha8Rng, bound: f64) -> f32 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    ((2.0 * u - 1.0) * bound) as f32
}

fn activate<T: Tape<f32, Cpu>>(z: Mat<T>, act: Activation) -> Mat<T> {
    match act {
        Activation::Identity => z,
        Activation::Relu => z.relu(),
        Activation::Tanh => z.tanh(),
        Activation::Sigmoid => z.sigmoid(),
    }
}

/// dfdx's CPU matmul hands work to gemm, which forks into whatever rayon pool
/// the caller runs in (here: the sweep's pool, whose waiting workers would then
/// start other runs). Parallelism belongs across runs, so every matmul runs on
/// its caller's thread: gemm threads only above this threshold of work.
pub(super) fn single_threaded_matmul() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| gemm_common::gemm::set_threading_threshold(usize::MAX));
}

impl Mlp {
    /// Deterministic init from `seed`: every weight and bias of a layer is drawn
    /// from U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (PyTorch's default `Linear` init),
    /// layer by layer, weights before biases, from one ChaCha8 stream.
    ///
    /// # Panics
    /// If the spec has a zero width; use [`Mlp::try_new`] for specs read from files.
    pub fn new(spec: &MlpSpec, seed: u64) -> Mlp {
        match Mlp::try_new(spec, seed) {
            Ok(m) => m,
            Err(e) => panic!("Mlp::new: {e}"),
        }
    }

    /// Like [`Mlp::new`] but returns an error for an invalid spec.
    pub fn try_new(spec: &MlpSpec, seed: u64) -> Result<Mlp, NnError> {
        spec.validate()?;
        single_threaded_matmul();
        let dev = Cpu::default();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let widths = spec.widths();
        let layers = widths
            .windows(2)
            .map(|io| {
                let (fan_in, out) = (io[0], io[1]);
                let bound = 1.0 / (fan_in as f64).sqrt();
                let w: Vec<f32> = (0..out * fan_in)
                    .map(|_| uniform(&mut rng, bound))
                    .collect();
                let b: Vec<f32> = (0..out).map(|_| uniform(&mut rng, bound)).collect();
                Layer {
                    w: dev.tensor_from_vec(w, (out, fan_in)),
                    b: dev.tensor_from_vec(b, (out,)),
                }
            })
            .collect();
        Ok(Mlp {
            spec: spec.clone(),
            dev,
            layers,
        })
    }

    /// The network's shape.
    pub fn spec(&self) -> &MlpSpec {
        &self.spec
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.spec.num_params()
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
        let x = self.dev.tensor_from_vec(x.to_vec(), (n, self.spec.input));
        self.forward_t(x).as_vec()
    }

    /// [`Mlp::forward`] on the one-hot rows e_0, …, e_{input−1} (a table
    /// over every cell of a map, in order), without building them: the first
    /// layer's pre-activation for e_i is column i of its weight plus its bias,
    /// exactly what the matmul with the identity gives. Memory and work are
    /// `input × width` instead of `input²× width`.
    pub fn forward_one_hot(&self) -> Vec<f32> {
        self.forward_one_hot_t(self.layers[0].w.clone()).as_vec()
    }

    /// [`Mlp::backward_step`] on the one-hot rows of [`Mlp::forward_one_hot`]
    /// (`grad_out` is `input × output`). Returns `y`.
    pub fn backward_step_one_hot(&mut self, grad_out: &[f32], opt: &mut Adam) -> Vec<f32> {
        let n = self.spec.input;
        self.check_len("grad_out", grad_out.len(), n, self.spec.output);
        let y = self.forward_one_hot_t(self.layers[0].w.clone().traced(Gradients::leaky()));
        let y_vals = y.as_vec();
        let g = self
            .dev
            .tensor_from_vec(grad_out.to_vec(), (n, self.spec.output));
        let grads = (y * g).sum::<Rank0, _>().backward();
        let per_tensor: Vec<Vec<f32>> = self
            .layers
            .iter()
            .flat_map(|l| [grads.get(&l.w).as_vec(), grads.get(&l.b).as_vec()])
            .collect();
        self.apply_tensor_grads(&per_tensor, opt);
        y_vals
    }

    /// Backpropagates the caller's `dL/dy` (`grad_out`, same layout as the output)
    /// through the network, i.e. takes the gradient of `L = Σ_ij y_ij · grad_out_ij`,
    /// then applies one Adam step. Returns `y` from the taped forward pass.
    ///
    /// # Panics
    /// On a length mismatch of `x` or `grad_out`, or if `opt` was used with another model.
    pub fn backward_step(
        &mut self,
        x: &[f32],
        n: usize,
        grad_out: &[f32],
        opt: &mut Adam,
    ) -> Vec<f32> {
        let (y, grads) = self.grads(x, n, grad_out);
        self.apply_tensor_grads(&grads, opt);
        y
    }

    /// Gradient of `L = Σ_ij y_ij · grad_out_ij` w.r.t. all parameters, flattened
    /// in the order of [`Mlp::params`]; no update.
    ///
    /// # Panics
    /// On a length mismatch of `x` or `grad_out`.
    pub fn param_grad(&self, x: &[f32], n: usize, grad_out: &[f32]) -> Vec<f32> {
        self.grads(x, n, grad_out).1.concat()
    }

    /// Like [`Mlp::param_grad`] but also returns the forward output `y`.
    pub fn forward_and_grad(&self, x: &[f32], n: usize, grad_out: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let (y, g) = self.grads(x, n, grad_out);
        (y, g.concat())
    }

    /// One taped forward pass, then the gradient of `L = Σ_ij y_ij · g_ij` w.r.t.
    /// all parameters (flattened as [`Mlp::params`]), where `g = grad_of_output(y)`
    /// is computed by the caller from this very output (a loss written in plain
    /// Rust: `g = dL/dy`). Saves the second forward pass of
    /// `forward` + `param_grad`. Returns `(y, grad)`; no update.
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
        if n == 0 {
            let g = grad_of_output(&[]);
            self.check_len("grad_out", g.len(), 0, self.spec.output);
            return (Vec::new(), vec![0.0; self.num_params()]);
        }
        let xt = self.dev.tensor_from_vec(x.to_vec(), (n, self.spec.input));
        let y = self.forward_t(xt.traced(Gradients::leaky()));
        let y_vals = y.as_vec();
        let g = grad_of_output(&y_vals);
        self.check_len("grad_out", g.len(), n, self.spec.output);
        let g = self.dev.tensor_from_vec(g, (n, self.spec.output));
        let loss = (y * g).sum::<Rank0, _>();
        let grads = loss.backward();
        let mut flat = Vec::with_capacity(self.num_params());
        for l in &self.layers {
            flat.extend_from_slice(&grads.get(&l.w).as_vec());
            flat.extend_from_slice(&grads.get(&l.b).as_vec());
        }
        (y_vals, flat)
    }

    /// One Adam step with a caller-supplied flat gradient (e.g. accumulated from
    /// several [`Mlp::param_grad`] calls), in the order of [`Mlp::params`].
    pub fn apply_grad(&mut self, grad: &[f32], opt: &mut Adam) -> Result<(), NnError> {
        let grads = self.split_flat(grad)?;
        self.apply_tensor_grads(&grads, opt);
        Ok(())
    }

    /// All parameters, layer by layer: weight `(out, in)` row-major, then bias.
    pub fn params(&self) -> Vec<f32> {
        self.tensor_params().concat()
    }

    /// Inverse of [`Mlp::params`].
    pub fn set_params(&mut self, p: &[f32]) -> Result<(), NnError> {
        let parts = self.split_flat(p)?;
        self.set_tensor_params(&parts);
        Ok(())
    }

    // ----- internals -----

    fn check_len(&self, what: &str, len: usize, n: usize, width: usize) {
        assert_eq!(
            Some(len),
            n.checked_mul(width),
            "Mlp: `{what}` has length {len}, expected n ({n}) × {width}"
        );
    }

    /// The one-hot forward pass, its tape starting at the first weight (so
    /// that every parameter gets its gradient and no input gradient is made).
    /// `w0` is the first layer's weight, on the tape to record.
    fn forward_one_hot_t<T: Tape<f32, Cpu> + Merge<NoneTape>>(&self, w0: Mat<T>) -> Mat<T> {
        let n = self.spec.input;
        let l = &self.layers[0];
        let out = l.b.shape().0;
        let wt = w0.permute::<(usize, usize), Axes2<1, 0>>();
        let b =
            l.b.clone()
                .broadcast_like::<(usize, usize), Axis<0>>(&(n, out));
        let act = if self.layers.len() == 1 {
            self.spec.output_activation
        } else {
            self.spec.hidden_activation
        };
        self.forward_from(activate(wt + b, act), 1)
    }

    /// Forward pass on any tape: `NoneTape` for inference, `OwnedTape` for training.
    fn forward_t<T: Tape<f32, Cpu> + Merge<NoneTape>>(&self, x: Mat<T>) -> Mat<T> {
        self.forward_from(x, 0)
    }

    /// The layers from `first` on, applied to `x`.
    fn forward_from<T: Tape<f32, Cpu> + Merge<NoneTape>>(&self, x: Mat<T>, first: usize) -> Mat<T> {
        let n = x.shape().0;
        let last = self.layers.len() - 1;
        let mut h = x;
        for (i, l) in self.layers.iter().enumerate().skip(first) {
            let out = l.b.shape().0;
            // Transposed view of W: gemm reads it through strides, no copy.
            let wt = l.w.clone().permute::<(usize, usize), Axes2<1, 0>>();
            let b =
                l.b.clone()
                    .broadcast_like::<(usize, usize), Axis<0>>(&(n, out));
            let z = h.matmul(wt) + b;
            let act = if i == last {
                self.spec.output_activation
            } else {
                self.spec.hidden_activation
            };
            h = activate(z, act);
        }
        h
    }

    /// Taped forward + backward. Returns `y` and one gradient buffer per parameter tensor.
    fn grads(&self, x: &[f32], n: usize, grad_out: &[f32]) -> (Vec<f32>, Vec<Vec<f32>>) {
        self.check_len("x", x.len(), n, self.spec.input);
        self.check_len("grad_out", grad_out.len(), n, self.spec.output);
        if n == 0 {
            let zeros = self.tensor_params().into_iter().map(|p| vec![0.0; p.len()]);
            return (Vec::new(), zeros.collect());
        }
        // A fresh leaky tape per call: it keeps every gradient (dfdx exposes no
        // public way to name leaves), but it is dropped at the end of this call,
        // so nothing accumulates between calls.
        let x = self.dev.tensor_from_vec(x.to_vec(), (n, self.spec.input));
        let y = self.forward_t(x.traced(Gradients::leaky()));
        let y_vals = y.as_vec();
        let g = self
            .dev
            .tensor_from_vec(grad_out.to_vec(), (n, self.spec.output));
        let loss = (y * g).sum::<Rank0, _>();
        let grads = loss.backward();

        let per_tensor = self
            .layers
            .iter()
            .flat_map(|l| [grads.get(&l.w).as_vec(), grads.get(&l.b).as_vec()])
            .collect();
        (y_vals, per_tensor)
    }

    fn tensor_params(&self) -> Vec<Vec<f32>> {
        self.layers
            .iter()
            .flat_map(|l| [l.w.as_vec(), l.b.as_vec()])
            .collect()
    }

    fn set_tensor_params(&mut self, parts: &[Vec<f32>]) {
        for (l, pair) in self.layers.iter_mut().zip(parts.chunks_exact(2)) {
            l.w.copy_from(&pair[0]);
            l.b.copy_from(&pair[1]);
        }
    }

    /// Splits a flat vector into per-tensor buffers, checking the total length.
    fn split_flat(&self, flat: &[f32]) -> Result<Vec<Vec<f32>>, NnError> {
        let expected = self.num_params();
        if flat.len() != expected {
            return Err(NnError::ParamLength {
                expected,
                got: flat.len(),
            });
        }
        let mut rest = flat;
        let mut parts = Vec::with_capacity(2 * self.layers.len());
        for l in &self.layers {
            let (out, fan_in) = *l.w.shape();
            for len in [out * fan_in, l.b.shape().0] {
                let (head, tail) = rest.split_at(len);
                parts.push(head.to_vec());
                rest = tail;
            }
        }
        Ok(parts)
    }

    fn apply_tensor_grads(&mut self, grads: &[Vec<f32>], opt: &mut Adam) {
        let mut params = self.tensor_params();
        opt.step(&mut params, grads);
        self.set_tensor_params(&params);
    }
}
