//! Tests of the native MLP against the dfdx one: init, layout, forward, gradients, Adam and determinism.

use super::super::AdamConfig;
use super::*;
use crate::nn::{Activation, Adam, Mlp, MlpSpec, NnError};
use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn spec(input: usize, hidden: &[usize], output: usize, h: Activation, o: Activation) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        hidden_activation: h,
        output_activation: o,
    }
}

fn rand_vec(rng: &mut ChaCha8Rng, len: usize, scale: f32) -> Vec<f32> {
    (0..len)
        .map(|_| ((rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0) * scale)
        .collect()
}

/// Both kernel builds where this CPU has the fast one, else the portable one.
fn variants(net: NativeMlp) -> Vec<NativeMlp> {
    let mut v = vec![net.clone().with_portable_kernels()];
    if net.uses_simd_kernels() {
        v.push(net);
    }
    v
}

/// Normwise relative error max_i |a_i − b_i| / max_i |b_i| (entry-wise
/// ratios are meaningless where sums cancel to near zero).
fn rel_err(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, &v| m.max(v.abs() as f64));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (&x, &y)| m.max((x as f64 - y as f64).abs()));
    if scale == 0.0 {
        diff
    } else {
        diff / scale
    }
}

const ACTS: [Activation; 4] = [
    Activation::Identity,
    Activation::Relu,
    Activation::Tanh,
    Activation::Sigmoid,
];

#[test]
fn tanh_approx_max_abs_error_below_1e6_on_all_of_f32() {
    let err = |x: f32| (tanh_approx(x) as f64 - (x as f64).tanh()).abs();
    let mut worst = (0.0f64, 0.0f32);
    // A dense uniform grid over the whole non-saturated range and beyond.
    let n = 2_000_000;
    for i in 0..=n {
        let x = -12.0 + 24.0 * i as f32 / n as f32;
        let e = err(x);
        if e > worst.0 {
            worst = (e, x);
        }
    }
    // Every float of [2⁻²⁰, 16) in both signs, with a stride of 2⁶ ulps.
    let (lo, hi) = (2f32.powi(-20).to_bits(), 16f32.to_bits());
    for bits in (lo..hi).step_by(64) {
        for x in [f32::from_bits(bits), -f32::from_bits(bits)] {
            let e = err(x);
            if e > worst.0 {
                worst = (e, x);
            }
        }
    }
    assert!(
        worst.0 <= 1e-6,
        "max abs error {} at x = {}",
        worst.0,
        worst.1
    );
    // Extremes: tiny, huge, infinite, zero.
    for x in [
        0.0f32,
        -0.0,
        1e-30,
        -1e-38,
        f32::MIN_POSITIVE,
        1e-45,
        9.0,
        -9.0,
        1e10,
        -1e30,
        f32::MAX,
        f32::MIN,
    ] {
        assert!(err(x) <= 1e-6, "x = {x}: {}", tanh_approx(x));
    }
    assert!((tanh_approx(f32::INFINITY) - 1.0).abs() <= 1e-6);
    assert!((tanh_approx(f32::NEG_INFINITY) + 1.0).abs() <= 1e-6);
    assert!(tanh_approx(f32::NAN).is_nan());
    assert_eq!(tanh_approx(0.0), 0.0);
    // Odd and bounded.
    for x in [0.1f32, 0.5, 1.0, 3.0, 7.0, 8.0] {
        assert_eq!(tanh_approx(-x), -tanh_approx(x));
        assert!(tanh_approx(x).abs() <= 1.0);
    }
}

#[test]
fn tanh_slice_builds_agree_bitwise() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let v = rand_vec(&mut rng, 1000, 10.0);
    let mut a = v.clone();
    tanh_slice(&mut a);
    let mut b = v.clone();
    activate(Isa::detect(), Activation::Tanh, &mut b);
    assert_eq!(
        a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
}

#[test]
fn init_and_layout_match_the_dfdx_mlp() {
    let s = spec(19, &[64, 64], 6, Activation::Tanh, Activation::Identity);
    let g = [2f64.sqrt(), 2f64.sqrt(), 0.01];
    let a = NativeMlp::try_new_orthogonal(&s, &g, 42).expect("valid");
    let b = Mlp::try_new_orthogonal(&s, &g, 42).expect("valid");
    assert_eq!(a.params(), b.params());
    assert_eq!(a.num_params(), b.num_params());
    assert_eq!(a.spec(), b.spec());
    let u = NativeMlp::try_new(&s, 3).expect("valid");
    assert_eq!(u.params(), Mlp::try_new(&s, 3).expect("valid").params());
    assert_eq!(NativeMlp::from_mlp(&b).params(), b.params());
    assert_eq!(a.to_mlp().params(), a.params());
    // Errors as the dfdx net.
    assert!(matches!(
        NativeMlp::try_new_orthogonal(&s, &[1.0], 0),
        Err(NnError::InvalidSpec(_))
    ));
    let mut z = spec(3, &[0], 1, Activation::Tanh, Activation::Identity);
    assert!(matches!(
        NativeMlp::try_new(&z, 0),
        Err(NnError::InvalidSpec(_))
    ));
    z.hidden = vec![4];
    let mut m = NativeMlp::try_new(&z, 0).expect("valid");
    assert_eq!(
        m.set_params(&[0.0; 3]),
        Err(NnError::ParamLength {
            expected: z.num_params(),
            got: 3
        })
    );
}

