//! The shape of a CFDE (dimension, codes, hidden widths, blocks) and its validation.

use crate::nn::NnError;

/// Shape of a [`Cfde`](crate::nn::Cfde).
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
    pub(super) fn block_tensor_lens(&self) -> Vec<usize> {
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
