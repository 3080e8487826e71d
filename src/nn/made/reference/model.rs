//! The reference flow's construction and API: log-densities, training steps, gradients, Jacobians and parameters.

use super::*;
use crate::nn::backend::single_threaded_matmul;
use crate::nn::{Adam, NnError};
use dfdx::shapes::Rank0;
use dfdx::tensor::{Cpu, Gradients, TensorFromVec, Trace};
use dfdx::tensor_ops::{Backward, SumTo};

impl DfdxCfde {
    /// The same initial parameters as [`Cfde::new`] (one shared init), as dfdx tensors.
    pub fn new(spec: &CfdeSpec, seed: u64) -> Result<DfdxCfde, NnError> {
        spec.validate()?;
        single_threaded_matmul();
        let dev = Cpu::default();
        let d = spec.dim;
        let hidden = &spec.hidden;
        let m = init::masks(spec);
        let parts = init::initial_parts(spec, &m, seed)?;
        let hl = m.out.len() / d;
        let per_block = spec.block_tensor_lens().len();
        let blocks = parts
            .chunks(per_block)
            .map(|p| {
                let mat =
                    |i: usize, shape: (usize, usize)| dev.tensor_from_vec(p[i].clone(), shape);
                let vec = |i: usize| dev.tensor_from_vec(p[i].clone(), (p[i].len(),));
                let layers = (1..hidden.len())
                    .map(|l| (mat(1 + 2 * l, (hidden[l], hidden[l - 1])), vec(2 + 2 * l)))
                    .collect();
                let h = 1 + 2 * hidden.len();
                Block {
                    w1: mat(0, (hidden[0], d)),
                    b1: vec(1),
                    c: mat(2, (hidden[0], spec.n_codes)),
                    hidden: layers,
                    wm: mat(h, (d, hl)),
                    bm: vec(h + 1),
                    wa: mat(h + 2, (d, hl)),
                    ba: vec(h + 3),
                }
            })
            .collect();
        let mut prev = d;
        let masks = m
            .hidden
            .into_iter()
            .zip(hidden)
            .map(|(buf, &h)| {
                let t = dev.tensor_from_vec(buf, (h, prev));
                prev = h;
                t
            })
            .collect();
        let out_mask = dev.tensor_from_vec(m.out, (d, hl));
        let rev_buf = (0..d * d)
            .map(|k| (k / d + k % d == d - 1) as u8 as f32)
            .collect();
        let rev = dev.tensor_from_vec(rev_buf, (d, d));
        Ok(DfdxCfde {
            spec: spec.clone(),
            dev,
            blocks,
            masks,
            out_mask,
            rev,
        })
    }

    /// The flow's shape.
    pub fn spec(&self) -> &CfdeSpec {
        &self.spec
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.spec.num_params()
    }

    /// As [`Cfde::log_prob`].
    pub fn log_prob(&self, x: &[f32], codes: &[usize], n: usize) -> Vec<f32> {
        self.check_inputs(x, codes, n);
        if n == 0 {
            return Vec::new();
        }
        let xt = self.dev.tensor_from_vec(x.to_vec(), (n, self.spec.dim));
        self.log_prob_t(xt, &self.one_hot(codes)).as_vec()
    }

    /// As [`Cfde::train_step`].
    pub fn train_step(&mut self, x: &[f32], codes: &[usize], n: usize, opt: &mut Adam) -> f32 {
        self.check_inputs(x, codes, n);
        if n == 0 {
            return 0.0;
        }
        let (nll, grads) = self.grads(x, codes, None, n);
        self.apply(&grads, opt);
        nll
    }

    /// As [`Cfde::nll_grad`].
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

    /// All parameters, in [`Cfde::params`] order.
    pub fn params(&self) -> Vec<f32> {
        self.tensor_params().concat()
    }

    /// Inverse of [`Cfde::params`]; a wrong length is an error and changes nothing.
    pub fn set_params(&mut self, p: &[f32]) -> Result<(), NnError> {
        let parts = self.split_flat(p)?;
        self.set_tensor_params(&parts);
        Ok(())
    }
}
