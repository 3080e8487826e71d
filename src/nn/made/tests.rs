//! Tests of the CFDE: autoregressive structure, exact densities, gradients and determinism.

use super::init::hidden_degree;
use super::*;
use crate::nn::AdamConfig;
use crate::nn::{Adam, NnError};
use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn spec(dim: usize, n_codes: usize, hidden: &[usize], blocks: usize) -> CfdeSpec {
    CfdeSpec {
        dim,
        n_codes,
        hidden: hidden.to_vec(),
        blocks,
    }
}

/// Standard normal samples (Box–Muller, f64) from a seeded ChaCha8 stream.
struct Gauss(ChaCha8Rng);
impl Gauss {
    fn new(seed: u64) -> Gauss {
        Gauss(ChaCha8Rng::seed_from_u64(seed))
    }
    fn unit(&mut self) -> f64 {
        ((self.0.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u1, u2) = (self.unit(), self.unit());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn adam(lr: f64) -> Adam {
    Adam::new(AdamConfig {
        lr,
        ..AdamConfig::default()
    })
}

#[test]
fn made_jacobian_is_strictly_lower_triangular() {
    let d = 4;
    for (seed, hidden) in [(0u64, vec![64, 64]), (1, vec![16]), (2, vec![8, 7, 9])] {
        let cfde = Cfde::new(&spec(d, 3, &hidden, 3), seed).unwrap();
        // Bigger heads than the near-identity init, so the lower triangle is clearly nonzero.
        let p: Vec<f32> = cfde.params().iter().map(|v| v * 30.0).collect();
        let mut cfde = cfde;
        cfde.set_params(&p).unwrap();
        let mut g = Gauss::new(seed + 100);
        let x: Vec<f32> = (0..d).map(|_| g.next() as f32).collect();
        for block in 0..3 {
            for code in 0..3 {
                let (dm, da) = cfde.made_jacobian(block, &x, code);
                assert_eq!((dm.len(), da.len()), (d * d, d * d));
                let mut nonzero = 0;
                for i in 0..d {
                    for j in 0..d {
                        for (name, jac) in [("dm", &dm), ("da", &da)] {
                            let v = jac[i * d + j];
                            if j >= i {
                                assert_eq!(v, 0.0, "{name}[{i}][{j}] block {block} = {v}");
                            } else if v != 0.0 {
                                nonzero += 1;
                            }
                        }
                    }
                }
                // 6 strictly-lower entries per head; ReLU may kill a few, and
                // at this scale the clamp can saturate a (da = 0), so ask for
                // half of one head's.
                assert!(
                    nonzero >= 3,
                    "block {block}: only {nonzero} nonzero entries"
                );
            }
        }
    }
}

#[test]
fn made_jacobian_matches_finite_differences() {
    // Guards the autograd Jacobian itself (so test 1 cannot pass vacuously).
    let d = 3;
    let mut cfde = Cfde::new(&spec(d, 2, &[12, 10], 2), 5).unwrap();
    let p: Vec<f32> = cfde.params().iter().map(|v| v * 30.0).collect();
    cfde.set_params(&p).unwrap();
    let x = [0.3f32, -0.7, 1.1];
    let (dm, da) = cfde.made_jacobian(1, &x, 1);
    let eval = |xv: &[f32]| cfde.block_outputs(1, xv, &[1]);
    let eps = 1e-3f32;
    for j in 0..d {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += eps;
        xm[j] -= eps;
        let ((mp, ap), (mm, am)) = (eval(&xp), eval(&xm));
        for i in 0..d {
            let fd_m = (mp[i] - mm[i]) / (2.0 * eps);
            let fd_a = (ap[i] - am[i]) / (2.0 * eps);
            assert!((fd_m - dm[i * d + j]).abs() < 2e-2, "dm[{i}][{j}]");
            assert!((fd_a - da[i * d + j]).abs() < 2e-2, "da[{i}][{j}]");
        }
    }
}

fn log_normal(x: f64, mu: f64, sigma: f64) -> f64 {
    let z = (x - mu) / sigma;
    -0.5 * z * z - sigma.ln() - HALF_LN_2PI
}

#[test]
fn log_prob_closed_form_one_block_d2() {
    // One block, D = 2, one code, one hidden unit (degree 1: sees x_0 only,
    // feeds output 1 only). Layout (see `params`):
    //   [W_1 (1×2), b_1 (1), C (1×1), W_m (2×1), b_m (2), W_a (2×1), b_a (2)]
    // h = relu(x_0 + 10) = x_0 + 10 for x_0 > −10;
    // m = (μ0, c·h + μ1 − 10c) = (μ0, c·x_0 + μ1);  a = (ln σ0, ln σ1).
    let (mu0, s0, c, mu1, s1) = (0.5f64, 1.5f64, -0.8f64, 0.25f64, 0.6f64);
    let mut cfde = Cfde::new(&spec(2, 1, &[1], 1), 0).unwrap();
    assert_eq!(cfde.num_params(), 12);
    #[rustfmt::skip]
    let p = [
        1.0, 0.0,                                // W_1: x_0 → h (x_1 entry is masked anyway)
        10.0,                                    // b_1
        0.0,                                     // C
        0.0, c as f32,                           // W_m: only output 1 sees h
        mu0 as f32, (mu1 - 10.0 * c) as f32,     // b_m
        0.0, 0.0,                                // W_a
        s0.ln() as f32, s1.ln() as f32,          // b_a
    ];
    cfde.set_params(&p).unwrap();
    let pts = [
        [0.0f32, 0.0],
        [1.3, -0.4],
        [-2.5, 3.0],
        [4.0, -1.0],
        [-0.1, 0.7],
    ];
    let x: Vec<f32> = pts.iter().flatten().copied().collect();
    let lp = cfde.log_prob(&x, &[0; 5], 5);
    let all = cfde.log_prob_all(&x, 5);
    for (r, pt) in pts.iter().enumerate() {
        let (x0, x1) = (pt[0] as f64, pt[1] as f64);
        let want = log_normal(x0, mu0, s0) + log_normal(x1, c * x0 + mu1, s1);
        assert!(
            (lp[r] as f64 - want).abs() < 1e-4,
            "point {pt:?}: got {}, want {want}",
            lp[r]
        );
        assert_eq!(lp[r].to_bits(), all[r].to_bits());
    }
    // A nonzero masked entry (W_1[0][1]: x_1 → h) must not change anything.
    let mut p2 = p;
    p2[1] = 5.0;
    cfde.set_params(&p2).unwrap();
    assert_eq!(bits(&cfde.log_prob(&x, &[0; 5], 5)), bits(&lp));
}

/// Code 0: a banana (x0 ~ N(0,1), x1 = 0.5·x0² − 1 + 0.5·ε);
/// code 1: two blobs at (±1.5, 0) with std 0.5.
fn toy_batch(g: &mut Gauss, n: usize) -> (Vec<f32>, Vec<usize>) {
    let mut x = Vec::with_capacity(2 * n);
    let mut codes = Vec::with_capacity(n);
    for r in 0..n {
        let code = r % 2;
        let (a, b) = (g.next(), g.next());
        let (x0, x1) = if code == 0 {
            (a, 0.5 * a * a - 1.0 + 0.5 * b)
        } else {
            let side = if g.unit() < 0.5 { -1.5 } else { 1.5 };
            (side + 0.5 * a, 0.5 * b)
        };
        x.extend([x0 as f32, x1 as f32]);
        codes.push(code);
    }
    (x, codes)
}

#[test]
fn density_integrates_to_one_per_code() {
    let mut cfde = Cfde::new(&spec(2, 2, &[32, 32], 3), 11).unwrap();
    let mut opt = adam(5e-3);
    let mut g = Gauss::new(12);
    let mut first = None;
    let mut last = 0.0;
    for _ in 0..200 {
        let (x, codes) = toy_batch(&mut g, 128);
        last = cfde.train_step(&x, &codes, 128, &mut opt);
        first.get_or_insert(last);
    }
    let first = first.unwrap();
    // The density must have moved away from the (near-standard-normal) start.
    assert!(last < first - 0.3, "NLL {first} -> {last}");

    // Midpoint rule on [-10, 10]², step 0.04.
    let (lo, steps) = (-10.0f64, 500usize);
    let hstep = 20.0 / steps as f64;
    let mut mass = [0.0f64; 2];
    let mut row = Vec::with_capacity(2 * steps);
    for i in 0..steps {
        row.clear();
        let x0 = lo + (i as f64 + 0.5) * hstep;
        for j in 0..steps {
            let x1 = lo + (j as f64 + 0.5) * hstep;
            row.extend([x0 as f32, x1 as f32]);
        }
        let lp = cfde.log_prob_all(&row, steps);
        for (k, v) in lp.iter().enumerate() {
            mass[k % 2] += (*v as f64).exp() * hstep * hstep;
        }
    }
    for (k, m) in mass.iter().enumerate() {
        assert!((m - 1.0).abs() < 0.01, "code {k}: ∫ p = {m}");
    }
}

fn blobs(g: &mut Gauss, n: usize) -> (Vec<f32>, Vec<usize>) {
    let mut x = Vec::with_capacity(2 * n);
    let mut codes = Vec::with_capacity(n);
    for r in 0..n {
        let code = r % 2;
        let c = if code == 0 { -3.0 } else { 3.0 };
        x.extend([(c + 0.5 * g.next()) as f32, (c + 0.5 * g.next()) as f32]);
        codes.push(code);
    }
    (x, codes)
}

#[test]
fn separates_two_clusters_by_code() {
    let mut cfde = Cfde::new(&spec(2, 2, &[32, 32], 3), 21).unwrap();
    let mut opt = adam(5e-3);
    let mut g = Gauss::new(22);
    for _ in 0..300 {
        let (x, codes) = blobs(&mut g, 128);
        cfde.train_step(&x, &codes, 128, &mut opt);
    }
    let mut held = Gauss::new(999);
    let n = 1000;
    let (x, codes) = blobs(&mut held, n);
    let all = cfde.log_prob_all(&x, n);
    let correct = (0..n)
        .filter(|&r| {
            let own = codes[r];
            all[r * 2 + own] > all[r * 2 + (1 - own)]
        })
        .count();
    assert!(
        correct as f64 >= 0.99 * n as f64,
        "only {correct}/{n} held-out points prefer their own code"
    );
    // log_prob agrees with the matching column of log_prob_all.
    let lp = cfde.log_prob(&x, &codes, n);
    for r in 0..n {
        assert_eq!(lp[r].to_bits(), all[r * 2 + codes[r]].to_bits());
    }
}

#[test]
fn nll_grad_matches_central_finite_differences() {
    let s = spec(3, 2, &[10, 9], 2);
    let mut cfde = Cfde::new(&s, 31).unwrap();
    // Move away from the near-identity init so every layer matters.
    let mut g = Gauss::new(32);
    let p0: Vec<f32> = cfde
        .params()
        .iter()
        .map(|&v| v + 0.3 * g.next() as f32)
        .collect();
    cfde.set_params(&p0).unwrap();
    let n = 16;
    let x: Vec<f32> = (0..n * 3).map(|_| g.next() as f32).collect();
    let codes: Vec<usize> = (0..n).map(|r| r % 2).collect();
    let (nll, grad) = cfde.nll_grad(&x, &codes, n);
    assert_eq!(grad.len(), cfde.num_params());
    let mean_nll = |c: &Cfde| -> f64 {
        -c.log_prob(&x, &codes, n)
            .iter()
            .map(|&v| v as f64)
            .sum::<f64>()
            / n as f64
    };
    assert!((nll as f64 - mean_nll(&cfde)).abs() < 1e-4);

    // Zero gradient exactly on masked entries of W_1 (block 0: first 10·3 params).
    let w1_grad = &grad[..30];
    let masked_entries = (0..30)
        .filter(|&k| hidden_degree(k / 3, 3) < k % 3 + 1)
        .collect::<Vec<_>>();
    assert!(!masked_entries.is_empty());
    for k in masked_entries {
        assert_eq!(w1_grad[k], 0.0, "masked W_1 entry {k}");
    }

    // Finite differences on random coordinates plus the first/last of each block.
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    let np = p0.len();
    let per_block = np / 2;
    let mut coords: Vec<usize> = (0..40).map(|_| rng.next_u64() as usize % np).collect();
    coords.extend([0, 31, 40, per_block - 1, per_block, np - 1, np - 4]);
    let eps = 2e-3f32;
    let mut sizeable = 0;
    for &i in &coords {
        let mut p = p0.clone();
        p[i] = p0[i] + eps;
        cfde.set_params(&p).unwrap();
        let lp = mean_nll(&cfde);
        p[i] = p0[i] - eps;
        cfde.set_params(&p).unwrap();
        let lm = mean_nll(&cfde);
        let fd = (lp - lm) / (2.0 * eps as f64);
        let an = grad[i] as f64;
        let ok = (fd - an).abs() <= 1e-3 || (fd - an).abs() <= 1e-2 * fd.abs().max(an.abs());
        assert!(ok, "param {i}: autodiff {an} vs finite diff {fd}");
        if an.abs() > 1e-2 {
            sizeable += 1;
        }
    }
    cfde.set_params(&p0).unwrap();
    assert!(
        sizeable > coords.len() / 3,
        "only {sizeable} sizeable gradients"
    );
}

fn train_blobs(seed: u64, steps: usize) -> Cfde {
    let mut cfde = Cfde::new(&spec(2, 2, &[16, 16], 3), seed).unwrap();
    let mut opt = adam(1e-2);
    let mut g = Gauss::new(seed + 1);
    for _ in 0..steps {
        let (x, codes) = blobs(&mut g, 64);
        cfde.train_step(&x, &codes, 64, &mut opt);
    }
    cfde
}

#[test]
fn training_is_bit_identical_and_seed_dependent() {
    let a = train_blobs(7, 30);
    let b = train_blobs(7, 30);
    assert_eq!(bits(&a.params()), bits(&b.params()));
    let c = train_blobs(8, 30);
    assert_ne!(bits(&a.params()), bits(&c.params()));
    let x = [0.1f32, -0.2, 2.0, 3.0];
    assert_eq!(bits(&a.log_prob_all(&x, 2)), bits(&b.log_prob_all(&x, 2)));
}

#[test]
fn weighted_step_matches_mean_and_duplicated_rows() {
    let s = spec(2, 2, &[8], 2);
    let mut g = Gauss::new(41);
    let (x, codes) = toy_batch(&mut g, 6);
    // Uniform weights 1/n: the same loss (up to rounding) as train_step.
    let (mut a, mut b) = (Cfde::new(&s, 1).unwrap(), Cfde::new(&s, 1).unwrap());
    let (mut oa, mut ob) = (adam(1e-2), adam(1e-2));
    let la = a.train_step(&x, &codes, 6, &mut oa);
    let lb = b.train_step_weighted(&x, &codes, &[1.0 / 6.0; 6], 6, &mut ob);
    assert!((la - lb).abs() < 1e-5, "{la} vs {lb}");
    // Row 0 given twice with weight 1/7 each == once with weight 2/7.
    let mut x7 = x[..2].to_vec();
    x7.extend_from_slice(&x);
    let mut c7 = vec![codes[0]];
    c7.extend_from_slice(&codes);
    let (_, g7) = a.nll_grad(&x7, &c7, 7);
    let mut w = vec![1.0f32 / 7.0; 6];
    w[0] = 2.0 / 7.0;
    let mut c = a.clone();
    let mut oc = adam(0.0);
    let before = c.params();
    let lw = c.train_step_weighted(&x, &codes, &w, 6, &mut oc);
    assert_eq!(bits(&c.params()), bits(&before), "lr 0 must not move");
    let l7 = -a.log_prob(&x7, &c7, 7).iter().sum::<f32>() / 7.0;
    assert!((lw - l7).abs() < 1e-5, "{lw} vs {l7}");
    // Gradient of the weighted loss == gradient of the duplicated batch.
    let gw = a.grads(&x, &codes, Some(&w), 6).1.concat();
    for (i, (p, q)) in gw.iter().zip(&g7).enumerate() {
        assert!(
            (p - q).abs() <= 1e-5 + 1e-4 * q.abs(),
            "param {i}: {p} vs {q}"
        );
    }
    assert!(g7.iter().any(|v| v.abs() > 1e-3));
}

#[test]
fn bench_cfde_reports_positive_times() {
    // Few iterations in debug builds; for real numbers run
    // `cargo test --release --lib bench_cfde -- --nocapture`.
    let iters = if cfg!(debug_assertions) { 3 } else { 300 };
    let s = spec(4, 2, &[64, 64], 3);
    for (batch, dfdx) in [(256, false), (1024, false), (256, true)] {
        let r = crate::nn::bench_cfde(&s, batch, iters, dfdx);
        println!(
            "bench_cfde {s:?} batch {batch} dfdx {dfdx}: log_prob {:.1} us, train step {:.1} us",
            r.forward_us, r.train_step_us
        );
        assert!(r.forward_us.is_finite() && r.forward_us > 0.0);
        assert!(r.train_step_us.is_finite() && r.train_step_us > 0.0);
    }
}

#[test]
fn init_bounds_layout_and_identity_start() {
    let s = spec(4, 2, &[64, 64], 3);
    let cfde = Cfde::new(&s, 3).unwrap();
    let per_block = 64 * 4 + 64 + 64 * 2 + 64 * 64 + 64 + 2 * (4 * 64 + 4);
    assert_eq!(s.num_params(), 3 * per_block);
    assert_eq!(cfde.params().len(), s.num_params());
    let p = cfde.params();
    let heads = &p[per_block - 2 * (4 * 64 + 4)..per_block];
    assert!(heads.iter().all(|v| v.abs() <= HEAD_INIT as f32));
    assert!(p[..64 * 4].iter().all(|v| v.abs() <= 0.5));
    // Near-identity start: log p ≈ standard normal log density.
    let x = [0.5f32, -1.0, 0.0, 2.0];
    let lp = cfde.log_prob(&x, &[1], 1)[0] as f64;
    let want: f64 = x.iter().map(|&v| log_normal(v as f64, 0.0, 1.0)).sum();
    assert!((lp - want).abs() < 0.3, "{lp} vs {want}");
    assert_eq!(
        bits(&Cfde::new(&s, 3).unwrap().params()),
        bits(&cfde.params())
    );
    assert_ne!(
        bits(&Cfde::new(&s, 4).unwrap().params()),
        bits(&cfde.params())
    );
}

#[test]
fn dim_one_is_a_conditional_gaussian() {
    // D = 1: the hidden layer sees only the code, so every block is affine in
    // x and log p(x|k) is an exact concave quadratic in x for each code.
    let mut cfde = Cfde::new(&spec(1, 2, &[8], 2), 4).unwrap();
    let p: Vec<f32> = cfde.params().iter().map(|v| v * 5.0).collect();
    cfde.set_params(&p).unwrap();
    let (dm, da) = cfde.made_jacobian(0, &[0.7], 1);
    assert_eq!((dm, da), (vec![0.0], vec![0.0]));
    let x = [-1.0f32, 0.0, 1.0, 2.0];
    let lp = cfde.log_prob_all(&x, 4);
    for k in 0..2 {
        let f = |r: usize| lp[2 * r + k] as f64;
        let third = f(3) - 3.0 * f(2) + 3.0 * f(1) - f(0);
        let second = f(2) - 2.0 * f(1) + f(0);
        assert!(third.abs() < 1e-3, "code {k}: third difference {third}");
        assert!(second < 0.0, "code {k}: second difference {second}");
    }
    assert_ne!(
        lp[0].to_bits(),
        lp[1].to_bits(),
        "codes give the same density"
    );
}

#[test]
fn log_scales_are_clamped_so_far_points_stay_finite() {
    // Huge weights push the log-scale heads far past ±A_MAX; without the
    // clamp exp(−a) overflows and log p is ±inf or NaN.
    let mut cfde = Cfde::new(&spec(4, 2, &[16], 2), 9).unwrap();
    let p: Vec<f32> = cfde.params().iter().map(|v| v * 400.0).collect();
    cfde.set_params(&p).unwrap();
    let x: Vec<f32> = (0..40).map(|i| (i as f32 - 20.0) * 3.0).collect();
    let lp = cfde.log_prob_all(&x, 10);
    assert!(lp.iter().all(|v| v.is_finite()), "{lp:?}");
    let (nll, g) = cfde.nll_grad(&x, &[0; 10], 10);
    assert!(nll.is_finite() && g.iter().all(|v| v.is_finite()));
}

#[test]
fn empty_batches_and_errors() {
    let s = spec(2, 2, &[4], 2);
    let mut cfde = Cfde::new(&s, 0).unwrap();
    assert!(cfde.log_prob(&[], &[], 0).is_empty());
    assert!(cfde.log_prob_all(&[], 0).is_empty());
    let (nll, g) = cfde.nll_grad(&[], &[], 0);
    assert_eq!(nll, 0.0);
    assert_eq!(g.len(), s.num_params());
    let mut opt = adam(1e-3);
    assert_eq!(cfde.train_step(&[], &[], 0, &mut opt), 0.0);
    assert_eq!(opt.steps(), 0);

    let p = cfde.params();
    assert_eq!(
        cfde.set_params(&p[1..]),
        Err(NnError::ParamLength {
            expected: p.len(),
            got: p.len() - 1
        })
    );
    assert_eq!(bits(&cfde.params()), bits(&p));

    for bad in [
        spec(0, 2, &[4], 1),
        spec(2, 0, &[4], 1),
        spec(2, 2, &[], 1),
        spec(2, 2, &[4, 0], 1),
        spec(2, 2, &[4], 0),
    ] {
        assert!(matches!(Cfde::new(&bad, 0), Err(NnError::InvalidSpec(_))));
    }
    let j = serde_json::to_string(&s).unwrap();
    assert_eq!(serde_json::from_str::<CfdeSpec>(&j).unwrap(), s);
    fn check<T: Send + Sync>() {}
    check::<Cfde>();
}

#[test]
#[should_panic(expected = "expected n")]
fn log_prob_panics_on_length_mismatch() {
    let cfde = Cfde::new(&spec(2, 2, &[4], 1), 0).unwrap();
    cfde.log_prob(&[1.0, 2.0, 3.0], &[0, 1], 2);
}

#[test]
#[should_panic(expected = "out of range")]
fn log_prob_panics_on_bad_code() {
    let cfde = Cfde::new(&spec(2, 2, &[4], 1), 0).unwrap();
    cfde.log_prob(&[1.0, 2.0], &[2], 1);
}

/// The native flow against its dfdx reference, from the same parameters: on
/// random shapes (one to three blocks, one to three hidden layers, D from 1 to
/// 5, weights scaled up so that ReLUs switch off and log-scales hit the clamp),
/// log-densities, gradients and Jacobians agree to float rounding, on both
/// kernel builds.
#[test]
fn the_native_flow_agrees_with_the_dfdx_reference() {
    let shapes = [
        (1, 2, vec![6], 1),
        (2, 2, vec![8], 2),
        (3, 3, vec![12, 10], 3),
        (5, 2, vec![16, 9, 7], 2),
        (4, 1, vec![20], 3),
    ];
    let mut g = Gauss::new(77);
    for (case, (d, k, hidden, blocks)) in shapes.into_iter().enumerate() {
        let s = spec(d, k, &hidden, blocks);
        let mut native = Cfde::new(&s, case as u64).unwrap();
        let mut reference = DfdxCfde::new(&s, case as u64).unwrap();
        assert_eq!(
            bits(&native.params()),
            bits(&reference.params()),
            "case {case}: init"
        );
        let p: Vec<f32> = native.params().iter().map(|v| v * 12.0 + 0.01).collect();
        native.set_params(&p).unwrap();
        reference.set_params(&p).unwrap();
        let n = 23;
        let x: Vec<f32> = (0..n * d).map(|_| 2.0 * g.next() as f32).collect();
        let codes: Vec<usize> = (0..n).map(|r| (r * 7) % k).collect();
        for flow in [native.clone(), native.clone().with_portable_kernels()] {
            let (a, b) = (
                flow.log_prob(&x, &codes, n),
                reference.log_prob(&x, &codes, n),
            );
            for (r, (a, b)) in a.iter().zip(&b).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-4 * (1.0 + b.abs()),
                    "case {case} row {r}: {a} vs {b}"
                );
            }
            let (la, ga) = flow.nll_grad(&x, &codes, n);
            let (lb, gb) = reference.nll_grad(&x, &codes, n);
            assert!(
                (la - lb).abs() <= 1e-4 * (1.0 + lb.abs()),
                "case {case}: nll {la} vs {lb}"
            );
            let scale = gb.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            assert!(
                scale > 1e-3,
                "case {case}: a vanishing gradient tests nothing"
            );
            for (i, (a, b)) in ga.iter().zip(&gb).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-4 * scale,
                    "case {case} param {i}: {a} vs {b}"
                );
            }
            for blk in 0..blocks {
                let (dm, da) = flow.made_jacobian(blk, &x[..d], codes[0]);
                let (rm, ra) = reference.made_jacobian(blk, &x[..d], codes[0]);
                for (a, b) in dm.iter().chain(&da).zip(rm.iter().chain(&ra)) {
                    assert!(
                        (a - b).abs() <= 1e-4 * (1.0 + b.abs()),
                        "case {case} block {blk}: {a} vs {b}"
                    );
                }
            }
        }
    }
}

