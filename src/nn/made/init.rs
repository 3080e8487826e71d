//! The MADE masks and the seeded initial parameters, in [`Cfde::params`] order.
//!
//! Shared by the flow and its dfdx reference, so both start from the same bits.

use super::*;
use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The 0/1 masks of every block (the same for all blocks), row-major `(out, in)`.
#[derive(Debug, Clone)]
pub(super) struct Masks {
    /// `hidden[0]` is `(hidden[0], D)`; `hidden[l]` is `(hidden[l], hidden[l-1])`.
    pub(super) hidden: Vec<Vec<f32>>,
    /// `(D, hidden_last)`, shared by both heads.
    pub(super) out: Vec<f32>,
}

/// MADE degree of hidden unit `k` for input dimension `d`.
pub(super) fn hidden_degree(k: usize, d: usize) -> usize {
    if d >= 2 {
        k % (d - 1) + 1
    } else {
        0
    }
}

/// The masks of `spec`: inputs have degrees `1..=D`, hidden unit `k` degree
/// [`hidden_degree`]; a hidden weight `[k, j]` is kept iff `deg(k) ≥ deg(j)`,
/// an output weight `[i, k]` iff `i + 1 > deg(k)`.
pub(super) fn masks(spec: &CfdeSpec) -> Masks {
    let d = spec.dim;
    let mut prev_deg: Vec<usize> = (1..=d).collect();
    let mut hidden = Vec::with_capacity(spec.hidden.len());
    for &h in &spec.hidden {
        let deg: Vec<usize> = (0..h).map(|k| hidden_degree(k, d)).collect();
        hidden.push(
            deg.iter()
                .flat_map(|&dk| prev_deg.iter().map(move |&pj| (dk >= pj) as u8 as f32))
                .collect(),
        );
        prev_deg = deg;
    }
    let out = (0..d)
        .flat_map(|i| prev_deg.iter().map(move |&mk| (i + 1 > mk) as u8 as f32))
        .collect();
    Masks { hidden, out }
}

/// Uniform sample in `[-bound, bound)` from 53 random bits (same mapping as
/// `backend.rs`, so the stream is pinned by this code and ChaCha8 alone).
pub(super) fn uniform(rng: &mut ChaCha8Rng, bound: f64) -> f32 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    ((2.0 * u - 1.0) * bound) as f32
}

/// Every block's tensors, from one ChaCha8 stream seeded by `seed`, in
/// [`Cfde::params`] order: every hidden weight and bias from
/// U(±1/sqrt(fan_in)) (PyTorch's default `Linear` init; `fan_in` excludes the
/// code), the code matrix `C` from U(±1/sqrt(n_codes)), both output heads'
/// weights and biases from U(±[`HEAD_INIT`]) so the initial flow is close to
/// the identity. Masked weight entries are stored as 0.
pub(super) fn initial_parts(
    spec: &CfdeSpec,
    masks: &Masks,
    seed: u64,
) -> Result<Vec<Vec<f32>>, NnError> {
    spec.validate()?;
    let (d, hidden) = (spec.dim, &spec.hidden);
    let Some(&hl) = hidden.last() else {
        return Err(NnError::InvalidSpec(
            "cfde: hidden must be non-empty".into(),
        ));
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |len: usize, bound: f64, mask: Option<&[f32]>| -> Vec<f32> {
        let mut v: Vec<f32> = (0..len).map(|_| uniform(&mut rng, bound)).collect();
        if let Some(m) = mask {
            v.iter_mut().zip(m).for_each(|(w, &m)| *w *= m);
        }
        v
    };
    let inv_sqrt = |n: usize| 1.0 / (n as f64).sqrt();
    let mut parts = Vec::with_capacity(spec.blocks * (2 * hidden.len() + 5));
    for _ in 0..spec.blocks {
        let h0 = hidden[0];
        parts.push(draw(h0 * d, inv_sqrt(d), Some(&masks.hidden[0])));
        parts.push(draw(h0, inv_sqrt(d), None));
        parts.push(draw(h0 * spec.n_codes, inv_sqrt(spec.n_codes), None));
        for l in 1..hidden.len() {
            let (out, fan_in) = (hidden[l], hidden[l - 1]);
            parts.push(draw(out * fan_in, inv_sqrt(fan_in), Some(&masks.hidden[l])));
            parts.push(draw(out, inv_sqrt(fan_in), None));
        }
        parts.push(draw(d * hl, HEAD_INIT, Some(&masks.out)));
        parts.push(draw(d, HEAD_INIT, None));
        parts.push(draw(d * hl, HEAD_INIT, Some(&masks.out)));
        parts.push(draw(d, HEAD_INIT, None));
    }
    Ok(parts)
}
