//! The PPO-Lagrangian losses and their gradients w.r.t. the network outputs,
//! written by hand (the networks then pull them back with a vector-Jacobian product).

/// ln(2π).
pub const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// log N(a; μ, diag σ²) with σ = exp(log_std):
/// Σ_j −½ z_j² − log_std_j − ½ ln 2π, z_j = (a_j − μ_j) / σ_j.
pub fn gaussian_log_prob(a: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    a.iter()
        .zip(mean)
        .zip(log_std)
        .map(|((&a, &m), &s)| {
            let z = (a - m) * (-s).exp();
            -0.5 * z * z - s - 0.5 * LN_2PI
        })
        .sum()
}

/// Gradients of [`gaussian_log_prob`]: ∂/∂μ_j = z_j / σ_j and ∂/∂log_std_j = z_j² − 1,
/// written into `d_mean` and `d_log_std`.
pub fn gaussian_log_prob_grad(
    a: &[f64],
    mean: &[f64],
    log_std: &[f64],
    d_mean: &mut [f64],
    d_log_std: &mut [f64],
) {
    for j in 0..a.len().min(mean.len()).min(log_std.len()) {
        let inv_std = (-log_std[j]).exp();
        let z = (a[j] - mean[j]) * inv_std;
        if let Some(d) = d_mean.get_mut(j) {
            *d = z * inv_std;
        }
        if let Some(d) = d_log_std.get_mut(j) {
            *d = z * z - 1.0;
        }
    }
}

/// Entropy of the diagonal Gaussian: Σ_j ½ + ½ ln 2π + log_std_j.
pub fn gaussian_entropy(log_std: &[f64]) -> f64 {
    log_std.iter().map(|s| 0.5 + 0.5 * LN_2PI + s).sum()
}

/// One sample's Lagrangian surrogate and its derivative w.r.t. the new log-prob:
///
/// ℓ = (−min(r·A, clip(r, 1−ε, 1+ε)·A) + ν·A_c·r) / (1 + ν),  r = exp(log_ratio).
///
/// Where the clipped term is the minimum (and differs), it is constant in r.
/// Returns `(ℓ, ∂ℓ/∂log π)` (∂r/∂log π = r).
pub fn clipped_surrogate(
    log_ratio: f64,
    adv: f64,
    cost_adv: f64,
    nu: f64,
    clip: f64,
) -> (f64, f64) {
    let r = log_ratio.exp();
    let unclipped = r * adv;
    let clipped = r.clamp(1.0 - clip, 1.0 + clip) * adv;
    let (surr, d_surr) = if unclipped <= clipped {
        (unclipped, adv * r)
    } else {
        (clipped, 0.0)
    };
    let scale = 1.0 / (1.0 + nu);
    (
        (-surr + nu * cost_adv * r) * scale,
        (-d_surr + nu * cost_adv * r) * scale,
    )
}

/// One minibatch for the policy loss (row-major `b × act_dim` actions).
#[derive(Debug, Clone, Copy)]
pub struct PolicyMinibatch<'a> {
    /// The unclipped sampled actions.
    pub actions: &'a [f64],
    /// Log-probabilities of `actions` under the policy that collected them.
    pub logp_old: &'a [f64],
    /// Reward advantages (already normalised by the caller if wanted).
    pub adv: &'a [f64],
    /// Cost advantages (already centred by the caller if wanted).
    pub cost_adv: &'a [f64],
}

/// The policy loss of a minibatch with its gradients and diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyLoss {
    /// mean_i ℓ_i − ent_coef · entropy.
    pub loss: f64,
    /// ∂loss/∂μ, row-major `b × act_dim`.
    pub d_mean: Vec<f64>,
    /// ∂loss/∂log_std.
    pub d_log_std: Vec<f64>,
    /// SB3's estimator: mean((r − 1) − log r).
    pub approx_kl: f64,
    /// Fraction of samples with |r − 1| > ε.
    pub clip_fraction: f64,
    /// Entropy of the diagonal Gaussian (see [`gaussian_entropy`]).
    pub entropy: f64,
}

