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

/// Outputs narrower than this use the dot-product kernel in the forward pass.
const NARROW: usize = 8;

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

    pub fn spec(&self) -> &MlpSpec {
        &self.spec
    }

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
            if fan_in >= out {
                // dW = dZᵀ·X, (out × in) directly.
                Gemm {
                    m: out,
                    k: n,
                    q: fan_in,
                    a: &dy,
                    rs: 1,
                    ks: out,
                    b: input,
                    bias: None,
                }
                .run(self.isa, gw);
            } else {
                // dWᵀ = Xᵀ·dZ (in × out, wider rows), then transposed.
                let mut gwt = vec![0.0f32; fan_in * out];
                Gemm {
                    m: fan_in,
                    k: n,
                    q: out,
                    a: input,
                    rs: 1,
                    ks: fan_in,
                    b: &dy,
                    bias: None,
                }
                .run(self.isa, &mut gwt);
                transpose(&gwt, fan_in, out, gw);
            }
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

/// Which build of the kernels runs (detected once per network).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    /// The target's baseline vector unit, separate multiply and add.
    Portable,
    /// x86-64 AVX2 with fused multiply-add.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Isa {
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa::Avx2Fma;
        }
        Isa::Portable
    }
}

#[inline(always)]
fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

// ---------- matmul ----------

/// `C (m × q, row-major) = bias + A·B`, with `A(i, k) = a[i·rs + k·ks]` (so
/// either orientation of a row-major matrix) and `B (k × q)` row-major; each
/// row of C starts at `bias` (length q) or at zero. Sums run over k in order.
struct Gemm<'a> {
    m: usize,
    k: usize,
    q: usize,
    a: &'a [f32],
    rs: usize,
    ks: usize,
    b: &'a [f32],
    bias: Option<&'a [f32]>,
}

