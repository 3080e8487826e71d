//! Conditional Flow-based Density Estimator (CFDE, MMICRL §4.1): a conditional
//! masked autoregressive flow built from stacked MADE blocks (Germain et al.
//! 2015), on dfdx with runtime (`usize`) shapes. Besides `backend.rs`, this is
//! the only file that touches dfdx; the public API speaks plain Rust.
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
//! Masks (constant tensors, multiplied into the weights inside the taped
//! forward, so masked entries never influence the output and get zero
//! gradient): inputs have degrees `1..=D`; hidden unit `k` of every hidden layer
//! has degree `(k mod (D−1)) + 1` (`0` when `D = 1`); a hidden weight `[k, j]`
//! is kept iff `deg(k) ≥ deg(j)`, an output weight `[i, k]` iff `i + 1 > deg(k)`.

use dfdx::shapes::{Axes2, Axis, HasShape, Rank0};
use dfdx::tensor::{
    Cpu, Gradients, NoneTape, PutTape, SplitTape, Tape, Tensor, TensorFromVec, Trace,
};
use dfdx::tensor_ops::{Backward, BroadcastTo, PermuteTo, SumTo, TryMatMul};
use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::backend::single_threaded_matmul;
use super::{Adam, NnError};

/// Bound on every log-scale a_i: scales lie in [e^-8, e^8] ≈ [3e-4, 3e3], far
/// wider than the data needs, and exp(−a) can no longer overflow.
pub const A_MAX: f32 = 8.0;

type Mat<T = NoneTape> = Tensor<(usize, usize), f32, Cpu, T>;
type Vector<T = NoneTape> = Tensor<(usize,), f32, Cpu, T>;

/// Initial weights and biases of the two output heads are drawn from
/// U(−HEAD_INIT, HEAD_INIT), so the initial flow is close to the identity.
const HEAD_INIT: f64 = 1e-2;

/// `0.5 · ln(2π)`.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Shape of a [`Cfde`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CfdeSpec {
    /// Dimension `D` of the modelled variable `x`.
    pub dim: usize,
    /// Number of codes (agent types) `z` conditions on.
    pub n_codes: usize,
    /// Hidden widths of every MADE block, e.g. `[64, 64]`.
    pub hidden: Vec<usize>,
    /// Number of stacked MADE blocks, e.g. `3`.
    pub blocks: usize,
}

impl CfdeSpec {
    /// Rejects specs that would give empty tensors.
    pub fn validate(&self) -> Result<(), NnError> {
        let bad = |what: String| Err(NnError::InvalidSpec(what));
        if self.dim == 0 {
            return bad("cfde: dim must be >= 1".into());
        }
        if self.n_codes == 0 {
            return bad("cfde: n_codes must be >= 1".into());
        }
        if self.blocks == 0 {
            return bad("cfde: blocks must be >= 1".into());
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad(format!(
                "cfde: hidden must be non-empty with every width > 0, got {:?}",
                self.hidden
            ));
        }
        Ok(())
    }

    /// Number of scalar parameters (masked weight entries included: they are
    /// stored, but never used).
    pub fn num_params(&self) -> usize {
        self.blocks * self.block_tensor_lens().iter().sum::<usize>()
    }

    /// Lengths of one block's parameter tensors, in [`Cfde::params`] order.
    fn block_tensor_lens(&self) -> Vec<usize> {
        let (d, h) = (self.dim, &self.hidden);
        let mut lens = Vec::with_capacity(2 * h.len() + 5);
        let Some(&h0) = h.first() else {
            return lens;
        };
        lens.extend([h0 * d, h0, h0 * self.n_codes]);
        for w in h.windows(2) {
            lens.extend([w[1] * w[0], w[1]]);
        }
        let hl = *h.last().unwrap_or(&0);
        lens.extend([d * hl, d, d * hl, d]);
        lens
    }
}

/// Parameters of one MADE block.
#[derive(Clone)]
struct Block {
    /// `(hidden[0], D)` input weight (masked by `masks[0]`).
    w1: Mat,
    /// `(hidden[0],)`.
    b1: Vector,
    /// `(hidden[0], n_codes)` code weight, unmasked and bias-free.
    c: Mat,
    /// Further hidden layers `l ≥ 1`: weight `(hidden[l], hidden[l-1])` (masked by
    /// `masks[l]`) and bias `(hidden[l],)`.
    hidden: Vec<(Mat, Vector)>,
    /// Mean head `(D, hidden_last)` and bias `(D,)`.
    wm: Mat,
    bm: Vector,
    /// Log-scale head `(D, hidden_last)` and bias `(D,)`.
    wa: Mat,
    ba: Vector,
}

impl Block {
    fn parts(&self) -> Vec<Vec<f32>> {
        let mut v = vec![self.w1.as_vec(), self.b1.as_vec(), self.c.as_vec()];
        for (w, b) in &self.hidden {
            v.push(w.as_vec());
            v.push(b.as_vec());
        }
        v.extend([
            self.wm.as_vec(),
            self.bm.as_vec(),
            self.wa.as_vec(),
            self.ba.as_vec(),
        ]);
        v
    }

    fn grad_parts(&self, g: &Gradients<f32, Cpu>) -> Vec<Vec<f32>> {
        let mut v = vec![
            g.get(&self.w1).as_vec(),
            g.get(&self.b1).as_vec(),
            g.get(&self.c).as_vec(),
        ];
        for (w, b) in &self.hidden {
            v.push(g.get(w).as_vec());
            v.push(g.get(b).as_vec());
        }
        v.extend([
            g.get(&self.wm).as_vec(),
            g.get(&self.bm).as_vec(),
            g.get(&self.wa).as_vec(),
            g.get(&self.ba).as_vec(),
        ]);
        v
    }

    /// Copies the block's tensors from `parts` (in [`Block::parts`] order).
    fn set_parts<'a>(&mut self, parts: &mut impl Iterator<Item = &'a [f32]>) {
        let mut next = || parts.next().expect("Cfde: parameter parts exhausted");
        self.w1.copy_from(next());
        self.b1.copy_from(next());
        self.c.copy_from(next());
        for (w, b) in &mut self.hidden {
            w.copy_from(next());
            b.copy_from(next());
        }
        self.wm.copy_from(next());
        self.bm.copy_from(next());
        self.wa.copy_from(next());
        self.ba.copy_from(next());
    }
}

