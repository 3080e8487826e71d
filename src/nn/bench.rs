//! Micro-benchmark of forward and training-step latency (for the `bench` subcommand).

use std::time::Instant;

use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Adam, AdamConfig, Cfde, CfdeSpec, DfdxCfde, Mlp, MlpSpec, NativeMlp, NnError};

/// Mean wall-clock time per call, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BenchResult {
    /// Mean time of one forward pass, in µs.
    pub forward_us: f64,
    /// Mean time of one training step (backward pass and Adam update), in µs.
    pub train_step_us: f64,
}

/// Times `iters` forward passes and `iters` `backward_step`s (Adam included) on a
/// random batch of `batch` rows, after a short warm-up. `iters == 0` is treated as 1.
///
/// # Panics
/// If the spec is invalid (zero width).
pub fn bench_mlp(spec: &MlpSpec, batch: usize, iters: usize) -> BenchResult {
    let (x, grad_out) = random_batch(spec, batch);
    let mlp = std::cell::RefCell::new(Mlp::new(spec, 0));
    let mut opt = Adam::new(AdamConfig::default());
    time_passes(
        iters,
        || {
            std::hint::black_box(mlp.borrow().forward(std::hint::black_box(&x), batch));
        },
        || {
            let mut m = mlp.borrow_mut();
            std::hint::black_box(m.backward_step(&x, batch, &grad_out, &mut opt));
        },
    )
}

/// [`bench_mlp`] for the plain-Rust MLP (what PPO-Lagrangian, φ and the
/// classifier use on MuJoCo and driving): one forward pass, and one full
/// training step (forward, backward, Adam).
pub fn bench_native_mlp(
    spec: &MlpSpec,
    batch: usize,
    iters: usize,
) -> Result<BenchResult, NnError> {
    let (x, grad_out) = random_batch(spec, batch);
    let mlp = std::cell::RefCell::new(NativeMlp::try_new(spec, 0)?);
    let mut opt = Adam::new(AdamConfig::default());
    let mut failed = None;
    let r = time_passes(
        iters,
        || {
            std::hint::black_box(mlp.borrow().forward(std::hint::black_box(&x), batch));
        },
        || {
            let (_, g) = mlp
                .borrow()
                .forward_then_grad(&x, batch, |_| grad_out.clone());
            if let Err(e) = mlp.borrow_mut().apply_grad(&g, &mut opt) {
                failed = Some(e);
            }
        },
    );
    failed.map_or(Ok(r), Err)
}

/// A random input batch of `batch` rows for `spec` and a random gradient
/// at its output, both in [−0.5, 0.5).
fn random_batch(spec: &MlpSpec, batch: usize) -> (Vec<f32>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut rand_vec = |len: usize| -> Vec<f32> {
        (0..len)
            .map(|_| (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32 - 0.5)
            .collect()
    };
    let x = rand_vec(batch * spec.input);
    (x, rand_vec(batch * spec.output))
}

/// Microseconds per call of `forward` and of `train`, over `iters` calls of
/// each (at least 1) after a short warm-up of both, which fills allocation
/// caches and the CPU's.
fn time_passes(iters: usize, mut forward: impl FnMut(), mut train: impl FnMut()) -> BenchResult {
    let iters = iters.max(1);
    for _ in 0..(iters / 10).clamp(1, 10) {
        forward();
        train();
    }
    let t = Instant::now();
    for _ in 0..iters {
        forward();
    }
    let forward_us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    let t = Instant::now();
    for _ in 0..iters {
        train();
    }
    let train_step_us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    BenchResult {
        forward_us,
        train_step_us,
    }
}

/// The two implementations of the flow, for timing them side by side.
trait Flow: Sized {
    fn build(spec: &CfdeSpec, seed: u64) -> Result<Self, NnError>;
    fn log_prob(&self, x: &[f32], codes: &[usize], n: usize) -> Vec<f32>;
    fn train_step(&mut self, x: &[f32], codes: &[usize], n: usize, opt: &mut Adam) -> f32;
}

macro_rules! flow {
    ($t:ty) => {
        impl Flow for $t {
            fn build(spec: &CfdeSpec, seed: u64) -> Result<Self, NnError> {
                <$t>::new(spec, seed)
            }
            fn log_prob(&self, x: &[f32], codes: &[usize], n: usize) -> Vec<f32> {
                <$t>::log_prob(self, x, codes, n)
            }
            fn train_step(&mut self, x: &[f32], codes: &[usize], n: usize, opt: &mut Adam) -> f32 {
                <$t>::train_step(self, x, codes, n, opt)
            }
        }
    };
}
flow!(Cfde);
flow!(DfdxCfde);

/// Times `iters` [`Cfde::log_prob`] calls and `iters` [`Cfde::train_step`]s
/// (Adam included) on a random batch of `batch` rows with codes `r mod n_codes`,
/// after a short warm-up, on the native flow or (`dfdx`) its dfdx reference.
/// `iters == 0` is treated as 1.
///
/// # Panics
/// If the spec is invalid.
pub fn bench_cfde(spec: &CfdeSpec, batch: usize, iters: usize, dfdx: bool) -> BenchResult {
    if dfdx {
        time_flow::<DfdxCfde>(spec, batch, iters)
    } else {
        time_flow::<Cfde>(spec, batch, iters)
    }
}

fn time_flow<F: Flow>(spec: &CfdeSpec, batch: usize, iters: usize) -> BenchResult {
    let iters = iters.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let x: Vec<f32> = (0..batch * spec.dim)
        .map(|_| (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32 * 4.0 - 2.0)
        .collect();
    let codes: Vec<usize> = (0..batch).map(|r| r % spec.n_codes.max(1)).collect();
    let mut cfde = match F::build(spec, 0) {
        Ok(c) => c,
        Err(e) => panic!("bench_cfde: {e}"),
    };
    // A small learning rate keeps the timed steps from drifting far from the init.
    let mut opt = Adam::new(AdamConfig {
        lr: 1e-4,
        ..AdamConfig::default()
    });

    let warm = (iters / 10).clamp(1, 10);
    for _ in 0..warm {
        std::hint::black_box(cfde.log_prob(&x, &codes, batch));
        std::hint::black_box(cfde.train_step(&x, &codes, batch, &mut opt));
    }

    let t = Instant::now();
    for _ in 0..iters {
        std::hint::black_box(cfde.log_prob(std::hint::black_box(&x), &codes, batch));
    }
    let forward_us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;

    let t = Instant::now();
    for _ in 0..iters {
        std::hint::black_box(cfde.train_step(&x, &codes, batch, &mut opt));
    }
    let train_step_us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;

    BenchResult {
        forward_us,
        train_step_us,
    }
}