/// Trained side by side from the same init, the two implementations stay
/// together: after 200 Adam steps on the blobs their losses agree to 1e-3 and
/// both have learnt (the loss fell).
#[test]
fn native_and_reference_training_follow_the_same_path() {
    let s = spec(2, 2, &[16, 16], 3);
    let mut g = Gauss::new(5);
    let (x, codes) = blobs(&mut g, 64);
    let mut native = Cfde::new(&s, 3).unwrap();
    let mut reference = DfdxCfde::new(&s, 3).unwrap();
    let (mut oa, mut ob) = (adam(3e-3), adam(3e-3));
    let (first_a, first_b) = (
        native.train_step(&x, &codes, 64, &mut oa),
        reference.train_step(&x, &codes, 64, &mut ob),
    );
    assert!((first_a - first_b).abs() < 1e-5, "{first_a} vs {first_b}");
    let (mut la, mut lb) = (0.0, 0.0);
    for _ in 0..200 {
        la = native.train_step(&x, &codes, 64, &mut oa);
        lb = reference.train_step(&x, &codes, 64, &mut ob);
    }
    assert!((la - lb).abs() < 1e-3 * (1.0 + lb.abs()), "{la} vs {lb}");
    assert!(
        la < first_a - 0.5,
        "the flow did not learn: {first_a} → {la}"
    );
}