impl Gemm<'_> {
    fn run(&self, isa: Isa, c: &mut [f32]) {
        assert_eq!(c.len(), self.m * self.q, "Gemm: output length");
        assert_eq!(self.b.len(), self.k * self.q, "Gemm: B length");
        if self.m == 0 || self.q == 0 {
            return;
        }
        match isa {
            Isa::Portable => self.tiles::<8, false>(c),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2Fma` is only chosen after run-time detection of both features.
            Isa::Avx2Fma => unsafe { self.tiles_avx2(c) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn tiles_avx2(&self, c: &mut [f32]) {
        self.tiles::<16, true>(c)
    }

    #[inline(always)]
    fn tiles<const NR: usize, const FMA: bool>(&self, c: &mut [f32]) {
        let mut pack4: Vec<[f32; 4]> = Vec::with_capacity(self.k);
        let mut pack1: Vec<[f32; 1]> = Vec::new();
        let mut i = 0;
        while i + 4 <= self.m {
            self.tile::<4, NR, FMA>(i, &mut pack4, c);
            i += 4;
        }
        while i < self.m {
            self.tile::<1, NR, FMA>(i, &mut pack1, c);
            i += 1;
        }
    }

    /// Rows `i0 .. i0 + MR` of C, in column chunks of NR accumulators each.
    /// A's rows are packed first (`pack[k][r] = A(i0 + r, k)`), once per row tile.
    #[inline(always)]
    fn tile<const MR: usize, const NR: usize, const FMA: bool>(
        &self,
        i0: usize,
        pack: &mut Vec<[f32; MR]>,
        c: &mut [f32],
    ) {
        let (q, rs, ks) = (self.q, self.rs, self.ks);
        pack.clear();
        pack.extend((0..self.k).map(|kk| std::array::from_fn(|r| self.a[(i0 + r) * rs + kk * ks])));
        let mut j0 = 0;
        while j0 < q {
            let w = NR.min(q - j0);
            // The accumulators are only ever indexed by constants, so that they
            // live in registers; partial chunks go through padded copies.
            let mut init = [0.0f32; NR];
            if let Some(bias) = self.bias {
                init[..w].copy_from_slice(&bias[j0..j0 + w]);
            }
            let acc = if w == NR {
                microkernel::<MR, NR, FMA>(pack, self.b, q, j0, init)
            } else {
                microkernel_partial::<MR, NR, FMA>(pack, self.b, q, j0, w, init)
            };
            for (r, row) in acc.iter().enumerate() {
                let at = (i0 + r) * q + j0;
                if w == NR {
                    c[at..at + NR].copy_from_slice(row);
                } else {
                    let row: [f32; NR] = *row;
                    c[at..at + w].copy_from_slice(&row[..w]);
                }
            }
            j0 += NR;
        }
    }
}

/// `Σ_k pack[k][r]·B[k, j0 + j]` over a full chunk of NR columns, from `init`.
#[inline(always)]
fn microkernel<const MR: usize, const NR: usize, const FMA: bool>(
    pack: &[[f32; MR]],
    b: &[f32],
    q: usize,
    j0: usize,
    init: [f32; NR],
) -> [[f32; NR]; MR] {
    let mut acc = [init; MR];
    for (ap, brow) in pack.iter().zip(b.chunks_exact(q)) {
        rank1::<MR, NR, FMA>(&mut acc, ap, &brow[j0..j0 + NR]);
    }
    acc
}

/// [`microkernel`] for the last `w < NR` columns (B read through a zero-padded row).
#[inline(always)]
fn microkernel_partial<const MR: usize, const NR: usize, const FMA: bool>(
    pack: &[[f32; MR]],
    b: &[f32],
    q: usize,
    j0: usize,
    w: usize,
    init: [f32; NR],
) -> [[f32; NR]; MR] {
    let mut acc = [init; MR];
    let mut bv = [0.0f32; NR];
    for (ap, brow) in pack.iter().zip(b.chunks_exact(q)) {
        bv[..w].copy_from_slice(&brow[j0..j0 + w]);
        rank1::<MR, NR, FMA>(&mut acc, ap, &bv);
    }
    acc
}

/// `acc[r][j] += a[r]·b[j]`: one step of the k loop over the register tile.
#[inline(always)]
fn rank1<const MR: usize, const NR: usize, const FMA: bool>(
    acc: &mut [[f32; NR]; MR],
    a: &[f32; MR],
    b: &[f32],
) {
    let b = &b[..NR];
    for (row, &ar) in acc.iter_mut().zip(a) {
        for (c, &bj) in row.iter_mut().zip(b) {
            *c = madd::<FMA>(ar, bj, *c);
        }
    }
}

/// `z (n × out) = bias + X·Wᵀ` by dot products over the inputs, for narrow
/// outputs; `X (n × fan_in)`, `W (out × fan_in)`, both row-major.
fn dot_rows(isa: Isa, x: &[f32], w: &[f32], b: &[f32], fan_in: usize, z: &mut [f32]) {
    match isa {
        Isa::Portable => dot_rows_impl::<8, false>(x, w, b, fan_in, z),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::Avx2Fma` is only chosen after run-time detection of both features.
        Isa::Avx2Fma => unsafe { dot_rows_avx2(x, w, b, fan_in, z) },
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_rows_avx2(x: &[f32], w: &[f32], b: &[f32], fan_in: usize, z: &mut [f32]) {
    dot_rows_impl::<8, true>(x, w, b, fan_in, z)
}

#[inline(always)]
fn dot_rows_impl<const L: usize, const FMA: bool>(
    x: &[f32],
    w: &[f32],
    b: &[f32],
    fan_in: usize,
    z: &mut [f32],
) {
    let out = b.len();
    for (xr, zr) in x.chunks_exact(fan_in).zip(z.chunks_exact_mut(out)) {
        for ((wr, zo), &bo) in w.chunks_exact(fan_in).zip(zr.iter_mut()).zip(b) {
            let mut acc = [0.0f32; L];
            let xc = xr.chunks_exact(L);
            let wc = wr.chunks_exact(L);
            let mut tail = 0.0f32;
            for (&a, &v) in xc.remainder().iter().zip(wc.remainder()) {
                tail = madd::<FMA>(a, v, tail);
            }
            for (a, v) in xc.zip(wc) {
                for ((c, &aj), &vj) in acc.iter_mut().zip(a).zip(v) {
                    *c = madd::<FMA>(aj, vj, *c);
                }
            }
            // Fixed pairwise reduction of the lanes.
            let mut width = L;
            while width > 1 {
                width /= 2;
                let (lo, hi) = acc.split_at_mut(width);
                for (c, &h) in lo.iter_mut().zip(hi.iter()) {
                    *c += h;
                }
            }
            *zo = bo + (acc[0] + tail);
        }
    }
}

/// `dst (cols × rows) = srcᵀ` for `src (rows × cols)`, both row-major.
fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    for (r, row) in src.chunks_exact(cols).enumerate().take(rows) {
        for (c, &v) in row.iter().enumerate() {
            dst[c * rows + r] = v;
        }
    }
}

/// `out[j] = Σ_i m[i, j]` over the rows of `m (· × width)`, in row order.
fn column_sums(m: &[f32], width: usize, out: &mut [f32]) {
    out.fill(0.0);
    for row in m.chunks_exact(width) {
        for (o, &v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

// ---------- activations ----------

/// Max |x| of the rational tanh: tanh(±TANH_CLAMP) is within 3e-7 of ±1.
const TANH_CLAMP: f32 = 7.905_311;

/// tanh(x) as a [13/6] rational function of x (Eigen's `generic_fast_tanh_float`
/// coefficients), on x clamped to ±[`TANH_CLAMP`]. Max abs error < 1e-6 on all
/// of f32 (tested); NaN stays NaN; no branches, so loops over it vectorise.
#[inline(always)]
pub fn tanh_approx(x: f32) -> f32 {
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347_1e-4;
    const B6: f32 = 1.198_258_4e-6;
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let mut p = x2 * A13 + A11;
    p = x2 * p + A9;
    p = x2 * p + A7;
    p = x2 * p + A5;
    p = x2 * p + A3;
    p = x2 * p + A1;
    p *= x;
    let mut q = x2 * B6 + B4;
    q = x2 * q + B2;
    q = x2 * q + B0;
    p / q
}

fn activate(isa: Isa, act: Activation, z: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Relu => {
            for v in z.iter_mut() {
                *v = v.max(0.0);
            }
        }
        Activation::Tanh => match isa {
            Isa::Portable => tanh_slice(z),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2Fma` is only chosen after run-time detection of both features.
            Isa::Avx2Fma => unsafe { tanh_slice_avx2(z) },
        },
        Activation::Sigmoid => {
            for v in z.iter_mut() {
                *v = 1.0 / (1.0 + (-*v).exp());
            }
        }
    }
}

#[inline(always)]
fn tanh_slice(z: &mut [f32]) {
    for v in z.iter_mut() {
        *v = tanh_approx(*v);
    }
}

/// Wider registers only: no FMA inside tanh, so both builds give the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanh_slice_avx2(z: &mut [f32]) {
    tanh_slice(z)
}

/// `dy ← dy ⊙ act'(z)`, the derivative written in terms of the output `y = act(z)`.
fn act_backward(act: Activation, y: &[f32], dy: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Relu => {
            for (d, &v) in dy.iter_mut().zip(y) {
                *d = if v > 0.0 { *d } else { 0.0 };
            }
        }
        Activation::Tanh => {
            for (d, &v) in dy.iter_mut().zip(y) {
                *d *= 1.0 - v * v;
            }
        }
        Activation::Sigmoid => {
            for (d, &v) in dy.iter_mut().zip(y) {
                *d *= v * (1.0 - v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::AdamConfig;
    use super::*;
    use rand::RngCore;
    use rand_chacha::rand_core::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn spec(
        input: usize,
        hidden: &[usize],
        output: usize,
        h: Activation,
        o: Activation,
    ) -> MlpSpec {
        MlpSpec {
            input,
            hidden: hidden.to_vec(),
            output,
            hidden_activation: h,
            output_activation: o,
        }
    }

    fn rand_vec(rng: &mut ChaCha8Rng, len: usize, scale: f32) -> Vec<f32> {
        (0..len)
            .map(|_| ((rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0) * scale)
            .collect()
    }

    /// Both kernel builds where this CPU has the fast one, else the portable one.
    fn variants(net: NativeMlp) -> Vec<NativeMlp> {
        let mut v = vec![net.clone().with_portable_kernels()];
        if net.uses_simd_kernels() {
            v.push(net);
        }
        v
    }

    /// Normwise relative error max_i |a_i − b_i| / max_i |b_i| (entry-wise
    /// ratios are meaningless where sums cancel to near zero).
    fn rel_err(a: &[f32], b: &[f32]) -> f64 {
        assert_eq!(a.len(), b.len());
        let scale = b.iter().fold(0.0f64, |m, &v| m.max(v.abs() as f64));
        let diff = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (&x, &y)| m.max((x as f64 - y as f64).abs()));
        if scale == 0.0 {
            diff
        } else {
            diff / scale
        }
    }

    const ACTS: [Activation; 4] = [
        Activation::Identity,
        Activation::Relu,
        Activation::Tanh,
        Activation::Sigmoid,
    ];

    #[test]
    fn tanh_approx_max_abs_error_below_1e6_on_all_of_f32() {
        let err = |x: f32| (tanh_approx(x) as f64 - (x as f64).tanh()).abs();
        let mut worst = (0.0f64, 0.0f32);
        // A dense uniform grid over the whole non-saturated range and beyond.
        let n = 2_000_000;
        for i in 0..=n {
            let x = -12.0 + 24.0 * i as f32 / n as f32;
            let e = err(x);
            if e > worst.0 {
                worst = (e, x);
            }
        }
        // Every float of [2⁻²⁰, 16) in both signs, with a stride of 2⁶ ulps.
        let (lo, hi) = (2f32.powi(-20).to_bits(), 16f32.to_bits());
        for bits in (lo..hi).step_by(64) {
            for x in [f32::from_bits(bits), -f32::from_bits(bits)] {
                let e = err(x);
                if e > worst.0 {
                    worst = (e, x);
                }
            }
        }
        assert!(
            worst.0 <= 1e-6,
            "max abs error {} at x = {}",
            worst.0,
            worst.1
        );
        // Extremes: tiny, huge, infinite, zero.
        for x in [
            0.0f32,
            -0.0,
            1e-30,
            -1e-38,
            f32::MIN_POSITIVE,
            1e-45,
            9.0,
            -9.0,
            1e10,
            -1e30,
            f32::MAX,
            f32::MIN,
        ] {
            assert!(err(x) <= 1e-6, "x = {x}: {}", tanh_approx(x));
        }
        assert!((tanh_approx(f32::INFINITY) - 1.0).abs() <= 1e-6);
        assert!((tanh_approx(f32::NEG_INFINITY) + 1.0).abs() <= 1e-6);
        assert!(tanh_approx(f32::NAN).is_nan());
        assert_eq!(tanh_approx(0.0), 0.0);
        // Odd and bounded.
        for x in [0.1f32, 0.5, 1.0, 3.0, 7.0, 8.0] {
            assert_eq!(tanh_approx(-x), -tanh_approx(x));
            assert!(tanh_approx(x).abs() <= 1.0);
        }
    }

    #[test]
    fn tanh_slice_builds_agree_bitwise() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let v = rand_vec(&mut rng, 1000, 10.0);
        let mut a = v.clone();
        tanh_slice(&mut a);
        let mut b = v.clone();
        activate(Isa::detect(), Activation::Tanh, &mut b);
        assert_eq!(
            a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn init_and_layout_match_the_dfdx_mlp() {
        let s = spec(19, &[64, 64], 6, Activation::Tanh, Activation::Identity);
        let g = [2f64.sqrt(), 2f64.sqrt(), 0.01];
        let a = NativeMlp::try_new_orthogonal(&s, &g, 42).expect("valid");
        let b = Mlp::try_new_orthogonal(&s, &g, 42).expect("valid");
        assert_eq!(a.params(), b.params());
        assert_eq!(a.num_params(), b.num_params());
        assert_eq!(a.spec(), b.spec());
        let u = NativeMlp::try_new(&s, 3).expect("valid");
        assert_eq!(u.params(), Mlp::try_new(&s, 3).expect("valid").params());
        assert_eq!(NativeMlp::from_mlp(&b).params(), b.params());
        assert_eq!(a.to_mlp().params(), a.params());
        // Errors as the dfdx net.
        assert!(matches!(
            NativeMlp::try_new_orthogonal(&s, &[1.0], 0),
            Err(NnError::InvalidSpec(_))
        ));
        let mut z = spec(3, &[0], 1, Activation::Tanh, Activation::Identity);
        assert!(matches!(
            NativeMlp::try_new(&z, 0),
            Err(NnError::InvalidSpec(_))
        ));
        z.hidden = vec![4];
        let mut m = NativeMlp::try_new(&z, 0).expect("valid");
        assert_eq!(
            m.set_params(&[0.0; 3]),
            Err(NnError::ParamLength {
                expected: z.num_params(),
                got: 3
            })
        );
    }

    #[test]
    fn forward_and_gradients_match_the_dfdx_mlp() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst = (0.0f64, 0.0f64);
        // PPO's shapes, a ragged one (no multiple of any tile), a linear one.
        let shapes: [(usize, &[usize], usize); 4] = [
            (19, &[64, 64], 6),
            (19, &[64, 64], 1),
            (5, &[13, 7, 9], 3),
            (4, &[], 2),
        ];
        for (input, hidden, output) in shapes {
            for h in ACTS {
                for o in [Activation::Identity, Activation::Tanh, Activation::Sigmoid] {
                    let s = spec(input, hidden, output, h, o);
                    let dfdx = Mlp::new(&s, 11);
                    for net in variants(NativeMlp::from_mlp(&dfdx)) {
                        for n in [1, 3, 5, 64, 67] {
                            let x = rand_vec(&mut rng, n * input, 2.0);
                            let g = rand_vec(&mut rng, n * output, 1.0);
                            let want_y = dfdx.forward(&x, n);
                            let got_y = net.forward(&x, n);
                            let ey = rel_err(&got_y, &want_y);
                            assert!(ey <= 1e-5, "{s:?} n={n} {net:?}: forward rel err {ey}");
                            let (want_y2, want_g) = dfdx.forward_and_grad(&x, n, &g);
                            let (got_y2, got_g) = net.forward_then_grad(&x, n, |_| g.clone());
                            assert_eq!(got_y2, got_y, "forward_then_grad's y is forward's");
                            assert!(rel_err(&got_y2, &want_y2) <= 1e-5);
                            let eg = rel_err(&got_g, &want_g);
                            worst = (worst.0.max(ey), worst.1.max(eg));
                            assert!(eg <= 1e-4, "{s:?} n={n} {net:?}: grad rel err {eg}");
                        }
                    }
                }
            }
        }
        eprintln!(
            "worst normwise relative error: forward {:.2e}, gradient {:.2e}",
            worst.0, worst.1
        );
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for act in [Activation::Tanh, Activation::Sigmoid, Activation::Identity] {
            let s = spec(3, &[6, 5], 2, act, Activation::Tanh);
            for net in variants(NativeMlp::try_new(&s, 5).expect("valid")) {
                let n = 4;
                let x = rand_vec(&mut rng, n * 3, 1.5);
                let g = rand_vec(&mut rng, n * 2, 1.0);
                let analytic = net.param_grad(&x, n, &g);
                let p0 = net.params();
                // L(p) = Σ y·g in f64; central differences with step h in f32 params.
                let loss = |p: &[f32]| -> f64 {
                    let mut m = net.clone();
                    m.set_params(p).expect("same length");
                    m.forward(&x, n)
                        .iter()
                        .zip(&g)
                        .map(|(&y, &g)| y as f64 * g as f64)
                        .sum()
                };
                let h = 1e-2f32;
                for i in 0..p0.len() {
                    let mut p = p0.clone();
                    p[i] = p0[i] + h;
                    let up = loss(&p);
                    p[i] = p0[i] - h;
                    let down = loss(&p);
                    let fd = (up - down) / (2.0 * h as f64);
                    let a = analytic[i] as f64;
                    assert!(
                        (fd - a).abs() <= 2e-3 * (1.0 + a.abs()),
                        "{act:?} param {i}: analytic {a}, finite difference {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn relu_gradient_is_zero_where_inactive() {
        // One hidden unit pushed negative: no gradient reaches its incoming weights.
        let s = spec(2, &[2], 1, Activation::Relu, Activation::Identity);
        let p = [1.0, 0.0, 0.0, 1.0, 0.0, -10.0, 1.0, 1.0, 0.0];
        let net = NativeMlp::try_from_params(&s, &p).expect("9 params");
        let g = net.param_grad(&[1.0, 2.0], 1, &[1.0]);
        assert_eq!(g, vec![1.0, 2.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]);
    }

    #[test]
    fn deterministic_bit_identical_outputs_and_updates() {
        let s = spec(19, &[64, 64], 6, Activation::Tanh, Activation::Identity);
        let g = [2f64.sqrt(), 2f64.sqrt(), 0.01];
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let x = rand_vec(&mut rng, 64 * 19, 3.0);
        let go = rand_vec(&mut rng, 64 * 6, 1.0);
        let run = || {
            let mut net = NativeMlp::try_new_orthogonal(&s, &g, 1).expect("valid");
            let mut opt = Adam::new(AdamConfig::default());
            let mut ys = Vec::new();
            for _ in 0..5 {
                let (y, grad) = net.forward_then_grad(&x, 64, |_| go.clone());
                ys.push(y);
                net.apply_grad(&grad, &mut opt).expect("length");
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (
                ys.iter().map(|y| bits(y)).collect::<Vec<_>>(),
                bits(&net.params()),
                bits(&net.forward(&x, 64)),
            )
        };
        assert_eq!(run(), run());
        let net = NativeMlp::try_new_orthogonal(&s, &g, 1).expect("valid");
        assert_eq!(net.forward(&x, 64), net.forward(&x, 64));
        // A row's output does not depend on the batch it is in.
        let one = net.forward(&x[..19], 1);
        let all = net.forward(&x, 64);
        assert_eq!(one, all[..6].to_vec());
    }

    #[test]
    fn adam_steps_match_the_dfdx_mlp_and_states_are_interchangeable() {
        let s = spec(19, &[64, 64], 1, Activation::Tanh, Activation::Identity);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut dfdx = Mlp::try_new_orthogonal(&s, &[1.4, 1.4, 1.0], 2).expect("valid");
        let mut native = NativeMlp::from_mlp(&dfdx);
        let cfg = AdamConfig {
            lr: 1e-3,
            ..AdamConfig::default()
        };
        let (mut o1, mut o2) = (Adam::new(cfg), Adam::new(cfg));
        for _ in 0..3 {
            let x = rand_vec(&mut rng, 64 * 19, 2.0);
            let t = rand_vec(&mut rng, 64, 1.0);
            let loss = |y: &[f32]| -> Vec<f32> { y.iter().zip(&t).map(|(a, b)| a - b).collect() };
            let (_, g1) = dfdx.forward_then_grad(&x, 64, loss);
            let (_, g2) = native.forward_then_grad(&x, 64, loss);
            dfdx.apply_grad(&g1, &mut o1).expect("length");
            native.apply_grad(&g2, &mut o2).expect("length");
        }
        assert_eq!(o1.layout(), o2.layout());
        let (p1, p2) = (dfdx.params(), native.params());
        let max_diff = p1
            .iter()
            .zip(&p2)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        // Three steps of lr 1e-3: the nets agree to well within one step.
        assert!(max_diff < 1e-4, "max param difference {max_diff}");
        // The native net's Adam state drives the dfdx net (and vice versa).
        let x = rand_vec(&mut rng, 64 * 19, 2.0);
        let (_, g) = native.forward_then_grad(&x, 64, |y| y.to_vec());
        dfdx.apply_grad(&g, &mut o2)
            .expect("native moments fit the dfdx net");
        native
            .apply_grad(&g, &mut o1)
            .expect("dfdx moments fit the native net");
        assert!(matches!(
            native.apply_grad(&g[1..], &mut o1),
            Err(NnError::ParamLength { .. })
        ));
    }
    #[test]
    fn empty_batch() {
        let s = spec(3, &[4], 2, Activation::Tanh, Activation::Identity);
        let net = NativeMlp::try_new(&s, 0).expect("valid");
        assert!(net.forward(&[], 0).is_empty());
        let (y, g) = net.forward_then_grad(&[], 0, |y| y.to_vec());
        assert!(y.is_empty());
        assert_eq!(g, vec![0.0; s.num_params()]);
    }
}