/// The PPO-Lagrangian policy loss of a minibatch at the policy means `mean`
/// (`b × act_dim`) and the state-independent `log_std`: the mean over the
/// batch of [`clipped_surrogate`] minus `ent_coef` × the entropy.
pub fn policy_loss(
    mean: &[f64],
    log_std: &[f64],
    mb: PolicyMinibatch<'_>,
    nu: f64,
    clip: f64,
    ent_coef: f64,
) -> PolicyLoss {
    let act = log_std.len();
    let b = mb.logp_old.len();
    let inv_std: Vec<f64> = log_std.iter().map(|s| (-s).exp()).collect();
    let mut d_mean = vec![0.0; b * act];
    let mut d_log_std = vec![0.0; act];
    let (mut loss, mut kl, mut clipped) = (0.0, 0.0, 0usize);
    let inv_b = if b > 0 { 1.0 / b as f64 } else { 0.0 };
    for i in 0..b {
        let a = &mb.actions[i * act..(i + 1) * act];
        let m = &mean[i * act..(i + 1) * act];
        let mut logp = 0.0;
        for j in 0..act {
            let z = (a[j] - m[j]) * inv_std[j];
            logp += -0.5 * z * z - log_std[j] - 0.5 * LN_2PI;
        }
        let log_ratio = logp - mb.logp_old[i];
        let (l, d_logp) = clipped_surrogate(log_ratio, mb.adv[i], mb.cost_adv[i], nu, clip);
        loss += l * inv_b;
        let w = d_logp * inv_b;
        let dm = &mut d_mean[i * act..(i + 1) * act];
        for j in 0..act {
            let z = (a[j] - m[j]) * inv_std[j];
            dm[j] = w * z * inv_std[j];
            d_log_std[j] += w * (z * z - 1.0);
        }
        let r = log_ratio.exp();
        kl += ((r - 1.0) - log_ratio) * inv_b;
        if (r - 1.0).abs() > clip {
            clipped += 1;
        }
    }
    let entropy = gaussian_entropy(log_std);
    loss -= ent_coef * entropy;
    for d in d_log_std.iter_mut() {
        *d -= ent_coef;
    }
    PolicyLoss {
        loss,
        d_mean,
        d_log_std,
        approx_kl: kl,
        clip_fraction: clipped as f64 * inv_b,
        entropy,
    }
}

/// `coef · mean((v − target)²)`: returns the unscaled MSE and ∂/∂v = 2·coef·(v − target)/b.
pub fn value_loss(pred: &[f32], target: &[f64], coef: f64) -> (f64, Vec<f32>) {
    let b = pred.len().min(target.len());
    if b == 0 {
        return (0.0, vec![0.0; pred.len()]);
    }
    let inv_b = 1.0 / b as f64;
    let mut mse = 0.0;
    let grad = pred
        .iter()
        .zip(target)
        .map(|(&v, &t)| {
            let d = v as f64 - t;
            mse += d * d * inv_b;
            (2.0 * coef * d * inv_b) as f32
        })
        .collect();
    (mse, grad)
}

