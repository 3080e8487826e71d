use super::*;

fn spec(input: usize, hidden: &[usize], output: usize, h: Activation, o: Activation) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        hidden_activation: h,
        output_activation: o,
    }
}

/// L = Σ y·g in f64, the scalar whose gradient `param_grad` returns.
fn dot_loss(mlp: &Mlp, x: &[f32], n: usize, g: &[f32]) -> f64 {
    mlp.forward(x, n)
        .iter()
        .zip(g)
        .map(|(&y, &g)| y as f64 * g as f64)
        .sum()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

// ---------- 1. forward on a hand-set 2-2-1 network ----------

/// W1 = [[1,-2],[0.5,1]] (rows = outputs), b1 = [0.5,-1], W2 = [[2,-1]], b2 = [0.25].
/// Row x=(1, 0.5): z1 = (0.5, 0.0).  Row x=(-1, 2): z1 = (-4.5, 0.5).
const HAND_PARAMS: [f32; 9] = [1.0, -2.0, 0.5, 1.0, 0.5, -1.0, 2.0, -1.0, 0.25];
const HAND_X: [f32; 4] = [1.0, 0.5, -1.0, 2.0];

fn hand_net(act: Activation) -> Mlp {
    let mut m = Mlp::new(&spec(2, &[2], 1, act, act), 0);
    m.set_params(&HAND_PARAMS).expect("9 params");
    m
}

#[test]
fn forward_hand_set_2_2_1_each_activation() {
    let sig = |z: f64| 1.0 / (1.0 + (-z).exp());
    let cases: [(Activation, [f64; 2]); 4] = [
        // y = 2*h1 - h2 + 0.25 with h = z1.
        (Activation::Identity, [1.25, -9.25]),
        // h = (0.5, 0) → 1.25;  h = (0, 0.5) → -0.25 → relu 0.
        (Activation::Relu, [1.25, 0.0]),
        (
            Activation::Tanh,
            [
                (2.0 * 0.5f64.tanh() - 0.0f64.tanh() + 0.25).tanh(),
                (2.0 * (-4.5f64).tanh() - 0.5f64.tanh() + 0.25).tanh(),
            ],
        ),
        (
            Activation::Sigmoid,
            [
                sig(2.0 * sig(0.5) - sig(0.0) + 0.25),
                sig(2.0 * sig(-4.5) - sig(0.5) + 0.25),
            ],
        ),
    ];
    for (act, want) in cases {
        let y = hand_net(act).forward(&HAND_X, 2);
        assert_eq!(y.len(), 2);
        for (got, want) in y.iter().zip(want) {
            assert!(
                (*got as f64 - want).abs() < 1e-6,
                "{act:?}: got {got}, want {want}"
            );
        }
    }
}

#[test]
fn forward_mixed_activations_and_shapes() {
    // Hidden relu, output identity: row 2 keeps its negative output (-0.25).
    let mut m = Mlp::new(&spec(2, &[2], 1, Activation::Relu, Activation::Identity), 0);
    m.set_params(&HAND_PARAMS).expect("9 params");
    let y = m.forward(&HAND_X, 2);
    assert_eq!(y, vec![1.25, -0.25]);

    // Output layout is n × output row-major.
    let m = Mlp::new(
        &spec(3, &[4, 5], 2, Activation::Tanh, Activation::Identity),
        1,
    );
    let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect();
    let y = m.forward(&x, 3);
    assert_eq!(y.len(), 6);
    for r in 0..3 {
        assert_eq!(
            &y[2 * r..2 * r + 2],
            &m.forward(&x[3 * r..3 * r + 3], 1)[..]
        );
    }
    assert!(m.forward(&[], 0).is_empty());
}

#[test]
#[should_panic(expected = "expected n")]
fn forward_panics_on_length_mismatch() {
    hand_net(Activation::Identity).forward(&[1.0, 2.0, 3.0], 2);
}

// ---------- 2. gradients vs. finite differences ----------

#[test]
fn param_grad_matches_central_finite_differences() {
    let n = 4;
    let x: Vec<f32> = (0..n * 3)
        .map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.2)
        .collect();
    let g: Vec<f32> = (0..n * 2)
        .map(|i| ((i * 5 % 7) as f32 - 3.0) * 0.4 + 0.1)
        .collect();
    for out_act in [Activation::Tanh, Activation::Identity, Activation::Sigmoid] {
        let s = spec(3, &[5, 4], 2, Activation::Tanh, out_act);
        let mut m = Mlp::new(&s, 7);
        let grad = m.param_grad(&x, n, &g);
        assert_eq!(grad.len(), m.num_params());
        let p0 = m.params();
        let eps = 1e-3f32;
        let mut big = 0;
        for i in 0..p0.len() {
            let mut p = p0.clone();
            p[i] = p0[i] + eps;
            m.set_params(&p).expect("same length");
            let lp = dot_loss(&m, &x, n, &g);
            p[i] = p0[i] - eps;
            m.set_params(&p).expect("same length");
            let lm = dot_loss(&m, &x, n, &g);
            let fd = (lp - lm) / (2.0 * eps as f64);
            let an = grad[i] as f64;
            let tol = 1e-2 * fd.abs().max(an.abs()) + 2e-4;
            assert!(
                (fd - an).abs() <= tol,
                "{out_act:?} param {i}: autodiff {an} vs finite diff {fd}"
            );
            if fd.abs() > 1e-2 {
                big += 1;
            }
        }
        // Guard against a vacuous pass (all-zero gradients).
        assert!(
            big > p0.len() / 2,
            "{out_act:?}: only {big} sizeable gradients"
        );
        m.set_params(&p0).expect("same length");

        let (y, g2) = m.forward_and_grad(&x, n, &g);
        assert_eq!(bits(&y), bits(&m.forward(&x, n)));
        assert_eq!(bits(&g2), bits(&grad));
    }
}

