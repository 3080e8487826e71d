//! The taped forward pass through the MADE blocks, gradients, and the flat parameter layout.

use super::*;
use crate::nn::{Adam, NnError};
use dfdx::shapes::{Axes2, Axis, HasShape, Rank0};
use dfdx::tensor::{Cpu, Gradients, PutTape, SplitTape, Tape, TensorFromVec, Trace};
use dfdx::tensor_ops::{Backward, PermuteTo, SumTo, TryMatMul};

impl DfdxCfde {
    pub(super) fn check_inputs(&self, x: &[f32], codes: &[usize], n: usize) {
        layout::check_inputs(&self.spec, x, codes, n)
    }

    /// `(n, n_codes)` one-hot matrix of `codes`.
    pub(super) fn one_hot(&self, codes: &[usize]) -> Mat {
        let k = self.spec.n_codes;
        let mut buf = vec![0.0f32; codes.len() * k];
        for (r, &c) in codes.iter().enumerate() {
            buf[r * k + c] = 1.0;
        }
        self.dev.tensor_from_vec(buf, (codes.len(), k))
    }

    /// One MADE block: `(m, a)`, each `(n, D)`; `a` clamped to `[-A_MAX, A_MAX]`.
    pub(super) fn made_t<T: Tape<f32, Cpu>>(
        &self,
        blk: &Block,
        x: Mat<T>,
        z: &Mat,
    ) -> (Mat<T>, Mat<T>) {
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
    pub(super) fn log_prob_t<T: Tape<f32, Cpu>>(&self, x: Mat<T>, z: &Mat) -> Vector<T> {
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
    pub(super) fn grads(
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

    pub(super) fn apply(&mut self, grads: &[Vec<f32>], opt: &mut Adam) {
        let mut params = self.tensor_params();
        opt.step(&mut params, grads);
        self.set_tensor_params(&params);
    }

    pub(super) fn tensor_params(&self) -> Vec<Vec<f32>> {
        self.blocks.iter().flat_map(Block::parts).collect()
    }

    pub(super) fn set_tensor_params(&mut self, parts: &[Vec<f32>]) {
        let mut it = parts.iter().map(Vec::as_slice);
        for blk in &mut self.blocks {
            blk.set_parts(&mut it);
        }
    }

    /// Splits a flat vector into per-tensor buffers, checking the total length.
    pub(super) fn split_flat(&self, flat: &[f32]) -> Result<Vec<Vec<f32>>, NnError> {
        layout::split_flat(&self.spec, flat)
    }
}
