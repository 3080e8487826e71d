//! Input checks and the flat parameter layout, shared by the flow and its reference.

use super::*;

/// Panics unless `x` holds `n` rows of `spec.dim`.
pub(super) fn check_x(spec: &CfdeSpec, x: &[f32], n: usize) {
    let d = spec.dim;
    assert_eq!(
        Some(x.len()),
        n.checked_mul(d),
        "Cfde: `x` has length {}, expected n ({n}) × dim ({d})",
        x.len()
    );
}

/// [`check_x`], and one code below `n_codes` per row.
pub(super) fn check_inputs(spec: &CfdeSpec, x: &[f32], codes: &[usize], n: usize) {
    check_x(spec, x, n);
    assert_eq!(
        codes.len(),
        n,
        "Cfde: `codes` has length {}, expected n ({n})",
        codes.len()
    );
    let k = spec.n_codes;
    if let Some(bad) = codes.iter().find(|&&c| c >= k) {
        panic!("Cfde: code {bad} out of range (n_codes = {k})");
    }
}

/// Splits a flat parameter vector into per-tensor buffers, checking the total length.
pub(super) fn split_flat(spec: &CfdeSpec, flat: &[f32]) -> Result<Vec<Vec<f32>>, NnError> {
    let expected = spec.num_params();
    if flat.len() != expected {
        return Err(NnError::ParamLength {
            expected,
            got: flat.len(),
        });
    }
    let lens = spec.block_tensor_lens();
    let mut rest = flat;
    let mut parts = Vec::with_capacity(lens.len() * spec.blocks);
    for _ in 0..spec.blocks {
        for &len in &lens {
            let (head, tail) = rest.split_at(len);
            parts.push(head.to_vec());
            rest = tail;
        }
    }
    Ok(parts)
}