#[test]
fn param_grad_is_linear_in_grad_out() {
    // Gradient of Σ y·g is linear in g: doubling g doubles every gradient exactly.
    let m = Mlp::new(&spec(2, &[3], 2, Activation::Relu, Activation::Identity), 3);
    let x = [0.3, -0.7, 1.1, 0.2];
    let g = [0.5, -1.0, 0.25, 2.0];
    let g2: Vec<f32> = g.iter().map(|v| v * 2.0).collect();
    let a = m.param_grad(&x, 2, &g);
    let b = m.param_grad(&x, 2, &g2);
    for (a, b) in a.iter().zip(&b) {
        assert_eq!(a * 2.0, *b);
    }
    assert!(m.param_grad(&[], 0, &[]).iter().all(|&v| v == 0.0));
}

// ---------- 3. Adam closed form ----------

#[test]
fn adam_first_step_closed_form_single_parameter() {
    let cfg = AdamConfig {
        lr: 0.01,
        ..AdamConfig::default()
    };
    let mut opt = Adam::new(cfg);
    let mut p = vec![vec![0.5f32]];
    opt.step(&mut p, &[vec![2.0]]);
    // First step: m̂ = g, v̂ = g², so Δ = lr·g/(|g|+ε).
    let want = (0.5f64 - 0.01 * 2.0 / (2.0 + 1e-8)) as f32;
    assert_eq!(p[0][0], want);
    assert_eq!(opt.steps(), 1);

    // Second step with g = -1: m = .9·.2 + .1·(-1) = 0.08, v = .999·.004 + .001 = 0.004996,
    // bias corrections 1-.9² = 0.19 and 1-.999² = 0.001999.
    opt.step(&mut p, &[vec![-1.0]]);
    let delta = 0.01 * (0.08 / 0.19) / ((0.004996f64 / 0.001999).sqrt() + 1e-8);
    let want2 = (want as f64 - delta) as f32;
    assert!(
        (p[0][0] - want2).abs() <= f32::EPSILON,
        "{} vs {want2}",
        p[0][0]
    );
}

