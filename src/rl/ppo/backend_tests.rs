//! Both network backends through the agent: determinism, checkpoints, and
//! interchangeable states.

use super::bench::{SyntheticEnv, BENCH_ACT_DIM, BENCH_OBS_DIM};
use super::*;
use crate::envs::Environment;
use crate::seed::Rng;
use rand_chacha::rand_core::SeedableRng;

const BACKENDS: [NetBackend; 2] = [NetBackend::Native, NetBackend::Dfdx];

fn cfg(backend: NetBackend) -> PpoConfig {
    PpoConfig {
        n_steps: 64,
        batch_size: 32,
        n_epochs: 2,
        backend,
        ..PpoConfig::default()
    }
}

fn agent(backend: NetBackend, seed: u64) -> PpoLagrangian {
    let (lo, hi) = ([-1.0; BENCH_ACT_DIM], [1.0; BENCH_ACT_DIM]);
    PpoLagrangian::new(
        &cfg(backend),
        BENCH_OBS_DIM,
        BENCH_ACT_DIM,
        2,
        &lo,
        &hi,
        seed,
    )
    .expect("valid agent")
}

fn learn(a: &mut PpoLagrangian, steps: usize, rng: &mut Rng) {
    let mut envs: Vec<Box<dyn Environment>> = (0..2)
        .map(|_| Box::new(SyntheticEnv::new(50)) as Box<dyn Environment>)
        .collect();
    a.learn(&mut envs, 0, steps, &TrueCost, None, rng, &mut |_| {})
        .expect("learn");
}

fn json(a: &PpoLagrangian) -> String {
    serde_json::to_string(&a.state()).expect("state serialises")
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn same_seed_gives_bit_identical_state_on_both_backends() {
    for backend in BACKENDS {
        let run = |seed: u64| {
            let mut a = agent(backend, seed);
            learn(&mut a, 2 * 64 * 2, &mut Rng::seed_from_u64(11));
            a
        };
        let (a, b, c) = (run(5), run(5), run(6));
        assert_eq!(json(&a), json(&b), "{backend:?}");
        assert_ne!(a.pi.params(), c.pi.params(), "{backend:?}");
        assert_ne!(a.pi.params(), agent(backend, 5).pi.params(), "{backend:?}");
    }
}

#[test]
fn checkpoint_resume_is_bit_identical_on_both_backends() {
    for backend in BACKENDS {
        let mut a = agent(backend, 3);
        let mut rng = Rng::seed_from_u64(4);
        learn(&mut a, 64 * 2, &mut rng);
        let text = json(&a);
        let state: PpoState = serde_json::from_str(&text).expect("state parses");
        assert_eq!(state.config.backend, backend);
        let mut b = PpoLagrangian::from_state(state).expect("valid state");
        assert_eq!(json(&b), text, "{backend:?}: state must round-trip exactly");
        let mut rng_b = rng.clone();
        learn(&mut a, 2 * 64 * 2, &mut rng);
        learn(&mut b, 2 * 64 * 2, &mut rng_b);
        assert_eq!(json(&a), json(&b), "{backend:?}");
    }
}

#[test]
fn backends_share_init_and_states_and_agree_numerically() {
    let (n, d) = (agent(NetBackend::Native, 8), agent(NetBackend::Dfdx, 8));
    assert_eq!(n.pi.params(), d.pi.params());
    assert_eq!(n.vf.params(), d.vf.params());
    assert_eq!(n.cvf.params(), d.cvf.params());
    // Train on one backend, resume on the other: the same agent, up to rounding.
    let mut a = agent(NetBackend::Native, 8);
    let mut b = agent(NetBackend::Dfdx, 8);
    learn(&mut a, 64 * 2, &mut Rng::seed_from_u64(1));
    learn(&mut b, 64 * 2, &mut Rng::seed_from_u64(1));
    assert!(max_diff(&a.pi.params(), &b.pi.params()) < 1e-4);
    assert!(max_diff(&a.vf.params(), &b.vf.params()) < 1e-4);
    let mut s = a.state();
    s.config.backend = NetBackend::Dfdx;
    let c = PpoLagrangian::from_state(s).expect("native state on dfdx");
    assert!(matches!(c.pi, Net::Dfdx(_)));
    assert_eq!(c.pi.params(), a.pi.params());
    let obs: Vec<f64> = (0..3 * BENCH_OBS_DIM)
        .map(|k| (k as f64 * 0.3).sin())
        .collect();
    let mut rng = Rng::seed_from_u64(0);
    let act_a = a.act_batch(&obs, &[0, 1, 1], true, &mut rng).expect("act");
    let act_c = c.act_batch(&obs, &[0, 1, 1], true, &mut rng).expect("act");
    for (x, y) in act_a.iter().zip(&act_c) {
        assert!((x - y).abs() < 1e-5, "{x} vs {y}");
    }
    // States written before the backend field existed load as native.
    let mut v: serde_json::Value = serde_json::to_value(b.state()).expect("ser");
    if let Some(cfg) = v.get_mut("config").and_then(|c| c.as_object_mut()) {
        cfg.remove("backend");
    }
    let old: PpoState = serde_json::from_value(v).expect("old state parses");
    assert_eq!(old.config.backend, NetBackend::Native);
    let back: NetBackend = serde_json::from_str("\"dfdx\"").expect("snake_case");
    assert_eq!(back, NetBackend::Dfdx);
}
