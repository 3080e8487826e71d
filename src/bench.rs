//! The `bench` subcommand: micro-benchmarks of the project's networks and a
//! timing of one whole run per method. Each micro-benchmark that has a natural
//! baseline in the same suite reports its time as a ratio against it.

use crate::exec::run_one;
use crate::experts;
use crate::nn::{bench_cfde, bench_mlp, Activation, CfdeSpec, MlpSpec};
use crate::plan;
use crate::spec::Spec;
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// One micro-benchmark: mean µs per forward pass and per training step.
#[derive(Debug, Clone, Serialize)]
pub struct MicroRow {
    pub name: String,
    pub shape: String,
    pub batch: usize,
    pub forward_us: f64,
    pub train_step_us: f64,
    /// (name of the baseline row, train-step time ÷ the baseline's), if any.
    pub vs: Option<(String, f64)>,
}

/// One whole run: its wall time.
#[derive(Debug, Clone, Serialize)]
pub struct RunRow {
    pub env: String,
    pub method: String,
    pub seed: u64,
    pub iterations: u32,
    pub seconds: f64,
}

/// One MuJoCo task: raw physics against steps through our environment.
#[derive(Debug, Clone, Serialize)]
pub struct PhysicsRow {
    pub task: String,
    pub frame_skip: usize,
    /// Bare mj_step calls per second.
    pub mj_steps_per_s: f64,
    /// The environment-step rate the raw physics allows (mj_step rate ÷ frame skip).
    pub raw_env_steps_per_s: f64,
    /// Steps per second through `Blocked::step` (observation, reward, costs), one env.
    pub env_steps_per_s: f64,
    /// The same, `batch` environments stepped in lockstep on one thread.
    pub batch: usize,
    pub batch_env_steps_per_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub micro: Vec<MicroRow>,
    pub physics: Vec<PhysicsRow>,
    pub runs: Vec<RunRow>,
}

/// Raw mj_step rate and environment-step rates of every MuJoCo task, single
/// thread, uniform random actions (seeded), `seconds` of stepping per figure.
pub fn physics(seconds: f64, batch: usize) -> Result<Vec<PhysicsRow>, String> {
    use crate::envs::mujoco::{registry, Blocked, MujocoConfig};
    use crate::envs::{Action, ActionSpace, Environment};
    use rand::Rng as _;
    let mut rows = Vec::new();
    for task in registry() {
        let cfg = MujocoConfig::new(task.name()).map_err(|e| e.to_string())?;
        let mut envs: Vec<Blocked> = (0..batch.max(1))
            .map(|_| Blocked::new(&cfg))
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?;
        let ActionSpace::Box { low, high } = envs[0].action_space() else {
            return Err("a MuJoCo task with a discrete action space".into());
        };
        let mut rng = crate::seed::SeedTree::new(1).rng(task.name());
        let sample = |rng: &mut crate::seed::Rng| -> Vec<f64> {
            low.iter()
                .zip(&high)
                .map(|(l, h)| l + (h - l) * rng.gen::<f64>())
                .collect()
        };
        // Raw physics: the same action distribution and episode length as the
        // environment, a fresh control every frame-skip mj_steps.
        let e = &mut envs[0];
        e.reset(0);
        let skip = task.frame_skip();
        let (mut n, mut k, t) = (0usize, 0usize, Instant::now());
        while t.elapsed().as_secs_f64() < seconds {
            for _ in 0..100 {
                let a = sample(&mut rng);
                e.raw_mj_steps(&a, skip);
                n += skip;
                k += 1;
                if k % cfg.horizon == 0 {
                    e.reset(k as u64);
                }
            }
        }
        let mj_rate = n as f64 / t.elapsed().as_secs_f64();
        // Through the environment, one env.
        let step_for = |envs: &mut [Blocked], rng: &mut crate::seed::Rng| -> f64 {
            for (i, e) in envs.iter_mut().enumerate() {
                e.reset(i as u64);
            }
            let (mut n, t) = (0usize, Instant::now());
            while t.elapsed().as_secs_f64() < seconds {
                for (i, e) in envs.iter_mut().enumerate() {
                    let s = e.step(&Action::Continuous(sample(rng)));
                    n += 1;
                    if s.done {
                        e.reset((n + i) as u64);
                    }
                }
            }
            n as f64 / t.elapsed().as_secs_f64()
        };
        let single = step_for(&mut envs[..1], &mut rng);
        let batched = step_for(&mut envs, &mut rng);
        rows.push(PhysicsRow {
            task: task.name().to_string(),
            frame_skip: task.frame_skip(),
            mj_steps_per_s: mj_rate,
            raw_env_steps_per_s: mj_rate / task.frame_skip() as f64,
            env_steps_per_s: single,
            batch: envs.len(),
            batch_env_steps_per_s: batched,
        });
    }
    Ok(rows)
}

fn mlp(input: usize, hidden: &[usize], output: usize, out_act: Activation) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        hidden_activation: Activation::Relu,
        output_activation: out_act,
    }
}

