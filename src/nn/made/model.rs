//! Building a CFDE and its public API: log-densities, training steps, gradients, Jacobians and parameters.

use super::*;
use crate::nn::backend::single_threaded_matmul;
use crate::nn::{Adam, NnError};
use dfdx::shapes::Rank0;
use dfdx::tensor::{Cpu, Gradients, TensorFromVec, Trace};
use dfdx::tensor_ops::{Backward, SumTo};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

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
}