#[test]
fn forward_and_gradients_match_the_dfdx_mlp() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst = (0.0f64, 0.0f64);
    // PPO's shapes, a ragged one (no multiple of any tile), a linear one.
    let shapes: [(usize, &[usize], usize); 4] = [
        (19, &[64, 64], 6),
        (19, &[64, 64], 1),
        (5, &[13, 7, 9], 3),
        (4, &[], 2),
    ];
    for (input, hidden, output) in shapes {
        for h in ACTS {
            for o in [Activation::Identity, Activation::Tanh, Activation::Sigmoid] {
                let s = spec(input, hidden, output, h, o);
                let dfdx = Mlp::new(&s, 11);
                for net in variants(NativeMlp::from_mlp(&dfdx)) {
                    for n in [1, 3, 5, 64, 67] {
                        let x = rand_vec(&mut rng, n * input, 2.0);
                        let g = rand_vec(&mut rng, n * output, 1.0);
                        let want_y = dfdx.forward(&x, n);
                        let got_y = net.forward(&x, n);
                        let ey = rel_err(&got_y, &want_y);
                        assert!(ey <= 1e-5, "{s:?} n={n} {net:?}: forward rel err {ey}");
                        let (want_y2, want_g) = dfdx.forward_and_grad(&x, n, &g);
                        let (got_y2, got_g) = net.forward_then_grad(&x, n, |_| g.clone());
                        assert_eq!(got_y2, got_y, "forward_then_grad's y is forward's");
                        assert!(rel_err(&got_y2, &want_y2) <= 1e-5);
                        let eg = rel_err(&got_g, &want_g);
                        worst = (worst.0.max(ey), worst.1.max(eg));
                        assert!(eg <= 1e-4, "{s:?} n={n} {net:?}: grad rel err {eg}");
                    }
                }
            }
        }
    }
    eprintln!(
        "worst normwise relative error: forward {:.2e}, gradient {:.2e}",
        worst.0, worst.1
    );
}

#[test]
fn gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for act in [Activation::Tanh, Activation::Sigmoid, Activation::Identity] {
        let s = spec(3, &[6, 5], 2, act, Activation::Tanh);
        for net in variants(NativeMlp::try_new(&s, 5).expect("valid")) {
            let n = 4;
            let x = rand_vec(&mut rng, n * 3, 1.5);
            let g = rand_vec(&mut rng, n * 2, 1.0);
            let analytic = net.param_grad(&x, n, &g);
            let p0 = net.params();
            // L(p) = Σ y·g in f64; central differences with step h in f32 params.
            let loss = |p: &[f32]| -> f64 {
                let mut m = net.clone();
                m.set_params(p).expect("same length");
                m.forward(&x, n)
                    .iter()
                    .zip(&g)
                    .map(|(&y, &g)| y as f64 * g as f64)
                    .sum()
            };
            let h = 1e-2f32;
            for i in 0..p0.len() {
                let mut p = p0.clone();
                p[i] = p0[i] + h;
                let up = loss(&p);
                p[i] = p0[i] - h;
                let down = loss(&p);
                let fd = (up - down) / (2.0 * h as f64);
                let a = analytic[i] as f64;
                assert!(
                    (fd - a).abs() <= 2e-3 * (1.0 + a.abs()),
                    "{act:?} param {i}: analytic {a}, finite difference {fd}"
                );
            }
        }
    }
}

#[test]
fn relu_gradient_is_zero_where_inactive() {
    // One hidden unit pushed negative: no gradient reaches its incoming weights.
    let s = spec(2, &[2], 1, Activation::Relu, Activation::Identity);
    let p = [1.0, 0.0, 0.0, 1.0, 0.0, -10.0, 1.0, 1.0, 0.0];
    let net = NativeMlp::try_from_params(&s, &p).expect("9 params");
    let g = net.param_grad(&[1.0, 2.0], 1, &[1.0]);
    assert_eq!(g, vec![1.0, 2.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]);
}

#[test]
fn deterministic_bit_identical_outputs_and_updates() {
    let s = spec(19, &[64, 64], 6, Activation::Tanh, Activation::Identity);
    let g = [2f64.sqrt(), 2f64.sqrt(), 0.01];
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let x = rand_vec(&mut rng, 64 * 19, 3.0);
    let go = rand_vec(&mut rng, 64 * 6, 1.0);
    let run = || {
        let mut net = NativeMlp::try_new_orthogonal(&s, &g, 1).expect("valid");
        let mut opt = Adam::new(AdamConfig::default());
        let mut ys = Vec::new();
        for _ in 0..5 {
            let (y, grad) = net.forward_then_grad(&x, 64, |_| go.clone());
            ys.push(y);
            net.apply_grad(&grad, &mut opt).expect("length");
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            ys.iter().map(|y| bits(y)).collect::<Vec<_>>(),
            bits(&net.params()),
            bits(&net.forward(&x, 64)),
        )
    };
    assert_eq!(run(), run());
    let net = NativeMlp::try_new_orthogonal(&s, &g, 1).expect("valid");
    assert_eq!(net.forward(&x, 64), net.forward(&x, 64));
    // A row's output does not depend on the batch it is in.
    let one = net.forward(&x[..19], 1);
    let all = net.forward(&x, 64);
    assert_eq!(one, all[..6].to_vec());
}