/// Conditional masked autoregressive flow `p(x | z)` over `x ∈ R^dim`,
/// `z ∈ {0, …, n_codes−1}`.
///
/// Cloning is cheap (tensors are reference-counted; a clone is copied on first write).
#[derive(Clone)]
pub struct Cfde {
    spec: CfdeSpec,
    dev: Cpu,
    blocks: Vec<Block>,
    /// Hidden masks, shared by all blocks: `masks[0]` is `(hidden[0], D)`,
    /// `masks[l]` is `(hidden[l], hidden[l-1])`.
    masks: Vec<Mat>,
    /// Output mask `(D, hidden_last)`, shared by both heads of every block.
    out_mask: Mat,
    /// `(D, D)` anti-identity: `u.matmul(rev)` reverses the columns of `u`.
    rev: Mat,
}

impl std::fmt::Debug for Cfde {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cfde")
            .field("spec", &self.spec)
            .field("num_params", &self.num_params())
            .finish()
    }
}

/// Uniform sample in `[-bound, bound)` from 53 random bits (same mapping as
/// `backend.rs`, so the stream is pinned by this code and ChaCha8 alone).
fn uniform(rng: &mut ChaCha8Rng, bound: f64) -> f32 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    ((2.0 * u - 1.0) * bound) as f32
}

/// MADE degree of hidden unit `k` for input dimension `d`.
fn hidden_degree(k: usize, d: usize) -> usize {
    if d >= 2 {
        k % (d - 1) + 1
    } else {
        0
    }
}

/// Moves the tape of `h` onto `w ⊙ mask` (so the masking is recorded and the
/// weight's gradient is masked too), then back onto `h`. Returns `h` and the
/// tape-free masked weight.
fn masked<T: Tape<f32, Cpu>>(h: Mat<T>, w: &Mat, mask: &Mat) -> (Mat<T>, Mat) {
    let (h, tape) = h.split_tape();
    let (wm, tape) = (w.clone().put_tape(tape) * mask.clone()).split_tape();
    (h.put_tape(tape), wm)
}

/// `h · wᵀ + b` (b broadcast over rows); `w` is `(out, in)`.
fn affine<T: Tape<f32, Cpu>>(h: Mat<T>, w: Mat, b: &Vector) -> Mat<T> {
    let n = h.shape().0;
    let out = b.shape().0;
    // Transposed view of W: gemm reads it through strides, no copy.
    let wt = w.permute::<(usize, usize), Axes2<1, 0>>();
    let b = b
        .clone()
        .broadcast_like::<(usize, usize), Axis<0>>(&(n, out));
    h.matmul(wt) + b
}

impl Cfde {
    /// Deterministic init from `seed`, one ChaCha8 stream, tensors in
    /// [`Cfde::params`] order: every hidden weight and bias from
    /// U(±1/sqrt(fan_in)) (PyTorch's default `Linear` init; `fan_in` excludes
    /// the code), the code matrix `C` from U(±1/sqrt(n_codes)), both output heads'
    /// weights and biases from U(±1e-2) so the initial flow is close to the
    /// identity. Masked weight entries are stored as 0.
    pub fn new(spec: &CfdeSpec, seed: u64) -> Result<Cfde, NnError> {
        spec.validate()?;
        single_threaded_matmul();
        let dev = Cpu::default();
        let d = spec.dim;
        let hidden = &spec.hidden;
        let hl = *hidden.last().expect("validated: hidden non-empty");

        // Masks (as f32 0/1 buffers first, so init can zero masked entries).
        let mut mask_bufs: Vec<(Vec<f32>, (usize, usize))> = Vec::new();
        let in_deg: Vec<usize> = (1..=d).collect();
        let mut prev_deg = in_deg;
        for &h in hidden {
            let deg: Vec<usize> = (0..h).map(|k| hidden_degree(k, d)).collect();
            let buf = (0..h)
                .flat_map(|k| {
                    let dk = deg[k];
                    prev_deg.iter().map(move |&pj| (dk >= pj) as u8 as f32)
                })
                .collect();
            mask_bufs.push((buf, (h, prev_deg.len())));
            prev_deg = deg;
        }
        let out_buf: Vec<f32> = (0..d)
            .flat_map(|i| prev_deg.iter().map(move |&mk| (i + 1 > mk) as u8 as f32))
            .collect();

        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |len: usize, bound: f64, mask: Option<&[f32]>| -> Vec<f32> {
            let mut v: Vec<f32> = (0..len).map(|_| uniform(&mut rng, bound)).collect();
            if let Some(m) = mask {
                v.iter_mut().zip(m).for_each(|(w, &m)| *w *= m);
            }
            v
        };
        let inv_sqrt = |n: usize| 1.0 / (n as f64).sqrt();
        let blocks = (0..spec.blocks)
            .map(|_| {
                let h0 = hidden[0];
                let w1 = draw(h0 * d, inv_sqrt(d), Some(&mask_bufs[0].0));
                let b1 = draw(h0, inv_sqrt(d), None);
                let c = draw(h0 * spec.n_codes, inv_sqrt(spec.n_codes), None);
                let mut layers = Vec::with_capacity(hidden.len() - 1);
                for l in 1..hidden.len() {
                    let (out, fan_in) = (hidden[l], hidden[l - 1]);
                    let w = draw(out * fan_in, inv_sqrt(fan_in), Some(&mask_bufs[l].0));
                    let b = draw(out, inv_sqrt(fan_in), None);
                    layers.push((
                        dev.tensor_from_vec(w, (out, fan_in)),
                        dev.tensor_from_vec(b, (out,)),
                    ));
                }
                let wm = draw(d * hl, HEAD_INIT, Some(&out_buf));
                let bm = draw(d, HEAD_INIT, None);
                let wa = draw(d * hl, HEAD_INIT, Some(&out_buf));
                let ba = draw(d, HEAD_INIT, None);
                Block {
                    w1: dev.tensor_from_vec(w1, (h0, d)),
                    b1: dev.tensor_from_vec(b1, (h0,)),
                    c: dev.tensor_from_vec(c, (h0, spec.n_codes)),
                    hidden: layers,
                    wm: dev.tensor_from_vec(wm, (d, hl)),
                    bm: dev.tensor_from_vec(bm, (d,)),
                    wa: dev.tensor_from_vec(wa, (d, hl)),
                    ba: dev.tensor_from_vec(ba, (d,)),
                }
            })
            .collect();

        let masks = mask_bufs
            .into_iter()
            .map(|(buf, shape)| dev.tensor_from_vec(buf, shape))
            .collect();
        let out_mask = dev.tensor_from_vec(out_buf, (d, hl));
        let rev_buf = (0..d * d)
            .map(|k| (k / d + k % d == d - 1) as u8 as f32)
            .collect();
        let rev = dev.tensor_from_vec(rev_buf, (d, d));
        Ok(Cfde {
            spec: spec.clone(),
            dev,
            blocks,
            masks,
            out_mask,
            rev,
        })
    }

