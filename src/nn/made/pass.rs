//! The flow's forward pass, which keeps what the backward pass needs, and the
//! backward pass written out by hand, on the native kernels.
//!
//! For a batch with per-row loss weights `s_r` (`1/n` for the mean NLL), the
//! loss is `L = −Σ_r s_r log p(x_r | z_r)`. Through the base density,
//! `∂L/∂u = s_r u`; through the log-determinant, `∂L/∂a_i = s_r` in every
//! block. Within a block, with `e = exp(−a)` and `out = (x − m) ⊙ e`:
//! `∂out/∂x = e`, `∂out/∂m = −e`, `∂out/∂a = −out`; the clamp of `a` passes
//! the gradient inside `[−A_MAX, A_MAX]` and stops it outside. Each masked
//! weight's gradient is masked, as the masked product's would be.

use super::*;
use crate::nn::native::kernels::{activate, column_sums, dot_rows, weight_grad, Gemm, NARROW};
use crate::nn::Activation;

/// Where block `b`'s tensors sit in the flat list of parts.
#[derive(Clone, Copy)]
pub(super) struct At {
    base: usize,
    layers: usize,
}

impl At {
    pub(super) fn new(spec: &CfdeSpec, block: usize) -> At {
        let layers = spec.hidden.len();
        At {
            base: block * (2 * layers + 5),
            layers,
        }
    }
    pub(super) fn w1(self) -> usize {
        self.base
    }
    pub(super) fn b1(self) -> usize {
        self.base + 1
    }
    pub(super) fn c(self) -> usize {
        self.base + 2
    }
    /// Weight of hidden layer `l ≥ 1`; its bias is the next part.
    pub(super) fn w(self, l: usize) -> usize {
        self.base + 1 + 2 * l
    }
    /// The mean head's weight; then its bias, the log-scale head's weight and bias.
    pub(super) fn wm(self) -> usize {
        self.base + 1 + 2 * self.layers
    }
}

/// One block's masked weights, in the orientations the passes read them.
#[derive(Debug, Clone)]
pub(super) struct Weights {
    /// `W_1 ⊙ M_1`, `(hidden[0], D)`, and its transpose.
    w1: Vec<f32>,
    w1t: Vec<f32>,
    /// Layers `l ≥ 1`: `W ⊙ M`, `(out, in)`, and its transpose.
    hidden: Vec<(Vec<f32>, Vec<f32>)>,
    /// Both heads stacked, `[W_m ⊙ M_o; W_a ⊙ M_o]`, `(2D, hidden_last)`, and its transpose.
    heads: Vec<f32>,
    heads_t: Vec<f32>,
    /// `[b_m; b_a]`.
    head_bias: Vec<f32>,
}

fn masked(w: &[f32], m: &[f32]) -> Vec<f32> {
    w.iter().zip(m).map(|(w, m)| w * m).collect()
}

fn transposed(w: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; w.len()];
    crate::nn::native::kernels::transpose(w, rows, cols, &mut t);
    t
}

impl Weights {
    /// Block `b`'s weights from the parameters.
    pub(super) fn new(
        spec: &CfdeSpec,
        masks: &init::Masks,
        parts: &[Vec<f32>],
        b: usize,
    ) -> Weights {
        let (d, h) = (spec.dim, &spec.hidden);
        let at = At::new(spec, b);
        let w1 = masked(&parts[at.w1()], &masks.hidden[0]);
        let hidden = (1..h.len())
            .map(|l| {
                let w = masked(&parts[at.w(l)], &masks.hidden[l]);
                let t = transposed(&w, h[l], h[l - 1]);
                (w, t)
            })
            .collect();
        let hl = h[h.len() - 1];
        let mut heads = masked(&parts[at.wm()], &masks.out);
        heads.extend(masked(&parts[at.wm() + 2], &masks.out));
        let mut head_bias = parts[at.wm() + 1].clone();
        head_bias.extend_from_slice(&parts[at.wm() + 3]);
        Weights {
            w1t: transposed(&w1, h[0], d),
            w1,
            hidden,
            heads_t: transposed(&heads, 2 * d, hl),
            heads,
            head_bias,
        }
    }
}