#[test]
fn adam_steps_match_the_dfdx_mlp_and_states_are_interchangeable() {
    let s = spec(19, &[64, 64], 1, Activation::Tanh, Activation::Identity);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut dfdx = Mlp::try_new_orthogonal(&s, &[1.4, 1.4, 1.0], 2).expect("valid");
    let mut native = NativeMlp::from_mlp(&dfdx);
    let cfg = AdamConfig {
        lr: 1e-3,
        ..AdamConfig::default()
    };
    let (mut o1, mut o2) = (Adam::new(cfg), Adam::new(cfg));
    for _ in 0..3 {
        let x = rand_vec(&mut rng, 64 * 19, 2.0);
        let t = rand_vec(&mut rng, 64, 1.0);
        let loss = |y: &[f32]| -> Vec<f32> { y.iter().zip(&t).map(|(a, b)| a - b).collect() };
        let (_, g1) = dfdx.forward_then_grad(&x, 64, loss);
        let (_, g2) = native.forward_then_grad(&x, 64, loss);
        dfdx.apply_grad(&g1, &mut o1).expect("length");
        native.apply_grad(&g2, &mut o2).expect("length");
    }
    assert_eq!(o1.layout(), o2.layout());
    let (p1, p2) = (dfdx.params(), native.params());
    let max_diff = p1
        .iter()
        .zip(&p2)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    // Three steps of lr 1e-3: the nets agree to well within one step.
    assert!(max_diff < 1e-4, "max param difference {max_diff}");
    // The native net's Adam state drives the dfdx net (and vice versa).
    let x = rand_vec(&mut rng, 64 * 19, 2.0);
    let (_, g) = native.forward_then_grad(&x, 64, |y| y.to_vec());
    dfdx.apply_grad(&g, &mut o2)
        .expect("native moments fit the dfdx net");
    native
        .apply_grad(&g, &mut o1)
        .expect("dfdx moments fit the native net");
    assert!(matches!(
        native.apply_grad(&g[1..], &mut o1),
        Err(NnError::ParamLength { .. })
    ));
}
#[test]
fn empty_batch() {
    let s = spec(3, &[4], 2, Activation::Tanh, Activation::Identity);
    let net = NativeMlp::try_new(&s, 0).expect("valid");
    assert!(net.forward(&[], 0).is_empty());
    let (y, g) = net.forward_then_grad(&[], 0, |y| y.to_vec());
    assert!(y.is_empty());
    assert_eq!(g, vec![0.0; s.num_params()]);
}

#[test]
fn the_tiled_product_is_each_elements_multiply_add_chain_over_k_in_order() {
    // Every element of C must be bias + a₀b₀ + a₁b₁ + … added one term at a
    // time in k order (with FMA on the fast build), whatever the row tile (6,
    // 4, 1), the column chunk and the blocking of k, so that results do not
    // depend on the kernel's shape. k runs past several blocks, as in a
    // weight gradient over a batch's rows.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut isas = vec![Isa::Portable];
    if Isa::detect() != Isa::Portable {
        isas.push(Isa::detect());
    }
    for (m, k, q) in [
        (13, 700, 37),
        (6, 256, 16),
        (11, 257, 5),
        (1, 0, 3),
        (64, 1030, 24),
    ] {
        let a = rand_vec(&mut rng, m * k, 1.0);
        let b = rand_vec(&mut rng, k * q, 1.0);
        let bias = rand_vec(&mut rng, q, 1.0);
        for isa in &isas {
            let fma = *isa != Isa::Portable;
            // A read row-major (rs = k, ks = 1) and as a transpose (rs = 1, ks = m).
            let at: Vec<f32> = (0..k * m).map(|t| a[(t % m) * k + t / m]).collect();
            for (data, rs, ks) in [(&a, k, 1), (&at, 1, m)] {
                let mut c = vec![0.0f32; m * q];
                Gemm {
                    m,
                    k,
                    q,
                    a: data,
                    rs,
                    ks,
                    b: &b,
                    bias: Some(&bias),
                }
                .run(*isa, &mut c);
                for i in 0..m {
                    for j in 0..q {
                        let mut want = bias[j];
                        for kk in 0..k {
                            let (x, y) = (a[i * k + kk], b[kk * q + j]);
                            want = if fma {
                                x.mul_add(y, want)
                            } else {
                                x * y + want
                            };
                        }
                        assert_eq!(
                            c[i * q + j].to_bits(),
                            want.to_bits(),
                            "{isa:?} m {m} k {k} q {q} at ({i}, {j})"
                        );
                    }
                }
            }
        }
    }
}
