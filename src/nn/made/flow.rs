//! Building a CFDE and its public API: log-densities, training steps, gradients, Jacobians and parameters.

use super::*;
use crate::nn::Adam;

impl Cfde {
    /// Deterministic init from `seed` (see `init.rs`: one ChaCha8 stream,
    /// PyTorch's `Linear` bounds, heads near zero so the flow starts close to
    /// the identity, masked entries stored as 0).
    pub fn new(spec: &CfdeSpec, seed: u64) -> Result<Cfde, NnError> {
        spec.validate()?;
        let masks = init::masks(spec);
        let parts = init::initial_parts(spec, &masks, seed)?;
        let mut cfde = Cfde {
            spec: spec.clone(),
            parts,
            masks,
            weights: Vec::new(),
            isa: Isa::detect(),
        };
        cfde.refresh();
        Ok(cfde)
    }

    /// Rebuilds the masked weights from the parameters.
    fn refresh(&mut self) {
        self.weights = (0..self.spec.blocks)
            .map(|b| pass::Weights::new(&self.spec, &self.masks, &self.parts, b))
            .collect();
    }

    /// The flow's shape.
    pub fn spec(&self) -> &CfdeSpec {
        &self.spec
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.spec.num_params()
    }

    /// `log p(x_r | codes[r])` for each of the `n` rows of `x` (row-major `n × dim`).
    ///
    /// # Panics
    /// If `x.len() != n · dim`, `codes.len() != n` or a code is `≥ n_codes`.
    pub fn log_prob(&self, x: &[f32], codes: &[usize], n: usize) -> Vec<f32> {
        layout::check_inputs(&self.spec, x, codes, n);
        if n == 0 {
            return Vec::new();
        }
        self.forward(x, codes, n, false).0
    }

    /// `n × n_codes` row-major: entry `[r, k]` is `log p(x_r | k)`; one batched
    /// pass over `n · n_codes` rows.
    ///
    /// # Panics
    /// If `x.len() != n · dim`.
    pub fn log_prob_all(&self, x: &[f32], n: usize) -> Vec<f32> {
        layout::check_x(&self.spec, x, n);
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
        self.forward(&xs, &codes, n * k, false).0
    }

    /// One Adam step on the mean negative log-likelihood of the batch; returns
    /// that NLL (computed before the step). `n == 0` returns 0 and takes no step.
    ///
    /// # Panics
    /// On bad input lengths or codes (see [`Cfde::log_prob`]), or if `opt` was
    /// used with another model.
    pub fn train_step(&mut self, x: &[f32], codes: &[usize], n: usize, opt: &mut Adam) -> f32 {
        layout::check_inputs(&self.spec, x, codes, n);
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
        layout::check_inputs(&self.spec, x, codes, n);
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

    fn apply(&mut self, grads: &[Vec<f32>], opt: &mut Adam) {
        opt.step(&mut self.parts, grads);
        self.refresh();
    }

    /// Mean NLL of the batch and its gradient w.r.t. all parameters, flattened
    /// in [`Cfde::params`] order (masked weight entries get exactly 0).
    /// `n == 0` gives `(0, zeros)`.
    ///
    /// # Panics
    /// On bad input lengths or codes (see [`Cfde::log_prob`]).
    pub fn nll_grad(&self, x: &[f32], codes: &[usize], n: usize) -> (f32, Vec<f32>) {
        layout::check_inputs(&self.spec, x, codes, n);
        if n == 0 {
            return (0.0, vec![0.0; self.num_params()]);
        }
        let (nll, g) = self.grads(x, codes, None, n);
        (nll, g.concat())
    }

    /// Jacobian of block `block`'s MADE outputs w.r.t. its input, at the single
    /// point `x` (length `dim`) with code `code`: returns `(dm, da)`, each
    /// `dim × dim` row-major `[output i][input j]`, exact (the chain rule
    /// through the masked layers, the ReLUs' and the clamp's gates).
    ///
    /// # Panics
    /// If `block ≥ blocks`, `x.len() != dim` or `code ≥ n_codes`.
    pub fn made_jacobian(&self, block: usize, x: &[f32], code: usize) -> (Vec<f32>, Vec<f32>) {
        assert!(
            block < self.spec.blocks,
            "Cfde::made_jacobian: block {block} out of range (blocks = {})",
            self.spec.blocks
        );
        layout::check_inputs(&self.spec, x, &[code], 1);
        self.block_jacobian(block, x, code)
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
        self.parts.concat()
    }

    /// Inverse of [`Cfde::params`]; a wrong length is an error and changes nothing.
    pub fn set_params(&mut self, p: &[f32]) -> Result<(), NnError> {
        self.parts = layout::split_flat(&self.spec, p)?;
        self.refresh();
        Ok(())
    }

    /// Block `block`'s outputs `(m, a)` (the clamped log-scales) on `n` rows.
    #[cfg(test)]
    pub(super) fn block_outputs(
        &self,
        block: usize,
        x: &[f32],
        codes: &[usize],
    ) -> (Vec<f32>, Vec<f32>) {
        let t = self.block_forward(block, x.to_vec(), codes, codes.len());
        (t.m, t.a_raw.iter().map(|&a| pass::clamp_a(a)).collect())
    }

    /// Runs on the portable kernels (the build for CPUs without AVX2 and FMA).
    #[cfg(test)]
    pub(super) fn with_portable_kernels(mut self) -> Cfde {
        self.isa = Isa::Portable;
        self
    }
}