/// What one block's backward pass needs from its forward pass (`n` rows).
pub(super) struct BlockTape {
    /// The block's input, `n × D`.
    pub(super) x_in: Vec<f32>,
    /// Each hidden layer's output (after the ReLU).
    pub(super) hs: Vec<Vec<f32>>,
    /// The mean head, `n × D`.
    pub(super) m: Vec<f32>,
    /// The log-scale head before its clamp, `n × D`.
    pub(super) a_raw: Vec<f32>,
    /// `exp(−a)` of the clamped log-scales.
    pub(super) e: Vec<f32>,
    /// The block's output `(x − m) ⊙ e`, before the reversal.
    pub(super) out: Vec<f32>,
    /// Per row, `Σ_i a_i` of the clamped log-scales.
    pub(super) a_sum: Vec<f32>,
}

/// The log-scale clamped to `±A_MAX`, written as `a − relu(a − A) + relu(−a − A)`.
pub(super) fn clamp_a(a: f32) -> f32 {
    a - (a - A_MAX).max(0.0) + (-a - A_MAX).max(0.0)
}

/// Whether the clamp passes the gradient at `a`.
fn inside(a: f32) -> bool {
    !(a - A_MAX > 0.0 || -a - A_MAX > 0.0)
}

/// The columns of an `n × d` matrix in reverse order.
fn reversed(v: &[f32], d: usize) -> Vec<f32> {
    v.chunks_exact(d)
        .flat_map(|row| row.iter().rev().copied())
        .collect()
}

/// `g ⊙ [h > 0]`: the ReLU's backward pass, `h` its output.
fn relu_back(h: &[f32], g: &mut [f32]) {
    g.iter_mut()
        .zip(h)
        .filter(|(_, &h)| h <= 0.0)
        .for_each(|(g, _)| *g = 0.0);
}

impl Cfde {
    /// Block `b` on the rows `x_in` (`n × D`) with codes `codes`.
    pub(super) fn block_forward(
        &self,
        b: usize,
        x_in: Vec<f32>,
        codes: &[usize],
        n: usize,
    ) -> BlockTape {
        let (d, k, h) = (self.spec.dim, self.spec.n_codes, &self.spec.hidden);
        let (w, at) = (&self.weights[b], At::new(&self.spec, b));
        let mut h1 = vec![0.0f32; n * h[0]];
        let b1 = &self.parts[at.b1()];
        Gemm {
            m: n,
            k: d,
            q: h[0],
            a: &x_in,
            rs: d,
            ks: 1,
            b: &w.w1t,
            bias: Some(b1),
        }
        .run(self.isa, &mut h1);
        let c = &self.parts[at.c()];
        for (row, &z) in h1.chunks_exact_mut(h[0]).zip(codes) {
            row.iter_mut()
                .enumerate()
                .for_each(|(j, v)| *v += c[j * k + z]);
        }
        activate(self.isa, Activation::Relu, &mut h1);
        let mut hs = vec![h1];
        for l in 1..h.len() {
            let mut z = vec![0.0f32; n * h[l]];
            let (prev, bias) = (&hs[l - 1], &self.parts[at.w(l) + 1]);
            Gemm {
                m: n,
                k: h[l - 1],
                q: h[l],
                a: prev,
                rs: h[l - 1],
                ks: 1,
                b: &w.hidden[l - 1].1,
                bias: Some(bias),
            }
            .run(self.isa, &mut z);
            activate(self.isa, Activation::Relu, &mut z);
            hs.push(z);
        }
        let (hl, last) = (h[h.len() - 1], &hs[hs.len() - 1]);
        let mut ma = vec![0.0f32; n * 2 * d];
        if 2 * d < NARROW {
            dot_rows(self.isa, last, &w.heads, &w.head_bias, hl, &mut ma);
        } else {
            Gemm {
                m: n,
                k: hl,
                q: 2 * d,
                a: last,
                rs: hl,
                ks: 1,
                b: &w.heads_t,
                bias: Some(&w.head_bias),
            }
            .run(self.isa, &mut ma);
        }
        let mut t = BlockTape {
            x_in,
            hs,
            m: Vec::with_capacity(n * d),
            a_raw: Vec::with_capacity(n * d),
            e: Vec::with_capacity(n * d),
            out: Vec::with_capacity(n * d),
            a_sum: vec![0.0; n],
        };
        for (r, row) in ma.chunks_exact(2 * d).enumerate() {
            let (m, a) = row.split_at(d);
            for i in 0..d {
                let a2 = clamp_a(a[i]);
                let e = (-a2).exp();
                t.out.push((t.x_in[r * d + i] - m[i]) * e);
                t.e.push(e);
                t.a_sum[r] += a2;
            }
            t.m.extend_from_slice(m);
            t.a_raw.extend_from_slice(a);
        }
        t
    }

