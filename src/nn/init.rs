//! Orthogonal initialisation (Saxe et al. 2014), as `torch.nn.init.orthogonal_`
//! with a gain per layer and zero biases: the init SB3 uses for its actor-critic
//! networks. Generated in plain Rust (Box–Muller normals from ChaCha8, then
//! modified Gram–Schmidt in f64), so it is bit-identical on every machine.

use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Mlp, MlpSpec, NnError};

/// Uniform in the open interval (0, 1) from 53 random bits.
fn open_unit(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal by Box–Muller (one draw of the pair, the cosine branch).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = open_unit(rng);
    let u2 = open_unit(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A `rows × cols` matrix (row-major) with orthonormal rows (if `rows <= cols`)
/// or orthonormal columns (otherwise), times `gain`.
///
/// As PyTorch: the QR factorisation of a Gaussian matrix, made tall by
/// transposing if needed, with the signs fixed so that R has a positive
/// diagonal. Gram–Schmidt gives exactly that Q (its R diagonal is the norms).
fn orthogonal_matrix(rows: usize, cols: usize, gain: f64, rng: &mut ChaCha8Rng) -> Vec<f32> {
    // Draw in PyTorch's order: a rows × cols Gaussian, row-major.
    let a: Vec<f64> = (0..rows * cols).map(|_| normal(rng)).collect();
    let transpose = rows < cols;
    // Tall matrix m × k (m >= k) stored as k columns of length m.
    let (m, k) = if transpose {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let mut q: Vec<Vec<f64>> = (0..k)
        .map(|j| {
            (0..m)
                .map(|i| {
                    if transpose {
                        a[j * cols + i] // column j of Aᵀ = row j of A
                    } else {
                        a[i * cols + j]
                    }
                })
                .collect()
        })
        .collect();
    for j in 0..k {
        for p in 0..j {
            let (done, rest) = q.split_at_mut(j);
            let dot: f64 = done[p].iter().zip(&rest[0]).map(|(x, y)| x * y).sum();
            for (x, y) in rest[0].iter_mut().zip(&done[p]) {
                *x -= dot * y;
            }
        }
        let norm = q[j].iter().map(|x| x * x).sum::<f64>().sqrt();
        // A Gaussian matrix is full rank with probability 1; guard anyway.
        let norm = if norm > 0.0 { norm } else { 1.0 };
        for x in q[j].iter_mut() {
            *x /= norm;
        }
    }
    let mut w = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let v = if transpose { q[r][c] } else { q[c][r] };
            w[r * cols + c] = (gain * v) as f32;
        }
    }
    w
}

impl Mlp {
    /// An MLP with orthogonal weights, layer `i` scaled by `gains[i]`, and zero
    /// biases (SB3's actor-critic init: √2 for hidden layers, 0.01 for a policy
    /// head, 1 for a value head). Deterministic in `seed`; layers are drawn in
    /// order from one ChaCha8 stream.
    pub fn try_new_orthogonal(spec: &MlpSpec, gains: &[f64], seed: u64) -> Result<Mlp, NnError> {
        spec.validate()?;
        let widths = spec.widths();
        if gains.len() != widths.len() - 1 {
            return Err(NnError::InvalidSpec(format!(
                "orthogonal init needs one gain per layer ({}), got {}",
                widths.len() - 1,
                gains.len()
            )));
        }
        if let Some(g) = gains.iter().find(|g| !g.is_finite()) {
            return Err(NnError::InvalidSpec(format!(
                "orthogonal init gains must be finite, got {g}"
            )));
        }
        let mut mlp = Mlp::try_new(spec, seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = Vec::with_capacity(spec.num_params());
        for (io, &gain) in widths.windows(2).zip(gains) {
            let (fan_in, out) = (io[0], io[1]);
            params.extend(orthogonal_matrix(out, fan_in, gain, &mut rng));
            params.extend(std::iter::repeat_n(0.0f32, out));
        }
        mlp.set_params(&params)?;
        Ok(mlp)
    }
}

#[cfg(test)]
mod tests {
    use super::super::Activation;
    use super::*;

    fn spec(input: usize, hidden: &[usize], output: usize) -> MlpSpec {
        MlpSpec {
            input,
            hidden: hidden.to_vec(),
            output,
            hidden_activation: Activation::Tanh,
            output_activation: Activation::Identity,
        }
    }

    /// Max |G - gain² I| of the Gram matrix of the rows (wide) or columns (tall).
    fn orthogonality_error(w: &[f32], rows: usize, cols: usize, gain: f64) -> f64 {
        let wide = rows <= cols;
        let (k, len) = if wide { (rows, cols) } else { (cols, rows) };
        let at = |v: usize, i: usize| -> f64 {
            if wide {
                w[v * cols + i] as f64
            } else {
                w[i * cols + v] as f64
            }
        };
        let mut err: f64 = 0.0;
        for a in 0..k {
            for b in 0..k {
                let dot: f64 = (0..len).map(|i| at(a, i) * at(b, i)).sum();
                let want = if a == b { gain * gain } else { 0.0 };
                err = err.max((dot - want).abs());
            }
        }
        err
    }

    #[test]
    fn orthogonal_layers_have_scaled_orthonormal_rows_or_columns_and_zero_bias() {
        // 5 → 8 (tall W: 8 × 5), 8 → 3 (wide W: 3 × 8).
        let s = spec(5, &[8], 3);
        let m = Mlp::try_new_orthogonal(&s, &[2f64.sqrt(), 0.01], 7).expect("valid");
        let p = m.params();
        let (w1, rest) = p.split_at(8 * 5);
        let (b1, rest) = rest.split_at(8);
        let (w2, b2) = rest.split_at(3 * 8);
        assert!(orthogonality_error(w1, 8, 5, 2f64.sqrt()) < 1e-5);
        assert!(orthogonality_error(w2, 3, 8, 0.01) < 1e-7);
        assert!(b1.iter().chain(b2).all(|&b| b == 0.0));
        // Not trivially orthogonal (e.g. an identity): entries are spread out.
        assert!(w1.iter().filter(|x| x.abs() > 1e-3).count() > 30);
    }

    #[test]
    fn orthogonal_init_is_deterministic_and_seed_dependent() {
        let s = spec(4, &[6, 6], 2);
        let g = [1.0, 1.0, 1.0];
        let a = Mlp::try_new_orthogonal(&s, &g, 1).expect("valid").params();
        let b = Mlp::try_new_orthogonal(&s, &g, 1).expect("valid").params();
        let c = Mlp::try_new_orthogonal(&s, &g, 2).expect("valid").params();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn orthogonal_init_rejects_wrong_gain_count() {
        let s = spec(4, &[6], 2);
        assert!(matches!(
            Mlp::try_new_orthogonal(&s, &[1.0], 0),
            Err(NnError::InvalidSpec(_))
        ));
        assert!(matches!(
            Mlp::try_new_orthogonal(&s, &[1.0, f64::NAN], 0),
            Err(NnError::InvalidSpec(_))
        ));
    }
}