#[test]
fn adam_first_step_on_model_moves_each_param_by_lr_sign() {
    // y = w·x + b; L = y·g with x = 2, g = 3  →  dL/dw = 6, dL/db = 3.
    let s = spec(1, &[], 1, Activation::Identity, Activation::Identity);
    let mut m = Mlp::new(&s, 0);
    m.set_params(&[0.25, -0.5]).expect("2 params");
    let mut opt = Adam::new(AdamConfig {
        lr: 0.1,
        ..AdamConfig::default()
    });
    let y = m.backward_step(&[2.0], 1, &[3.0], &mut opt);
    assert_eq!(y, vec![0.0]);
    let p = m.params();
    assert_eq!(p[0], (0.25f64 - 0.1 * 6.0 / (6.0 + 1e-8)) as f32);
    assert_eq!(p[1], (-0.5f64 - 0.1 * 3.0 / (3.0 + 1e-8)) as f32);

    // set_lr changes the step size; a zero lr freezes the parameters.
    opt.set_lr(0.0);
    assert_eq!(opt.lr(), 0.0);
    m.backward_step(&[2.0], 1, &[3.0], &mut opt);
    assert_eq!(bits(&m.params()), bits(&p));

    // apply_grad with an explicit gradient is the same update as backward_step.
    let mut a = Mlp::new(&s, 1);
    let mut b = a.clone();
    let (mut oa, mut ob) = (
        Adam::new(AdamConfig::default()),
        Adam::new(AdamConfig::default()),
    );
    a.backward_step(&[2.0], 1, &[3.0], &mut oa);
    let g = b.param_grad(&[2.0], 1, &[3.0]);
    b.apply_grad(&g, &mut ob).expect("right length");
    assert_eq!(bits(&a.params()), bits(&b.params()));
}

#[test]
#[should_panic(expected = "one Adam per model")]
fn adam_rejects_a_second_model() {
    let mut opt = Adam::new(AdamConfig::default());
    let mut a = Mlp::new(
        &spec(1, &[], 1, Activation::Identity, Activation::Identity),
        0,
    );
    let mut b = Mlp::new(
        &spec(2, &[], 1, Activation::Identity, Activation::Identity),
        0,
    );
    a.backward_step(&[1.0], 1, &[1.0], &mut opt);
    b.backward_step(&[1.0, 1.0], 1, &[1.0], &mut opt);
}

// ---------- 4. XOR ----------

const XOR_X: [f32; 8] = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0];
const XOR_T: [f32; 4] = [0.0, 1.0, 1.0, 0.0];

/// dL/dy of mean BCE for sigmoid outputs; y is clamped so the division is finite.
fn bce_grad(y: &[f32], t: &[f32]) -> Vec<f32> {
    let n = y.len() as f32;
    y.iter()
        .zip(t)
        .map(|(&y, &t)| {
            let y = y.clamp(1e-6, 1.0 - 1e-6);
            (y - t) / (y * (1.0 - y)) / n
        })
        .collect()
}

fn train_xor(seed: u64, steps: usize) -> Mlp {
    let s = spec(2, &[16], 1, Activation::Tanh, Activation::Sigmoid);
    let mut m = Mlp::new(&s, seed);
    let mut opt = Adam::new(AdamConfig {
        lr: 0.02,
        ..AdamConfig::default()
    });
    for _ in 0..steps {
        let y = m.forward(&XOR_X, 4);
        let g = bce_grad(&y, &XOR_T);
        m.backward_step(&XOR_X, 4, &g, &mut opt);
    }
    m
}

#[test]
fn learns_xor() {
    for seed in [0, 1, 2] {
        let m = train_xor(seed, 2000);
        let y = m.forward(&XOR_X, 4);
        let correct = y
            .iter()
            .zip(XOR_T)
            .filter(|(y, t)| (**y > 0.5) == (*t > 0.5))
            .count();
        let bce: f32 = y
            .iter()
            .zip(XOR_T)
            .map(|(&y, t)| -(t * y.ln() + (1.0 - t) * (1.0 - y).ln()))
            .sum::<f32>()
            / 4.0;
        assert!(correct as f32 / 4.0 > 0.9, "seed {seed}: outputs {y:?}");
        assert!(bce < 0.1, "seed {seed}: bce {bce}");
    }
}