    pub fn spec(&self) -> &CfdeSpec {
        &self.spec
    }

    pub fn num_params(&self) -> usize {
        self.spec.num_params()
    }

    /// `log p(x_r | codes[r])` for each of the `n` rows of `x` (row-major `n × dim`).
    ///
    /// # Panics
    /// If `x.len() != n · dim`, `codes.len() != n` or a code is `≥ n_codes`.
    pub fn log_prob(&self, x: &[f32], codes: &[usize], n: usize) -> Vec<f32> {
        self.check_inputs(x, codes, n);
        if n == 0 {
            return Vec::new();
        }
        let xt = self.dev.tensor_from_vec(x.to_vec(), (n, self.spec.dim));
        self.log_prob_t(xt, &self.one_hot(codes)).as_vec()
    }

    /// `n × n_codes` row-major: entry `[r, k]` is `log p(x_r | k)`; one batched
    /// pass over `n · n_codes` rows.
    ///
    /// # Panics
    /// If `x.len() != n · dim`.
    pub fn log_prob_all(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.check_x(x, n);
        if n == 0 {
            return Vec::new();
        }
        let (d, k) = (self.spec.dim, self.spec.n_codes);
        // Row r·k + c is x_r with code c, so the output is already n × k row-major.
        let mut xs = Vec::with_capacity(n * k * d);
        let mut codes = Vec::with_capacity(n * k);
        for row in x.chunks_exact(d) {
            for c in 0..k {
                xs.extend_from_slice(row);
                codes.push(c);
            }
        }
        let xt = self.dev.tensor_from_vec(xs, (n * k, d));
        self.log_prob_t(xt, &self.one_hot(&codes)).as_vec()
    }

    /// One Adam step on the mean negative log-likelihood of the batch; returns
    /// that NLL (computed before the step). `n == 0` returns 0 and takes no step.
    ///
    /// # Panics
    /// On bad input lengths or codes (see [`Cfde::log_prob`]), or if `opt` was
    /// used with another model.
    pub fn train_step(&mut self, x: &[f32], codes: &[usize], n: usize, opt: &mut Adam) -> f32 {
        self.check_inputs(x, codes, n);
        if n == 0 {
            return 0.0;
        }
        let (nll, grads) = self.grads(x, codes, None, n);
        self.apply(&grads, opt);
        nll
    }

    /// Like [`Cfde::train_step`] but on the weighted NLL `−Σ_r w_r log p(x_r | codes[r])`,
    /// with the weights used as given (not renormalised): pass frequencies that
    /// sum to 1 for a weighted mean (`w_r = 1/n` is `train_step` up to rounding).
    /// Returns that loss before the step; `n == 0` returns 0 and takes no step.
    ///
    /// # Panics
    /// As [`Cfde::train_step`], and if `weights.len() != n`.
    pub fn train_step_weighted(
        &mut self,
        x: &[f32],
        codes: &[usize],
        weights: &[f32],
        n: usize,
        opt: &mut Adam,
    ) -> f32 {
        self.check_inputs(x, codes, n);
        assert_eq!(
            weights.len(),
            n,
            "Cfde: `weights` has length {}, expected n ({n})",
            weights.len()
        );
        if n == 0 {
            return 0.0;
        }
        let (nll, grads) = self.grads(x, codes, Some(weights), n);
        self.apply(&grads, opt);
        nll
    }

    /// Mean NLL of the batch and its gradient w.r.t. all parameters, flattened
    /// in [`Cfde::params`] order (masked weight entries get exactly 0).
    /// `n == 0` gives `(0, zeros)`.
    ///
    /// # Panics
    /// On bad input lengths or codes (see [`Cfde::log_prob`]).
    pub fn nll_grad(&self, x: &[f32], codes: &[usize], n: usize) -> (f32, Vec<f32>) {
        self.check_inputs(x, codes, n);
        if n == 0 {
            return (0.0, vec![0.0; self.num_params()]);
        }
        let (nll, g) = self.grads(x, codes, None, n);
        (nll, g.concat())
    }

    /// Jacobian of block `block`'s MADE outputs w.r.t. its input, at the single
    /// point `x` (length `dim`) with code `code`: returns `(dm, da)`, each
    /// `dim × dim` row-major `[output i][input j]`.
    ///
    /// Exact, by dfdx autograd: `x` is replicated into `2·dim` rows, the loss is
    /// `Σ_i m[i, i] + Σ_i a[dim+i, i]` (rows are independent), and row `r` of
    /// the traced input's gradient is then `∂m_r/∂x` (`r < dim`) or
    /// `∂a_{r−dim}/∂x`.
    ///
    /// # Panics
    /// If `block ≥ blocks`, `x.len() != dim` or `code ≥ n_codes`.
    pub fn made_jacobian(&self, block: usize, x: &[f32], code: usize) -> (Vec<f32>, Vec<f32>) {
        let d = self.spec.dim;
        assert!(
            block < self.blocks.len(),
            "Cfde::made_jacobian: block {block} out of range (blocks = {})",
            self.blocks.len()
        );
        self.check_inputs(x, &[code], 1);
        let rows = 2 * d;
        let xs: Vec<f32> = (0..rows).flat_map(|_| x.iter().copied()).collect();
        let xt = self.dev.tensor_from_vec(xs, (rows, d));
        let z = self.one_hot(&vec![code; rows]);
        let (m, a) = self.made_t(
            &self.blocks[block],
            xt.clone().traced(Gradients::leaky()),
            &z,
        );
        let sel = |offset: usize| {
            let buf = (0..rows * d)
                .map(|k| (k / d == k % d + offset) as u8 as f32)
                .collect();
            self.dev.tensor_from_vec(buf, (rows, d))
        };
        let loss = (m * sel(0)).sum::<Rank0, _>() + (a * sel(d)).sum::<Rank0, _>();
        let g = loss.backward().get(&xt).as_vec();
        let (dm, da) = g.split_at(d * d);
        (dm.to_vec(), da.to_vec())
    }