    /// `log p(x_r | codes[r])` per row, the base variable `u`, and, with `keep`,
    /// every block's tape.
    pub(super) fn forward(
        &self,
        x: &[f32],
        codes: &[usize],
        n: usize,
        keep: bool,
    ) -> (Vec<f32>, Vec<f32>, Vec<BlockTape>) {
        let d = self.spec.dim;
        let last = self.spec.blocks - 1;
        let mut u = x.to_vec();
        let mut sum_a = vec![0.0f32; n];
        let mut tapes = Vec::with_capacity(if keep { self.spec.blocks } else { 0 });
        for b in 0..self.spec.blocks {
            let t = self.block_forward(b, u, codes, n);
            sum_a.iter_mut().zip(&t.a_sum).for_each(|(s, a)| *s += a);
            u = if b == last {
                t.out.clone()
            } else {
                reversed(&t.out, d)
            };
            if keep {
                tapes.push(t);
            }
        }
        let base = (-(d as f64) * HALF_LN_2PI) as f32;
        let lp = u
            .chunks_exact(d)
            .zip(&sum_a)
            .map(|(row, s)| row.iter().map(|v| v * v).sum::<f32>() * -0.5 + base - s)
            .collect();
        (lp, u, tapes)
    }

    /// The loss `−Σ_r s_r log p_r` (`s_r = 1/n`, or `weights` as given) and its
    /// gradient, one buffer per parameter tensor.
    pub(super) fn grads(
        &self,
        x: &[f32],
        codes: &[usize],
        weights: Option<&[f32]>,
        n: usize,
    ) -> (f32, Vec<Vec<f32>>) {
        let (lp, u, tapes) = self.forward(x, codes, n, true);
        let s: Vec<f32> = match weights {
            None => vec![(1.0 / n as f64) as f32; n],
            Some(w) => w.to_vec(),
        };
        let loss = -lp.iter().zip(&s).map(|(l, s)| l * s).sum::<f32>();
        let d = self.spec.dim;
        let mut grads: Vec<Vec<f32>> = self.parts.iter().map(|p| vec![0.0; p.len()]).collect();
        let mut g_out: Vec<f32> = u
            .chunks_exact(d)
            .zip(&s)
            .flat_map(|(row, &s)| row.iter().map(move |v| s * v))
            .collect();
        for (b, t) in tapes.iter().enumerate().rev() {
            let gx = self.block_backward(b, t, &g_out, codes, &s, &mut grads);
            if b > 0 {
                g_out = reversed(&gx, d);
            }
        }
        (loss, grads)
    }