// ---------- 5. determinism ----------

#[test]
fn init_is_deterministic_and_seed_dependent() {
    let s = spec(17, &[64, 64], 6, Activation::Tanh, Activation::Identity);
    let a = Mlp::new(&s, 42).params();
    let b = Mlp::new(&s, 42).params();
    let c = Mlp::new(&s, 43).params();
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    assert_eq!(a.len(), 17 * 64 + 64 + 64 * 64 + 64 + 64 * 6 + 6);

    // Golden values pin the stream (ChaCha8 + our uniform mapping) across
    // machines and dependency updates (recorded from this implementation).
    let golden = Mlp::new(
        &spec(2, &[], 1, Activation::Identity, Activation::Identity),
        42,
    );
    let g = golden.params();
    assert_eq!(bits(&g), [1048818936, 1059259489, 3184652119]);
    assert!(g.iter().all(|w| w.abs() <= 1.0 / 2f32.sqrt()));
}

#[test]
fn init_follows_pytorch_bounds() {
    let s = spec(49, &[64], 1, Activation::Relu, Activation::Sigmoid);
    let p = Mlp::new(&s, 5).params();
    let (l1, l2) = p.split_at(49 * 64 + 64);
    for (layer, fan_in) in [(l1, 49.0f64), (l2, 64.0)] {
        let bound = 1.0 / fan_in.sqrt();
        assert!(layer.iter().all(|&w| (w as f64).abs() <= bound));
    }
    // U(-b, b) has variance b²/3; check the big layer's empirical moments.
    let b2 = 1.0 / 49.0;
    let mean = l1.iter().map(|&w| w as f64).sum::<f64>() / l1.len() as f64;
    let var = l1.iter().map(|&w| (w as f64 - mean).powi(2)).sum::<f64>() / l1.len() as f64;
    assert!(mean.abs() < 0.01, "mean {mean}");
    assert!((var / (b2 / 3.0) - 1.0).abs() < 0.1, "var {var}");
}

#[test]
fn training_runs_are_bit_identical() {
    let a = train_xor(9, 300);
    let b = train_xor(9, 300);
    assert_eq!(bits(&a.params()), bits(&b.params()));
    assert_eq!(bits(&a.forward(&XOR_X, 4)), bits(&b.forward(&XOR_X, 4)));
}

#[test]
fn determinism_independent_of_thread_count() {
    // Big enough that gemm actually splits the matmuls across rayon threads.
    let s = spec(17, &[64, 64], 6, Activation::Tanh, Activation::Identity);
    let m = Mlp::new(&s, 3);
    let n = 2048;
    let x: Vec<f32> = (0..n * 17)
        .map(|i| ((i * 31 % 97) as f32 / 97.0) - 0.5)
        .collect();
    let g: Vec<f32> = (0..n * 6)
        .map(|i| ((i * 13 % 29) as f32 / 29.0) - 0.5)
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        pool.install(|| (bits(&m.forward(&x, n)), bits(&m.param_grad(&x, n, &g))))
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(4));
    // Repeated calls on the default pool agree too.
    assert_eq!(bits(&m.forward(&x, n)), one.0);
    assert_eq!(bits(&m.param_grad(&x, n, &g)), one.1);
}

// ---------- 6. parameter I/O errors ----------

#[test]
fn set_params_wrong_length_is_an_error() {
    let mut m = hand_net(Activation::Tanh);
    assert_eq!(m.num_params(), 9);
    assert_eq!(
        m.set_params(&[0.0; 8]),
        Err(NnError::ParamLength {
            expected: 9,
            got: 8
        })
    );
    assert!(m.set_params(&[0.0; 10]).is_err());
    // A failed call leaves the parameters untouched.
    assert_eq!(m.params(), HAND_PARAMS.to_vec());
    let mut opt = Adam::new(AdamConfig::default());
    assert!(m.apply_grad(&[0.0; 3], &mut opt).is_err());
    assert_eq!(opt.steps(), 0);
}