/// Scales the gradient pieces together so their global L2 norm is at most
/// `max_norm` (PyTorch's `clip_grad_norm_`: factor `max_norm / (norm + 1e-6)`
/// when below 1). Returns the norm before clipping.
pub fn clip_grad_norm(parts: &mut [&mut [f32]], max_norm: f64) -> f64 {
    let norm = parts
        .iter()
        .flat_map(|p| p.iter())
        .map(|&g| (g as f64) * (g as f64))
        .sum::<f64>()
        .sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for p in parts.iter_mut() {
            for g in p.iter_mut() {
                *g = (*g as f64 * coef) as f32;
            }
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn gaussian_log_prob_hand_values_and_finite_differences() {
        // Standard normal at 1: −½ − ½ ln 2π.
        let lp = gaussian_log_prob(&[1.0], &[0.0], &[0.0]);
        assert!(close(lp, -0.5 - 0.5 * LN_2PI, 1e-15));
        // σ = 2, a − μ = 3 → z = 1.5: −1.125 − ln 2 − ½ ln 2π; plus a standard
        // normal dimension at its mean: −½ ln 2π.
        let lp = gaussian_log_prob(&[4.0, -1.0], &[1.0, -1.0], &[2f64.ln(), 0.0]);
        assert!(close(lp, -1.125 - 2f64.ln() - LN_2PI, 1e-14));

        let a = [0.3, -1.2, 2.0];
        let m = [-0.1, -0.4, 1.1];
        let s = [0.2, -0.7, 0.5];
        let (mut dm, mut ds) = ([0.0; 3], [0.0; 3]);
        gaussian_log_prob_grad(&a, &m, &s, &mut dm, &mut ds);
        let h = 1e-6;
        for j in 0..3 {
            let (mut mp, mut mm) = (m, m);
            mp[j] += h;
            mm[j] -= h;
            let fd = (gaussian_log_prob(&a, &mp, &s) - gaussian_log_prob(&a, &mm, &s)) / (2.0 * h);
            assert!(close(dm[j], fd, 1e-7), "d mean {j}: {} vs {fd}", dm[j]);
            let (mut sp, mut sm) = (s, s);
            sp[j] += h;
            sm[j] -= h;
            let fd = (gaussian_log_prob(&a, &m, &sp) - gaussian_log_prob(&a, &m, &sm)) / (2.0 * h);
            assert!(close(ds[j], fd, 1e-7), "d log_std {j}: {} vs {fd}", ds[j]);
        }
        // Entropy of N(0, 1) in one dimension: ½(1 + ln 2π).
        assert!(close(gaussian_entropy(&[0.0]), 0.5 * (1.0 + LN_2PI), 1e-15));
    }

    /// ν = 1 halves everything; ε = 0.2; cost advantage 0.5.
    #[test]
    fn clipped_surrogate_hand_values_inside_and_outside_the_clip_range() {
        let (nu, eps, ac) = (1.0, 0.2, 0.5);
        let cases = [
            // (ratio, A, loss, dloss/dlogp)
            // inside: −r·A + ν·A_c·r = −2.2 + 0.55; gradient the same (linear in r).
            (1.1, 2.0, (-2.2 + 0.55) / 2.0, (-2.2 + 0.55) / 2.0),
            // above 1+ε with A > 0: clipped 1.2·2 = 2.4 is the min, constant.
            (1.5, 2.0, (-2.4 + 0.75) / 2.0, 0.75 / 2.0),
            // below 1−ε with A > 0: unclipped 0.5·2 = 1 is the min, live.
            (0.5, 2.0, (-1.0 + 0.25) / 2.0, (-1.0 + 0.25) / 2.0),
            // below 1−ε with A < 0: clipped 0.8·(−2) = −1.6 is the min, constant.
            (0.5, -2.0, (1.6 + 0.25) / 2.0, 0.25 / 2.0),
            // above 1+ε with A < 0: unclipped 1.5·(−2) = −3 is the min, live.
            (1.5, -2.0, (3.0 + 0.75) / 2.0, (3.0 + 0.75) / 2.0),
        ];
        for (r, a, want_l, want_d) in cases {
            let (l, d) = clipped_surrogate(f64::ln(r), a, ac, nu, eps);
            assert!(close(l, want_l, 1e-14), "r={r} A={a}: loss {l} vs {want_l}");
            assert!(close(d, want_d, 1e-14), "r={r} A={a}: grad {d} vs {want_d}");
            // And by finite differences in log π.
            let h = 1e-7;
            let fd = (clipped_surrogate(f64::ln(r) + h, a, ac, nu, eps).0
                - clipped_surrogate(f64::ln(r) - h, a, ac, nu, eps).0)
                / (2.0 * h);
            assert!(close(d, fd, 1e-6), "r={r} A={a}: grad {d} vs fd {fd}");
        }
        // ν = 0: the plain PPO surrogate.
        assert!(close(
            clipped_surrogate(f64::ln(1.1), 2.0, 5.0, 0.0, 0.2).0,
            -2.2,
            1e-14
        ));
    }

    struct Fixture {
        mean: Vec<f64>,
        log_std: Vec<f64>,
        actions: Vec<f64>,
        logp_old: Vec<f64>,
        adv: Vec<f64>,
        cost_adv: Vec<f64>,
    }

    fn minibatch_fixture() -> Fixture {
        // 5 samples, 2 action dims.
        let mean = vec![0.1, -0.3, 0.5, 0.2, -0.8, 0.0, 0.3, 0.3, 1.0, -1.0];
        let log_std = vec![-0.3, 0.2];
        let actions = vec![0.4, -0.1, 0.2, 0.9, -0.5, -0.6, 0.0, 0.1, 1.5, -0.2];
        // Old log-probs placing the ratios at 1.1, 1.5, 0.5, 0.9, 0.7 (some clipped).
        let ratios = [1.1, 1.5, 0.5, 0.9, 0.7];
        let logp_old: Vec<f64> = (0..5)
            .map(|i| {
                gaussian_log_prob(
                    &actions[2 * i..2 * i + 2],
                    &mean[2 * i..2 * i + 2],
                    &log_std,
                ) - f64::ln(ratios[i])
            })
            .collect();
        Fixture {
            mean,
            log_std,
            actions,
            logp_old,
            adv: vec![1.0, 2.0, -1.5, 0.5, -0.7],
            cost_adv: vec![0.2, -0.4, 0.3, 0.0, 1.0],
        }
    }

    #[test]
    fn policy_loss_gradients_match_finite_differences() {
        let Fixture {
            mean,
            log_std,
            actions,
            logp_old,
            adv,
            cost_adv,
        } = minibatch_fixture();
        let (nu, eps, ent) = (0.7, 0.2, 0.01);
        let loss_at = |m: &[f64], s: &[f64]| {
            let mb = PolicyMinibatch {
                actions: &actions,
                logp_old: &logp_old,
                adv: &adv,
                cost_adv: &cost_adv,
            };
            policy_loss(m, s, mb, nu, eps, ent)
        };
        let out = loss_at(&mean, &log_std);
        // Ratios 1.5 (A > 0) and 0.5 (A < 0) are clipped; 0.7 (A < 0) too (|r−1| > ε).
        assert!(close(out.clip_fraction, 3.0 / 5.0, 1e-12));
        let want_kl = [1.1f64, 1.5, 0.5, 0.9, 0.7]
            .iter()
            .map(|r| (r - 1.0) - r.ln())
            .sum::<f64>()
            / 5.0;
        assert!(close(out.approx_kl, want_kl, 1e-12));
        // Hand value of the loss: mean of the per-sample surrogates − ent·H.
        let want_loss = [1.1f64, 1.5, 0.5, 0.9, 0.7]
            .iter()
            .enumerate()
            .map(|(i, r)| clipped_surrogate(r.ln(), adv[i], cost_adv[i], nu, eps).0)
            .sum::<f64>()
            / 5.0
            - ent * gaussian_entropy(&log_std);
        assert!(close(out.loss, want_loss, 1e-12));

        let h = 1e-6;
        for k in 0..mean.len() {
            let (mut p, mut m) = (mean.clone(), mean.clone());
            p[k] += h;
            m[k] -= h;
            let fd = (loss_at(&p, &log_std).loss - loss_at(&m, &log_std).loss) / (2.0 * h);
            assert!(
                close(out.d_mean[k], fd, 1e-6),
                "d mean {k}: {} vs {fd}",
                out.d_mean[k]
            );
        }
        for j in 0..log_std.len() {
            let (mut p, mut m) = (log_std.clone(), log_std.clone());
            p[j] += h;
            m[j] -= h;
            let fd = (loss_at(&mean, &p).loss - loss_at(&mean, &m).loss) / (2.0 * h);
            assert!(
                close(out.d_log_std[j], fd, 1e-6),
                "d log_std {j}: {} vs {fd}",
                out.d_log_std[j]
            );
        }
        // A clipped sample (index 1: r = 1.5, A > 0) passes no reward gradient,
        // only the cost term ν·A_c·r/(1+ν) through d log π.
        let mut dm = [0.0; 2];
        let mut ds = [0.0; 2];
        gaussian_log_prob_grad(&actions[2..4], &mean[2..4], &log_std, &mut dm, &mut ds);
        let w = nu * cost_adv[1] * 1.5 / (1.0 + nu) / 5.0;
        assert!(close(out.d_mean[2], w * dm[0], 1e-9));
        assert!(close(out.d_mean[3], w * dm[1], 1e-9));
    }

    #[test]
    fn value_loss_and_gradient() {
        let pred = [1.0f32, -2.0, 0.5];
        let target = [0.0, -1.0, 0.5];
        let (mse, g) = value_loss(&pred, &target, 0.5);
        assert!(close(mse, 2.0 / 3.0, 1e-12));
        // 2·0.5·(v − t)/3.
        let want = [1.0 / 3.0, -1.0 / 3.0, 0.0];
        for (g, w) in g.iter().zip(want) {
            assert!((*g as f64 - w).abs() < 1e-7, "{g} vs {w}");
        }
    }

    #[test]
    fn clip_grad_norm_scales_only_above_the_limit() {
        let mut a = [3.0f32];
        let mut b = [4.0f32];
        let n = clip_grad_norm(&mut [&mut a, &mut b], 1.0);
        assert_eq!(n, 5.0);
        let c = 1.0 / (5.0 + 1e-6);
        assert!((a[0] as f64 - 3.0 * c).abs() < 1e-7 && (b[0] as f64 - 4.0 * c).abs() < 1e-7);
        let mut a = [0.3f32, 0.4];
        let n = clip_grad_norm(&mut [&mut a], 1.0);
        assert!((n - 0.5).abs() < 1e-7);
        assert_eq!(a, [0.3, 0.4]);
    }
}