/// The networks the Gridworld methods train, at the batch sizes they use.
pub fn micro(iters: usize) -> Vec<MicroRow> {
    let mut rows = Vec::new();
    let mut push_mlp = |name: &str, spec: MlpSpec, batch: usize, vs: Option<usize>| {
        let r = bench_mlp(&spec, batch, iters);
        rows.push((
            name.to_string(),
            format!("{}→{:?}→{}", spec.input, spec.hidden, spec.output),
            batch,
            r,
            vs,
        ));
    };
    // φ on the one-hot cell (49), one forward over the 49 cells per epoch: the
    // per-cell default, and the MLP [64, 64] it replaced.
    push_mlp("phi-cell", mlp(49, &[], 1, Activation::Sigmoid), 49, None);
    push_mlp(
        "phi-mlp64",
        mlp(49, &[64, 64], 1, Activation::Sigmoid),
        49,
        None,
    );
    // InfoGAIL's posterior q(z|s,a) on the 4 features, at a nominal batch.
    push_mlp(
        "classifier",
        mlp(4, &[64, 64], 2, Activation::Identity),
        256,
        None,
    );
    // A plain MLP as wide as one MADE block: the baseline for the CFDE rows.
    push_mlp(
        "mlp-made-sized",
        mlp(4, &[64, 64], 8, Activation::Identity),
        256,
        None,
    );
    let base = rows.len() - 1;
    let mut out: Vec<MicroRow> = rows
        .into_iter()
        .map(|(name, shape, batch, r, _)| MicroRow {
            name,
            shape,
            batch,
            forward_us: r.forward_us,
            train_step_us: r.train_step_us,
            vs: None,
        })
        .collect();
    for (blocks, batch) in [(1, 256), (3, 256), (3, 1024)] {
        let spec = CfdeSpec {
            dim: 4,
            n_codes: 2,
            hidden: vec![64, 64],
            blocks,
        };
        let r = bench_cfde(&spec, batch, iters);
        let b = &out[base];
        let vs = (batch == b.batch).then(|| (b.name.clone(), r.train_step_us / b.train_step_us));
        out.push(MicroRow {
            name: format!("cfde-{blocks}-block"),
            shape: format!("D4, 2 codes, {blocks}×MADE[64, 64]"),
            batch,
            forward_us: r.forward_us,
            train_step_us: r.train_step_us,
            vs,
        });
    }
    out
}

/// One run of every method on Gridworld setting 1 (seed 123, the default budget).
pub const RUNS_SPEC: &str = "\
name: bench
seeds: [123]
environments:
  - gridworld: {setting: 1}
methods: [mmicrl, mmicrl-ld, infogail-icrl, meicrl, b2cl]
";

/// Times whole runs of a spec, one after another on this thread (no store).
pub fn runs(path: &Path, spec_text: &str) -> Result<Vec<RunRow>, String> {
    let spec = Spec::parse(path, spec_text.to_string()).map_err(|e| e.to_string())?;
    let plan = plan::expand(&spec).map_err(|e| e.to_string())?;
    let cancel = AtomicBool::new(false);
    let mut data = std::collections::BTreeMap::new();
    let mut rows = Vec::new();
    for r in &plan.runs {
        let key = r.config.experts.key();
        if !data.contains_key(&key) {
            let ds = experts::generate_any(&r.config.experts, &mut |_, _, _| {})
                .map_err(|e| e.to_string())?;
            data.insert(key.clone(), ds);
        }
        let t = Instant::now();
        run_one(&r.config, &data[&key], &|_, _| {}, &cancel).map_err(|e| e.to_string())?;
        rows.push(RunRow {
            env: r.env.clone(),
            method: r.method.clone(),
            seed: r.seed,
            iterations: r.config.method.params.iterations,
            seconds: t.elapsed().as_secs_f64(),
        });
    }
    Ok(rows)
}

/// Plain-text rendering of a report.
pub fn render(r: &BenchReport) -> String {
    let mut s = String::new();
    if !r.micro.is_empty() {
        s.push_str(&format!(
            "{:<16} {:<28} {:>6} {:>12} {:>14}  vs baseline\n",
            "network", "shape", "batch", "forward µs", "train step µs"
        ));
    }
    for m in &r.micro {
        let vs =
            m.vs.as_ref()
                .map(|(n, x)| format!("{x:.2}× {n}"))
                .unwrap_or_default();
        s.push_str(&format!(
            "{:<16} {:<28} {:>6} {:>12.1} {:>14.1}  {}\n",
            m.name, m.shape, m.batch, m.forward_us, m.train_step_us, vs
        ));
    }
    if !r.physics.is_empty() {
        s.push_str(&format!(
            "\n{:<22} {:>5} {:>12} {:>14} {:>12} {:>8} {:>14}\n",
            "mujoco task", "skip", "mj_step/s", "raw env st/s", "env st/s", "ratio", "batch st/s"
        ));
        for p in &r.physics {
            s.push_str(&format!(
                "{:<22} {:>5} {:>12.0} {:>14.0} {:>12.0} {:>7.2}× {:>10.0} (×{})\n",
                p.task,
                p.frame_skip,
                p.mj_steps_per_s,
                p.raw_env_steps_per_s,
                p.env_steps_per_s,
                p.env_steps_per_s / p.raw_env_steps_per_s,
                p.batch_env_steps_per_s,
                p.batch
            ));
        }
    }
    if !r.runs.is_empty() {
        s.push_str(&format!(
            "\n{:<20} {:<16} {:>6} {:>10} {:>10}\n",
            "environment", "method", "seed", "iterations", "seconds"
        ));
        for x in &r.runs {
            s.push_str(&format!(
                "{:<20} {:<16} {:>6} {:>10} {:>10.2}\n",
                x.env, x.method, x.seed, x.iterations, x.seconds
            ));
        }
    }
    s
}