#[test]
fn params_roundtrip_and_invalid_spec() {
    let s = spec(3, &[4], 2, Activation::Relu, Activation::Tanh);
    let a = Mlp::new(&s, 1);
    let mut b = Mlp::new(&s, 2);
    b.set_params(&a.params()).expect("same spec");
    assert_eq!(bits(&a.params()), bits(&b.params()));
    assert_eq!(
        bits(&a.forward(&[0.1, 0.2, 0.3], 1)),
        bits(&b.forward(&[0.1, 0.2, 0.3], 1))
    );

    let bad = spec(3, &[0], 2, Activation::Relu, Activation::Tanh);
    assert!(matches!(
        Mlp::try_new(&bad, 0),
        Err(NnError::InvalidSpec(_))
    ));
}

#[test]
fn spec_serde_uses_snake_case() {
    let s = spec(2, &[8], 1, Activation::Relu, Activation::Sigmoid);
    let j = serde_json::to_string(&s).expect("serialize");
    assert!(j.contains("\"relu\"") && j.contains("\"sigmoid\""), "{j}");
    let back: MlpSpec = serde_json::from_str(&j).expect("deserialize");
    assert_eq!(back, s);
}

#[test]
fn model_and_optimiser_are_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<Mlp>();
    check::<Adam>();
}

// ---------- bench ----------

#[test]
fn bench_mlp_reports_positive_times() {
    // Fewer iterations in debug builds; run with --release --nocapture for real numbers.
    let iters = if cfg!(debug_assertions) { 5 } else { 500 };
    let cases = [
        (
            spec(49, &[64, 64], 1, Activation::Relu, Activation::Sigmoid),
            64,
        ),
        (
            spec(17, &[64, 64], 6, Activation::Tanh, Activation::Identity),
            64,
        ),
        (
            spec(17, &[64, 64], 6, Activation::Tanh, Activation::Identity),
            2048,
        ),
    ];
    for (s, batch) in cases {
        let r = bench_mlp(&s, batch, iters);
        println!(
            "bench_mlp {}->{:?}->{} {:?}/{:?} batch {batch}: forward {:.1} us, train step {:.1} us",
            s.input,
            s.hidden,
            s.output,
            s.hidden_activation,
            s.output_activation,
            r.forward_us,
            r.train_step_us
        );
        assert!(r.forward_us.is_finite() && r.forward_us > 0.0);
        assert!(r.train_step_us.is_finite() && r.train_step_us > 0.0);
    }
}

// ---------- the one-hot table: same numbers as the identity batch ----------

#[test]
fn one_hot_forward_and_step_equal_the_identity_batch_bit_for_bit() {
    for (hidden, act) in [
        (vec![], Activation::Sigmoid),
        (vec![7], Activation::Relu),
        (vec![5, 3], Activation::Tanh),
    ] {
        let d = 13;
        let mut a = Mlp::new(&spec(d, &hidden, 1, act, Activation::Sigmoid), 4);
        let mut b = a.clone();
        let mut eye = vec![0.0f32; d * d];
        for i in 0..d {
            eye[i * d + i] = 1.0;
        }
        assert_eq!(bits(&a.forward_one_hot()), bits(&a.forward(&eye, d)));
        let g: Vec<f32> = (0..d).map(|i| (i as f32 - 6.0) * 0.37).collect();
        let mut oa = Adam::new(AdamConfig::default());
        let mut ob = Adam::new(AdamConfig::default());
        for _ in 0..3 {
            let ya = a.backward_step_one_hot(&g, &mut oa);
            let yb = b.backward_step(&eye, d, &g, &mut ob);
            assert_eq!(bits(&ya), bits(&yb));
        }
        assert_eq!(bits(&a.params()), bits(&b.params()), "{hidden:?}");
    }
}