    /// All parameters, block by block. Within a block (hidden widths `H_0..H_L`,
    /// `H = H_L`, `D = dim`, `K = n_codes`), row-major `(out, in)` weights:
    ///
    /// 1. `W_1` `(H_0, D)`, 2. `b_1` `(H_0)`, 3. `C` `(H_0, K)`,
    /// 4. for each further hidden layer `l = 1..=L`: `W` `(H_l, H_{l-1})`, then `b` `(H_l)`,
    /// 5. `W_m` `(D, H)`, 6. `b_m` `(D)`, 7. `W_a` `(D, H)`, 8. `b_a` `(D)`.
    ///
    /// Masked entries of `W_1`, `W`, `W_m`, `W_a` are stored but ignored.
    pub fn params(&self) -> Vec<f32> {
        self.tensor_params().concat()
    }

    /// Inverse of [`Cfde::params`]; a wrong length is an error and changes nothing.
    pub fn set_params(&mut self, p: &[f32]) -> Result<(), NnError> {
        let parts = self.split_flat(p)?;
        self.set_tensor_params(&parts);
        Ok(())
    }

    // ----- internals -----

    fn check_x(&self, x: &[f32], n: usize) {
        let d = self.spec.dim;
        assert_eq!(
            Some(x.len()),
            n.checked_mul(d),
            "Cfde: `x` has length {}, expected n ({n}) × dim ({d})",
            x.len()
        );
    }

    fn check_inputs(&self, x: &[f32], codes: &[usize], n: usize) {
        self.check_x(x, n);
        assert_eq!(
            codes.len(),
            n,
            "Cfde: `codes` has length {}, expected n ({n})",
            codes.len()
        );
        let k = self.spec.n_codes;
        if let Some(bad) = codes.iter().find(|&&c| c >= k) {
            panic!("Cfde: code {bad} out of range (n_codes = {k})");
        }
    }

    /// `(n, n_codes)` one-hot matrix of `codes`.
    fn one_hot(&self, codes: &[usize]) -> Mat {
        let k = self.spec.n_codes;
        let mut buf = vec![0.0f32; codes.len() * k];
        for (r, &c) in codes.iter().enumerate() {
            buf[r * k + c] = 1.0;
        }
        self.dev.tensor_from_vec(buf, (codes.len(), k))
    }

    /// One MADE block: `(m, a)`, each `(n, D)`; `a` clamped to `[-A_MAX, A_MAX]`.
    fn made_t<T: Tape<f32, Cpu>>(&self, blk: &Block, x: Mat<T>, z: &Mat) -> (Mat<T>, Mat<T>) {
        // Code term C z (as rows: z · Cᵀ), carrying x's tape so C gets a gradient.
        let (x, tape) = x.split_tape();
        let ct = blk.c.clone().permute::<(usize, usize), Axes2<1, 0>>();
        let (cz, tape) = z.clone().put_tape(tape).matmul(ct).split_tape();
        let x = x.put_tape(tape);

        let (x, w1) = masked(x, &blk.w1, &self.masks[0]);
        let mut h = (affine(x, w1, &blk.b1) + cz).relu();
        for (l, (w, b)) in blk.hidden.iter().enumerate() {
            let (hh, wm) = masked(h, w, &self.masks[l + 1]);
            h = affine(hh, wm, b).relu();
        }
        let h2 = h.retaped::<T>();
        let (h, wm) = masked(h, &blk.wm, &self.out_mask);
        let m = affine(h, wm, &blk.bm);
        let (h2, wa) = masked(h2, &blk.wa, &self.out_mask);
        // Log-scales are clamped to ±A_MAX: an unbounded a lets exp(−a)
        // overflow on points far from the data (NaN likelihoods in training).
        // Written with ReLUs, a − relu(a − A) + relu(−a − A), whose gradient
        // is 1 inside the bound and 0 outside.
        let a = affine(h2, wa, &blk.ba);
        let over = (a.retaped::<T>() - A_MAX).relu();
        let under = (a.retaped::<T>().negate() - A_MAX).relu();
        let a = a - over + under;
        (m, a)
    }

    /// `log p(x_r | z_r)` per row, on any tape.
    fn log_prob_t<T: Tape<f32, Cpu>>(&self, x: Mat<T>, z: &Mat) -> Vector<T> {
        let n = x.shape().0;
        let d = self.spec.dim;
        let last = self.blocks.len() - 1;
        let mut u = x;
        let mut sum_a: Option<Vector<T>> = None;
        for (b, blk) in self.blocks.iter().enumerate() {
            let x_in = u.retaped::<T>();
            let (m, a) = self.made_t(blk, u, z);
            let a_row = a.retaped::<T>().sum::<(usize,), Axis<1>>();
            sum_a = Some(match sum_a {
                None => a_row,
                Some(s) => s + a_row,
            });
            let out = (x_in - m) * a.negate().exp();
            u = if b == last {
                out
            } else {
                out.matmul(self.rev.clone())
            };
        }
        let sq = u.square().sum::<(usize,), Axis<1>>();
        let sum_a = sum_a.expect("blocks >= 1");
        let log_base = sq * -0.5f32 + (-(d as f64) * HALF_LN_2PI) as f32;
        debug_assert_eq!(log_base.shape().0, n);
        log_base - sum_a
    }

