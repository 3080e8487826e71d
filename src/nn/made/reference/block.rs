//! One MADE block's tensors, and the masks, init and masked layers they are used with.

use super::*;
use dfdx::shapes::{Axes2, Axis, HasShape};
use dfdx::tensor::{Cpu, Gradients, PutTape, SplitTape, Tape};
use dfdx::tensor_ops::{BroadcastTo, PermuteTo, TryMatMul};

/// Parameters of one MADE block.
#[derive(Clone)]
pub(super) struct Block {
    /// `(hidden[0], D)` input weight (masked by `masks[0]`).
    pub(super) w1: Mat,
    /// `(hidden[0],)`.
    pub(super) b1: Vector,
    /// `(hidden[0], n_codes)` code weight, unmasked and bias-free.
    pub(super) c: Mat,
    /// Further hidden layers `l ≥ 1`: weight `(hidden[l], hidden[l-1])` (masked by
    /// `masks[l]`) and bias `(hidden[l],)`.
    pub(super) hidden: Vec<(Mat, Vector)>,
    /// Mean head `(D, hidden_last)` and bias `(D,)`.
    pub(super) wm: Mat,
    pub(super) bm: Vector,
    /// Log-scale head `(D, hidden_last)` and bias `(D,)`.
    pub(super) wa: Mat,
    pub(super) ba: Vector,
}

impl Block {
    pub(super) fn parts(&self) -> Vec<Vec<f32>> {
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

    pub(super) fn grad_parts(&self, g: &Gradients<f32, Cpu>) -> Vec<Vec<f32>> {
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
    pub(super) fn set_parts<'a>(&mut self, parts: &mut impl Iterator<Item = &'a [f32]>) {
        let mut next = || parts.next().expect("DfdxCfde: parameter parts exhausted");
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

/// Moves the tape of `h` onto `w ⊙ mask` (so the masking is recorded and the
/// weight's gradient is masked too), then back onto `h`. Returns `h` and the
/// tape-free masked weight.
pub(super) fn masked<T: Tape<f32, Cpu>>(h: Mat<T>, w: &Mat, mask: &Mat) -> (Mat<T>, Mat) {
    let (h, tape) = h.split_tape();
    let (wm, tape) = (w.clone().put_tape(tape) * mask.clone()).split_tape();
    (h.put_tape(tape), wm)
}

/// `h · wᵀ + b` (b broadcast over rows); `w` is `(out, in)`.
pub(super) fn affine<T: Tape<f32, Cpu>>(h: Mat<T>, w: Mat, b: &Vector) -> Mat<T> {
    let n = h.shape().0;
    let out = b.shape().0;
    // Transposed view of W: gemm reads it through strides, no copy.
    let wt = w.permute::<(usize, usize), Axes2<1, 0>>();
    let b = b
        .clone()
        .broadcast_like::<(usize, usize), Axis<0>>(&(n, out));
    h.matmul(wt) + b
}