    /// Block `b`'s backward pass from `g_out = ∂L/∂out`: adds the block's
    /// parameter gradients into `grads` and returns `∂L/∂x_in` (empty for the
    /// first block, whose input is the data).
    fn block_backward(
        &self,
        b: usize,
        t: &BlockTape,
        g_out: &[f32],
        codes: &[usize],
        s: &[f32],
        grads: &mut [Vec<f32>],
    ) -> Vec<f32> {
        let (d, k, h) = (self.spec.dim, self.spec.n_codes, &self.spec.hidden);
        let n = s.len();
        let (w, at) = (&self.weights[b], At::new(&self.spec, b));
        let need_gx = b > 0;
        let mut ghead = vec![0.0f32; n * 2 * d];
        let mut gx = vec![0.0f32; if need_gx { n * d } else { 0 }];
        for r in 0..n {
            for i in 0..d {
                let j = r * d + i;
                let (go, e) = (g_out[j], t.e[j]);
                ghead[r * 2 * d + i] = -go * e;
                let ga = -go * t.out[j] + s[r];
                ghead[r * 2 * d + d + i] = if inside(t.a_raw[j]) { ga } else { 0.0 };
                if need_gx {
                    gx[j] = go * e;
                }
            }
        }
        let (hl, last) = (h[h.len() - 1], &t.hs[h.len() - 1]);
        let mut gheads = vec![0.0f32; 2 * d * hl];
        weight_grad(self.isa, &ghead, last, n, 2 * d, hl, &mut gheads);
        let (gm, ga) = gheads.split_at(d * hl);
        grads[at.wm()] = masked(gm, &self.masks.out);
        grads[at.wm() + 2] = masked(ga, &self.masks.out);
        let mut gbias = vec![0.0f32; 2 * d];
        column_sums(&ghead, 2 * d, &mut gbias);
        grads[at.wm() + 1] = gbias[..d].to_vec();
        grads[at.wm() + 3] = gbias[d..].to_vec();

        let mut gh = vec![0.0f32; n * hl];
        Gemm {
            m: n,
            k: 2 * d,
            q: hl,
            a: &ghead,
            rs: 2 * d,
            ks: 1,
            b: &w.heads,
            bias: None,
        }
        .run(self.isa, &mut gh);
        for l in (1..h.len()).rev() {
            relu_back(&t.hs[l], &mut gh);
            let (out, fan_in) = (h[l], h[l - 1]);
            let mut gw = vec![0.0f32; out * fan_in];
            weight_grad(self.isa, &gh, &t.hs[l - 1], n, out, fan_in, &mut gw);
            grads[at.w(l)] = masked(&gw, &self.masks.hidden[l]);
            column_sums(&gh, out, &mut grads[at.w(l) + 1]);
            let mut g_prev = vec![0.0f32; n * fan_in];
            Gemm {
                m: n,
                k: out,
                q: fan_in,
                a: &gh,
                rs: out,
                ks: 1,
                b: &w.hidden[l - 1].0,
                bias: None,
            }
            .run(self.isa, &mut g_prev);
            gh = g_prev;
        }
        relu_back(&t.hs[0], &mut gh);
        let mut gw1 = vec![0.0f32; h[0] * d];
        weight_grad(self.isa, &gh, &t.x_in, n, h[0], d, &mut gw1);
        grads[at.w1()] = masked(&gw1, &self.masks.hidden[0]);
        column_sums(&gh, h[0], &mut grads[at.b1()]);
        let gc = &mut grads[at.c()];
        for (row, &z) in gh.chunks_exact(h[0]).zip(codes) {
            row.iter().enumerate().for_each(|(j, g)| gc[j * k + z] += g);
        }
        if need_gx {
            let mut g1 = vec![0.0f32; n * d];
            Gemm {
                m: n,
                k: h[0],
                q: d,
                a: &gh,
                rs: h[0],
                ks: 1,
                b: &w.w1,
                bias: None,
            }
            .run(self.isa, &mut g1);
            gx.iter_mut().zip(&g1).for_each(|(g, v)| *g += v);
        }
        gx
    }

    /// `(∂m/∂x, ∂a/∂x)` of block `b` at the single row `x` with code `code`,
    /// each `D × D` row-major `[output i][input j]`, by the chain rule forward.
    pub(super) fn block_jacobian(&self, b: usize, x: &[f32], code: usize) -> (Vec<f32>, Vec<f32>) {
        let (d, h) = (self.spec.dim, &self.spec.hidden);
        let w = &self.weights[b];
        let t = self.block_forward(b, x.to_vec(), &[code], 1);
        // j[u][c] = ∂h_u/∂x_c of the current layer.
        let gate = |jac: &mut Vec<f32>, hs: &[f32]| {
            for (row, &hv) in jac.chunks_exact_mut(d).zip(hs) {
                if hv <= 0.0 {
                    row.fill(0.0);
                }
            }
        };
        let mut jac = w.w1.clone();
        gate(&mut jac, &t.hs[0]);
        for l in 1..h.len() {
            let mut next = matmul(&w.hidden[l - 1].0, &jac, h[l], h[l - 1], d);
            gate(&mut next, &t.hs[l]);
            jac = next;
        }
        let heads = matmul(&w.heads, &jac, 2 * d, h[h.len() - 1], d);
        let (dm, da) = heads.split_at(d * d);
        let mut da = da.to_vec();
        for (row, &a) in da.chunks_exact_mut(d).zip(&t.a_raw) {
            if !inside(a) {
                row.fill(0.0);
            }
        }
        (dm.to_vec(), da)
    }
}

/// `(rows × inner) · (inner × cols)`, row-major, for the small Jacobians.
fn matmul(a: &[f32], b: &[f32], rows: usize, inner: usize, cols: usize) -> Vec<f32> {
    let mut c = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for k in 0..inner {
            let av = a[r * inner + k];
            for j in 0..cols {
                c[r * cols + j] += av * b[k * cols + j];
            }
        }
    }
    c
}