    /// Taped NLL + backward; one gradient buffer per parameter tensor. The loss
    /// is the mean NLL, or `−Σ w_r log p_r` with `weights`.
    fn grads(
        &self,
        x: &[f32],
        codes: &[usize],
        weights: Option<&[f32]>,
        n: usize,
    ) -> (f32, Vec<Vec<f32>>) {
        // A fresh leaky tape per call (dropped at the end), as in backend.rs.
        let xt = self.dev.tensor_from_vec(x.to_vec(), (n, self.spec.dim));
        let lp = self.log_prob_t(xt.traced(Gradients::leaky()), &self.one_hot(codes));
        let loss = match weights {
            None => lp.sum::<Rank0, _>() * (-1.0 / n as f64) as f32,
            Some(w) => {
                (lp * self.dev.tensor_from_vec(w.to_vec(), (n,))).sum::<Rank0, _>() * -1.0f32
            }
        };
        let nll = loss.as_vec()[0];
        let grads = loss.backward();
        let per_tensor = self
            .blocks
            .iter()
            .flat_map(|blk| blk.grad_parts(&grads))
            .collect();
        (nll, per_tensor)
    }

    fn apply(&mut self, grads: &[Vec<f32>], opt: &mut Adam) {
        let mut params = self.tensor_params();
        opt.step(&mut params, grads);
        self.set_tensor_params(&params);
    }

    fn tensor_params(&self) -> Vec<Vec<f32>> {
        self.blocks.iter().flat_map(Block::parts).collect()
    }

    fn set_tensor_params(&mut self, parts: &[Vec<f32>]) {
        let mut it = parts.iter().map(Vec::as_slice);
        for blk in &mut self.blocks {
            blk.set_parts(&mut it);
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
        let lens = self.spec.block_tensor_lens();
        let mut rest = flat;
        let mut parts = Vec::with_capacity(lens.len() * self.blocks.len());
        for _ in &self.blocks {
            for &len in &lens {
                let (head, tail) = rest.split_at(len);
                parts.push(head.to_vec());
                rest = tail;
            }
        }
        Ok(parts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::AdamConfig;

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn spec(dim: usize, n_codes: usize, hidden: &[usize], blocks: usize) -> CfdeSpec {
        CfdeSpec {
            dim,
            n_codes,
            hidden: hidden.to_vec(),
            blocks,
        }
    }

    /// Standard normal samples (Box–Muller, f64) from a seeded ChaCha8 stream.
    struct Gauss(ChaCha8Rng);
    impl Gauss {
        fn new(seed: u64) -> Gauss {
            Gauss(ChaCha8Rng::seed_from_u64(seed))
        }
        fn unit(&mut self) -> f64 {
            ((self.0.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn next(&mut self) -> f64 {
            let (u1, u2) = (self.unit(), self.unit());
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }
    }

    fn adam(lr: f64) -> Adam {
        Adam::new(AdamConfig {
            lr,
            ..AdamConfig::default()
        })
    }

    // ---------- 1. autoregressive masks ----------

    #[test]
    fn made_jacobian_is_strictly_lower_triangular() {
        let d = 4;
        for (seed, hidden) in [(0u64, vec![64, 64]), (1, vec![16]), (2, vec![8, 7, 9])] {
            let cfde = Cfde::new(&spec(d, 3, &hidden, 3), seed).unwrap();
            // Bigger heads than the near-identity init, so the lower triangle is clearly nonzero.
            let p: Vec<f32> = cfde.params().iter().map(|v| v * 30.0).collect();
            let mut cfde = cfde;
            cfde.set_params(&p).unwrap();
            let mut g = Gauss::new(seed + 100);
            let x: Vec<f32> = (0..d).map(|_| g.next() as f32).collect();
            for block in 0..3 {
                for code in 0..3 {
                    let (dm, da) = cfde.made_jacobian(block, &x, code);
                    assert_eq!((dm.len(), da.len()), (d * d, d * d));
                    let mut nonzero = 0;
                    for i in 0..d {
                        for j in 0..d {
                            for (name, jac) in [("dm", &dm), ("da", &da)] {
                                let v = jac[i * d + j];
                                if j >= i {
                                    assert_eq!(v, 0.0, "{name}[{i}][{j}] block {block} = {v}");
                                } else if v != 0.0 {
                                    nonzero += 1;
                                }
                            }
                        }
                    }
                    // 6 strictly-lower entries per head; ReLU may kill a few, and
                    // at this scale the clamp can saturate a (da = 0), so ask for
                    // half of one head's.
                    assert!(
                        nonzero >= 3,
                        "block {block}: only {nonzero} nonzero entries"
                    );
                }
            }
        }
    }

    #[test]
    fn made_jacobian_matches_finite_differences() {
        // Guards the autograd Jacobian itself (so test 1 cannot pass vacuously).
        let d = 3;
        let mut cfde = Cfde::new(&spec(d, 2, &[12, 10], 2), 5).unwrap();
        let p: Vec<f32> = cfde.params().iter().map(|v| v * 30.0).collect();
        cfde.set_params(&p).unwrap();
        let x = [0.3f32, -0.7, 1.1];
        let (dm, da) = cfde.made_jacobian(1, &x, 1);
        let eval = |xv: &[f32]| {
            let xt = cfde.dev.tensor_from_vec(xv.to_vec(), (1, d));
            let (m, a) = cfde.made_t(&cfde.blocks[1], xt, &cfde.one_hot(&[1]));
            (m.as_vec(), a.as_vec())
        };
        let eps = 1e-3f32;
        for j in 0..d {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[j] += eps;
            xm[j] -= eps;
            let ((mp, ap), (mm, am)) = (eval(&xp), eval(&xm));
            for i in 0..d {
                let fd_m = (mp[i] - mm[i]) / (2.0 * eps);
                let fd_a = (ap[i] - am[i]) / (2.0 * eps);
                assert!((fd_m - dm[i * d + j]).abs() < 2e-2, "dm[{i}][{j}]");
                assert!((fd_a - da[i * d + j]).abs() < 2e-2, "da[{i}][{j}]");
            }
        }
    }

    // ---------- 2. closed form ----------

    fn log_normal(x: f64, mu: f64, sigma: f64) -> f64 {
        let z = (x - mu) / sigma;
        -0.5 * z * z - sigma.ln() - HALF_LN_2PI
    }

    #[test]
    fn log_prob_closed_form_one_block_d2() {
        // One block, D = 2, one code, one hidden unit (degree 1: sees x_0 only,
        // feeds output 1 only). Layout (see `params`):
        //   [W_1 (1×2), b_1 (1), C (1×1), W_m (2×1), b_m (2), W_a (2×1), b_a (2)]
        // h = relu(x_0 + 10) = x_0 + 10 for x_0 > −10;
        // m = (μ0, c·h + μ1 − 10c) = (μ0, c·x_0 + μ1);  a = (ln σ0, ln σ1).
        let (mu0, s0, c, mu1, s1) = (0.5f64, 1.5f64, -0.8f64, 0.25f64, 0.6f64);
        let mut cfde = Cfde::new(&spec(2, 1, &[1], 1), 0).unwrap();
        assert_eq!(cfde.num_params(), 12);
        #[rustfmt::skip]
        let p = [
            1.0, 0.0,                                // W_1: x_0 → h (x_1 entry is masked anyway)
            10.0,                                    // b_1
            0.0,                                     // C
            0.0, c as f32,                           // W_m: only output 1 sees h
            mu0 as f32, (mu1 - 10.0 * c) as f32,     // b_m
            0.0, 0.0,                                // W_a
            s0.ln() as f32, s1.ln() as f32,          // b_a
        ];
        cfde.set_params(&p).unwrap();
        let pts = [
            [0.0f32, 0.0],
            [1.3, -0.4],
            [-2.5, 3.0],
            [4.0, -1.0],
            [-0.1, 0.7],
        ];
        let x: Vec<f32> = pts.iter().flatten().copied().collect();
        let lp = cfde.log_prob(&x, &[0; 5], 5);
        let all = cfde.log_prob_all(&x, 5);
        for (r, pt) in pts.iter().enumerate() {
            let (x0, x1) = (pt[0] as f64, pt[1] as f64);
            let want = log_normal(x0, mu0, s0) + log_normal(x1, c * x0 + mu1, s1);
            assert!(
                (lp[r] as f64 - want).abs() < 1e-4,
                "point {pt:?}: got {}, want {want}",
                lp[r]
            );
            assert_eq!(lp[r].to_bits(), all[r].to_bits());
        }
        // A nonzero masked entry (W_1[0][1]: x_1 → h) must not change anything.
        let mut p2 = p;
        p2[1] = 5.0;
        cfde.set_params(&p2).unwrap();
        assert_eq!(bits(&cfde.log_prob(&x, &[0; 5], 5)), bits(&lp));
    }

    // ---------- 3. normalisation ----------

    /// Code 0: a banana (x0 ~ N(0,1), x1 = 0.5·x0² − 1 + 0.5·ε);
    /// code 1: two blobs at (±1.5, 0) with std 0.5.
    fn toy_batch(g: &mut Gauss, n: usize) -> (Vec<f32>, Vec<usize>) {
        let mut x = Vec::with_capacity(2 * n);
        let mut codes = Vec::with_capacity(n);
        for r in 0..n {
            let code = r % 2;
            let (a, b) = (g.next(), g.next());
            let (x0, x1) = if code == 0 {
                (a, 0.5 * a * a - 1.0 + 0.5 * b)
            } else {
                let side = if g.unit() < 0.5 { -1.5 } else { 1.5 };
                (side + 0.5 * a, 0.5 * b)
            };
            x.extend([x0 as f32, x1 as f32]);
            codes.push(code);
        }
        (x, codes)
    }

    #[test]
    fn density_integrates_to_one_per_code() {
        let mut cfde = Cfde::new(&spec(2, 2, &[32, 32], 3), 11).unwrap();
        let mut opt = adam(5e-3);
        let mut g = Gauss::new(12);
        let mut first = None;
        let mut last = 0.0;
        for _ in 0..200 {
            let (x, codes) = toy_batch(&mut g, 128);
            last = cfde.train_step(&x, &codes, 128, &mut opt);
            first.get_or_insert(last);
        }
        let first = first.unwrap();
        // The density must have moved away from the (near-standard-normal) start.
        assert!(last < first - 0.3, "NLL {first} -> {last}");

        // Midpoint rule on [-10, 10]², step 0.04.
        let (lo, steps) = (-10.0f64, 500usize);
        let hstep = 20.0 / steps as f64;
        let mut mass = [0.0f64; 2];
        let mut row = Vec::with_capacity(2 * steps);
        for i in 0..steps {
            row.clear();
            let x0 = lo + (i as f64 + 0.5) * hstep;
            for j in 0..steps {
                let x1 = lo + (j as f64 + 0.5) * hstep;
                row.extend([x0 as f32, x1 as f32]);
            }
            let lp = cfde.log_prob_all(&row, steps);
            for (k, v) in lp.iter().enumerate() {
                mass[k % 2] += (*v as f64).exp() * hstep * hstep;
            }
        }
        for (k, m) in mass.iter().enumerate() {
            assert!((m - 1.0).abs() < 0.01, "code {k}: ∫ p = {m}");
        }
    }

    // ---------- 4. code separation ----------

    fn blobs(g: &mut Gauss, n: usize) -> (Vec<f32>, Vec<usize>) {
        let mut x = Vec::with_capacity(2 * n);
        let mut codes = Vec::with_capacity(n);
        for r in 0..n {
            let code = r % 2;
            let c = if code == 0 { -3.0 } else { 3.0 };
            x.extend([(c + 0.5 * g.next()) as f32, (c + 0.5 * g.next()) as f32]);
            codes.push(code);
        }
        (x, codes)
    }

    #[test]
    fn separates_two_clusters_by_code() {
        let mut cfde = Cfde::new(&spec(2, 2, &[32, 32], 3), 21).unwrap();
        let mut opt = adam(5e-3);
        let mut g = Gauss::new(22);
        for _ in 0..300 {
            let (x, codes) = blobs(&mut g, 128);
            cfde.train_step(&x, &codes, 128, &mut opt);
        }
        let mut held = Gauss::new(999);
        let n = 1000;
        let (x, codes) = blobs(&mut held, n);
        let all = cfde.log_prob_all(&x, n);
        let correct = (0..n)
            .filter(|&r| {
                let own = codes[r];
                all[r * 2 + own] > all[r * 2 + (1 - own)]
            })
            .count();
        assert!(
            correct as f64 >= 0.99 * n as f64,
            "only {correct}/{n} held-out points prefer their own code"
        );
        // log_prob agrees with the matching column of log_prob_all.
        let lp = cfde.log_prob(&x, &codes, n);
        for r in 0..n {
            assert_eq!(lp[r].to_bits(), all[r * 2 + codes[r]].to_bits());
        }
    }

    // ---------- 5. gradient check ----------

    #[test]
    fn nll_grad_matches_central_finite_differences() {
        let s = spec(3, 2, &[10, 9], 2);
        let mut cfde = Cfde::new(&s, 31).unwrap();
        // Move away from the near-identity init so every layer matters.
        let mut g = Gauss::new(32);
        let p0: Vec<f32> = cfde
            .params()
            .iter()
            .map(|&v| v + 0.3 * g.next() as f32)
            .collect();
        cfde.set_params(&p0).unwrap();
        let n = 16;
        let x: Vec<f32> = (0..n * 3).map(|_| g.next() as f32).collect();
        let codes: Vec<usize> = (0..n).map(|r| r % 2).collect();
        let (nll, grad) = cfde.nll_grad(&x, &codes, n);
        assert_eq!(grad.len(), cfde.num_params());
        let mean_nll = |c: &Cfde| -> f64 {
            -c.log_prob(&x, &codes, n)
                .iter()
                .map(|&v| v as f64)
                .sum::<f64>()
                / n as f64
        };
        assert!((nll as f64 - mean_nll(&cfde)).abs() < 1e-4);

        // Zero gradient exactly on masked entries of W_1 (block 0: first 10·3 params).
        let w1_grad = &grad[..30];
        let masked_entries = (0..30)
            .filter(|&k| hidden_degree(k / 3, 3) < k % 3 + 1)
            .collect::<Vec<_>>();
        assert!(!masked_entries.is_empty());
        for k in masked_entries {
            assert_eq!(w1_grad[k], 0.0, "masked W_1 entry {k}");
        }

        // Finite differences on random coordinates plus the first/last of each block.
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        let np = p0.len();
        let per_block = np / 2;
        let mut coords: Vec<usize> = (0..40).map(|_| rng.next_u64() as usize % np).collect();
        coords.extend([0, 31, 40, per_block - 1, per_block, np - 1, np - 4]);
        let eps = 2e-3f32;
        let mut sizeable = 0;
        for &i in &coords {
            let mut p = p0.clone();
            p[i] = p0[i] + eps;
            cfde.set_params(&p).unwrap();
            let lp = mean_nll(&cfde);
            p[i] = p0[i] - eps;
            cfde.set_params(&p).unwrap();
            let lm = mean_nll(&cfde);
            let fd = (lp - lm) / (2.0 * eps as f64);
            let an = grad[i] as f64;
            let ok = (fd - an).abs() <= 1e-3 || (fd - an).abs() <= 1e-2 * fd.abs().max(an.abs());
            assert!(ok, "param {i}: autodiff {an} vs finite diff {fd}");
            if an.abs() > 1e-2 {
                sizeable += 1;
            }
        }
        cfde.set_params(&p0).unwrap();
        assert!(
            sizeable > coords.len() / 3,
            "only {sizeable} sizeable gradients"
        );
    }

    // ---------- 6. determinism ----------

    fn train_blobs(seed: u64, steps: usize) -> Cfde {
        let mut cfde = Cfde::new(&spec(2, 2, &[16, 16], 3), seed).unwrap();
        let mut opt = adam(1e-2);
        let mut g = Gauss::new(seed + 1);
        for _ in 0..steps {
            let (x, codes) = blobs(&mut g, 64);
            cfde.train_step(&x, &codes, 64, &mut opt);
        }
        cfde
    }

    #[test]
    fn training_is_bit_identical_and_seed_dependent() {
        let a = train_blobs(7, 30);
        let b = train_blobs(7, 30);
        assert_eq!(bits(&a.params()), bits(&b.params()));
        let c = train_blobs(8, 30);
        assert_ne!(bits(&a.params()), bits(&c.params()));
        let x = [0.1f32, -0.2, 2.0, 3.0];
        assert_eq!(bits(&a.log_prob_all(&x, 2)), bits(&b.log_prob_all(&x, 2)));
    }

    #[test]
    fn weighted_step_matches_mean_and_duplicated_rows() {
        let s = spec(2, 2, &[8], 2);
        let mut g = Gauss::new(41);
        let (x, codes) = toy_batch(&mut g, 6);
        // Uniform weights 1/n: the same loss (up to rounding) as train_step.
        let (mut a, mut b) = (Cfde::new(&s, 1).unwrap(), Cfde::new(&s, 1).unwrap());
        let (mut oa, mut ob) = (adam(1e-2), adam(1e-2));
        let la = a.train_step(&x, &codes, 6, &mut oa);
        let lb = b.train_step_weighted(&x, &codes, &[1.0 / 6.0; 6], 6, &mut ob);
        assert!((la - lb).abs() < 1e-5, "{la} vs {lb}");
        // Row 0 given twice with weight 1/7 each == once with weight 2/7.
        let mut x7 = x[..2].to_vec();
        x7.extend_from_slice(&x);
        let mut c7 = vec![codes[0]];
        c7.extend_from_slice(&codes);
        let (_, g7) = a.nll_grad(&x7, &c7, 7);
        let mut w = vec![1.0f32 / 7.0; 6];
        w[0] = 2.0 / 7.0;
        let mut c = a.clone();
        let mut oc = adam(0.0);
        let before = c.params();
        let lw = c.train_step_weighted(&x, &codes, &w, 6, &mut oc);
        assert_eq!(bits(&c.params()), bits(&before), "lr 0 must not move");
        let l7 = -a.log_prob(&x7, &c7, 7).iter().sum::<f32>() / 7.0;
        assert!((lw - l7).abs() < 1e-5, "{lw} vs {l7}");
        // Gradient of the weighted loss == gradient of the duplicated batch.
        let gw = a.grads(&x, &codes, Some(&w), 6).1.concat();
        for (i, (p, q)) in gw.iter().zip(&g7).enumerate() {
            assert!(
                (p - q).abs() <= 1e-5 + 1e-4 * q.abs(),
                "param {i}: {p} vs {q}"
            );
        }
        assert!(g7.iter().any(|v| v.abs() > 1e-3));
    }

    // ---------- bench ----------

    #[test]
    fn bench_cfde_reports_positive_times() {
        // Few iterations in debug builds; for real numbers run
        // `cargo test --release --lib bench_cfde -- --nocapture`.
        let iters = if cfg!(debug_assertions) { 3 } else { 300 };
        let s = spec(4, 2, &[64, 64], 3);
        for batch in [256, 1024] {
            let r = crate::nn::bench_cfde(&s, batch, iters);
            println!(
                "bench_cfde {s:?} batch {batch}: log_prob {:.1} us, train step {:.1} us",
                r.forward_us, r.train_step_us
            );
            assert!(r.forward_us.is_finite() && r.forward_us > 0.0);
            assert!(r.train_step_us.is_finite() && r.train_step_us > 0.0);
        }
    }

    // ---------- API edges ----------

    #[test]
    fn init_bounds_layout_and_identity_start() {
        let s = spec(4, 2, &[64, 64], 3);
        let cfde = Cfde::new(&s, 3).unwrap();
        let per_block = 64 * 4 + 64 + 64 * 2 + 64 * 64 + 64 + 2 * (4 * 64 + 4);
        assert_eq!(s.num_params(), 3 * per_block);
        assert_eq!(cfde.params().len(), s.num_params());
        let p = cfde.params();
        let heads = &p[per_block - 2 * (4 * 64 + 4)..per_block];
        assert!(heads.iter().all(|v| v.abs() <= HEAD_INIT as f32));
        assert!(p[..64 * 4].iter().all(|v| v.abs() <= 0.5));
        // Near-identity start: log p ≈ standard normal log density.
        let x = [0.5f32, -1.0, 0.0, 2.0];
        let lp = cfde.log_prob(&x, &[1], 1)[0] as f64;
        let want: f64 = x.iter().map(|&v| log_normal(v as f64, 0.0, 1.0)).sum();
        assert!((lp - want).abs() < 0.3, "{lp} vs {want}");
        assert_eq!(
            bits(&Cfde::new(&s, 3).unwrap().params()),
            bits(&cfde.params())
        );
        assert_ne!(
            bits(&Cfde::new(&s, 4).unwrap().params()),
            bits(&cfde.params())
        );
    }

    #[test]
    fn dim_one_is_a_conditional_gaussian() {
        // D = 1: the hidden layer sees only the code, so every block is affine in
        // x and log p(x|k) is an exact concave quadratic in x for each code.
        let mut cfde = Cfde::new(&spec(1, 2, &[8], 2), 4).unwrap();
        let p: Vec<f32> = cfde.params().iter().map(|v| v * 5.0).collect();
        cfde.set_params(&p).unwrap();
        let (dm, da) = cfde.made_jacobian(0, &[0.7], 1);
        assert_eq!((dm, da), (vec![0.0], vec![0.0]));
        let x = [-1.0f32, 0.0, 1.0, 2.0];
        let lp = cfde.log_prob_all(&x, 4);
        for k in 0..2 {
            let f = |r: usize| lp[2 * r + k] as f64;
            let third = f(3) - 3.0 * f(2) + 3.0 * f(1) - f(0);
            let second = f(2) - 2.0 * f(1) + f(0);
            assert!(third.abs() < 1e-3, "code {k}: third difference {third}");
            assert!(second < 0.0, "code {k}: second difference {second}");
        }
        assert_ne!(
            lp[0].to_bits(),
            lp[1].to_bits(),
            "codes give the same density"
        );
    }

    #[test]
    fn log_scales_are_clamped_so_far_points_stay_finite() {
        // Huge weights push the log-scale heads far past ±A_MAX; without the
        // clamp exp(−a) overflows and log p is ±inf or NaN.
        let mut cfde = Cfde::new(&spec(4, 2, &[16], 2), 9).unwrap();
        let p: Vec<f32> = cfde.params().iter().map(|v| v * 400.0).collect();
        cfde.set_params(&p).unwrap();
        let x: Vec<f32> = (0..40).map(|i| (i as f32 - 20.0) * 3.0).collect();
        let lp = cfde.log_prob_all(&x, 10);
        assert!(lp.iter().all(|v| v.is_finite()), "{lp:?}");
        let (nll, g) = cfde.nll_grad(&x, &[0; 10], 10);
        assert!(nll.is_finite() && g.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn empty_batches_and_errors() {
        let s = spec(2, 2, &[4], 2);
        let mut cfde = Cfde::new(&s, 0).unwrap();
        assert!(cfde.log_prob(&[], &[], 0).is_empty());
        assert!(cfde.log_prob_all(&[], 0).is_empty());
        let (nll, g) = cfde.nll_grad(&[], &[], 0);
        assert_eq!(nll, 0.0);
        assert_eq!(g.len(), s.num_params());
        let mut opt = adam(1e-3);
        assert_eq!(cfde.train_step(&[], &[], 0, &mut opt), 0.0);
        assert_eq!(opt.steps(), 0);

        let p = cfde.params();
        assert_eq!(
            cfde.set_params(&p[1..]),
            Err(NnError::ParamLength {
                expected: p.len(),
                got: p.len() - 1
            })
        );
        assert_eq!(bits(&cfde.params()), bits(&p));

        for bad in [
            spec(0, 2, &[4], 1),
            spec(2, 0, &[4], 1),
            spec(2, 2, &[], 1),
            spec(2, 2, &[4, 0], 1),
            spec(2, 2, &[4], 0),
        ] {
            assert!(matches!(Cfde::new(&bad, 0), Err(NnError::InvalidSpec(_))));
        }
        let j = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<CfdeSpec>(&j).unwrap(), s);
        fn check<T: Send + Sync>() {}
        check::<Cfde>();
    }

    #[test]
    #[should_panic(expected = "expected n")]
    fn log_prob_panics_on_length_mismatch() {
        let cfde = Cfde::new(&spec(2, 2, &[4], 1), 0).unwrap();
        cfde.log_prob(&[1.0, 2.0, 3.0], &[0, 1], 2);
    }

    #[test]
    #[should_panic(expected = "out of range")]
    fn log_prob_panics_on_bad_code() {
        let cfde = Cfde::new(&spec(2, 2, &[4], 1), 0).unwrap();
        cfde.log_prob(&[1.0, 2.0], &[2], 1);
    }
}
