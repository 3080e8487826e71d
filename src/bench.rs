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
    /// The benchmark's name, e.g. `cfde-2-block`.
    pub name: String,
    /// The network's shape, in words.
    pub shape: String,
    /// Rows per pass.
    pub batch: usize,
    /// Mean wall time of one forward pass, in µs.
    pub forward_us: f64,
    /// Mean wall time of one training step (backward pass and Adam update), in µs.
    pub train_step_us: f64,
    /// (name of the baseline row, train-step time ÷ the baseline's), if any.
    pub vs: Option<(String, f64)>,
}

/// One whole run: its wall time.
#[derive(Debug, Clone, Serialize)]
pub struct RunRow {
    /// The environment's label.
    pub env: String,
    /// The method's name.
    pub method: String,
    /// The run's seed.
    pub seed: u64,
    /// Outer iterations run.
    pub iterations: u32,
    /// Wall time of the run, in seconds.
    pub seconds: f64,
}

/// One MuJoCo task: raw physics against steps through our environment.
#[derive(Debug, Clone, Serialize)]
pub struct PhysicsRow {
    /// The task's name.
    pub task: String,
    /// MuJoCo timesteps per environment step.
    pub frame_skip: usize,
    /// Bare mj_step calls per second.
    pub mj_steps_per_s: f64,
    /// The environment-step rate the raw physics allows (mj_step rate ÷ frame skip).
    pub raw_env_steps_per_s: f64,
    /// Steps per second through `Blocked::step` (observation, reward, costs), one env.
    pub env_steps_per_s: f64,
    /// The same, `batch` environments stepped in lockstep on one thread.
    pub batch: usize,
    /// Steps per second over all `batch` environments.
    pub batch_env_steps_per_s: f64,
    /// What φ sees on the task: observation plus action dims.
    pub inputs: usize,
}

/// PPO-Lagrangian: the learner's pieces and end-to-end training throughput.
#[derive(Debug, Clone, Serialize)]
pub struct PpoBench {
    /// Policy forward (µs) at batch 1 and at the acting batch (5 envs), on the
    /// default (native) network backend.
    pub forward_b1_us: f64,
    /// Policy forward at batch 5, in µs.
    pub forward_b5_us: f64,
    /// One update on a 2048-step rollout, all 10 epochs of minibatch 64 (ms).
    pub update_ms: f64,
    /// One minibatch step of the update, in µs.
    pub minibatch_us: f64,
    /// The same four on the dfdx backend, measured in the same run (the baseline).
    pub forward_b1_us_dfdx: f64,
    /// Policy forward at batch 5 on dfdx, in µs.
    pub forward_b5_us_dfdx: f64,
    /// One update on dfdx, in ms.
    pub update_ms_dfdx: f64,
    /// One minibatch step on dfdx, in µs.
    pub minibatch_us_dfdx: f64,
    /// End-to-end training rows, one per task and variant.
    pub train: Vec<TrainRow>,
}

/// End-to-end PPO-Lagrangian training on one task, one thread.
#[derive(Debug, Clone, Serialize)]
pub struct TrainRow {
    /// The task's name.
    pub task: String,
    /// `kl-stop` (the experts' config), `full-epochs` (KL early stop off),
    /// `kl-stop-dfdx` (the experts' config on the dfdx network backend) or
    /// `forward` (the methods' forward-problem config and lockstep width).
    pub variant: String,
    /// Env steps learned from.
    pub env_steps: u64,
    /// Env steps learned per second of wall time.
    pub steps_per_s: f64,
    /// Our environment's single-thread step rate measured in the same run.
    pub env_steps_per_s: f64,
    /// Wall time collecting rollouts, in seconds.
    pub rollout_s: f64,
    /// Wall time computing values and GAE, in seconds.
    pub advantage_s: f64,
    /// Wall time in the PPO updates, in seconds.
    pub update_s: f64,
    /// Mean epochs per update (the KL stop cuts them).
    pub epochs_per_update: f64,
}

/// Everything `bench` measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// The network micro-benchmarks.
    pub micro: Vec<MicroRow>,
    /// The MuJoCo physics rates, one per task.
    pub physics: Vec<PhysicsRow>,
    /// The PPO-Lagrangian timings, where asked for.
    pub ppo: Option<PpoBench>,
    /// The whole-run timings, one per method.
    pub runs: Vec<RunRow>,
}

/// Times the PPO learner, and trains PPO-Lagrangian (5 envs in lockstep, the
/// experts' config, true cost of type 0) on each of `tasks` for `steps` env
/// steps, with and without the KL early stop.
pub fn ppo(
    iters: usize,
    tasks: &[String],
    steps: usize,
    physics: &[PhysicsRow],
) -> Result<PpoBench, String> {
    use crate::envs::mujoco::MujocoConfig;
    use crate::envs::{ActionSpace, EnvConfig, Environment};
    use crate::rl::ppo::{bench as pb, NetBackend, PpoConfig, PpoLagrangian, TrueCost};
    let e = |e: crate::rl::ppo::RlError| e.to_string();
    let (native, dfdx) = (NetBackend::Native, NetBackend::Dfdx);
    let forward_b1_us = pb::bench_policy_forward_with(native, 1, iters * 10).map_err(e)?;
    let forward_b5_us = pb::bench_policy_forward_with(native, 5, iters * 10).map_err(e)?;
    let forward_b1_us_dfdx = pb::bench_policy_forward_with(dfdx, 1, iters * 10).map_err(e)?;
    let forward_b5_us_dfdx = pb::bench_policy_forward_with(dfdx, 5, iters * 10).map_err(e)?;
    let update_iters = (iters / 100).max(2);
    let up = pb::bench_update_with(native, update_iters).map_err(e)?;
    let up_dfdx = pb::bench_update_with(dfdx, update_iters).map_err(e)?;
    let mut train = Vec::new();
    for task in tasks {
        // Driving has no PPO experts: it takes Blocked Point's config, as its
        // forward problem takes Point's defaults.
        let driving = task == crate::methods::continuous::DRIVING;
        let mcfg = MujocoConfig::new(if driving { "blocked-point" } else { task })
            .map_err(|e| e.to_string())?;
        let ecfg = EnvConfig::Mujoco(mcfg.clone());
        let scenes = if driving {
            Some(driving_scenes()?)
        } else {
            None
        };
        let make = || -> Result<Box<dyn Environment>, String> {
            match &scenes {
                Some((c, s)) => Ok(Box::new(crate::envs::driving::Driving::from_scenes(
                    c.clone(),
                    s.clone(),
                ))),
                None => ecfg.make().map_err(|e| e.to_string()),
            }
        };
        let base =
            crate::experts::continuous::learned_defaults(&mcfg, crate::spec::Profile::Quick, 1);
        // The methods' forward problem on the task: its own PPO config and
        // lockstep width (the quick profile's), what the cost model prices.
        let fwd = crate::methods::kit::mujoco_defaults::Task::from_name(task)
            .and_then(|t| {
                crate::methods::kit::mujoco_defaults::mujoco_defaults(
                    crate::spec::Profile::Quick,
                    t,
                )
                .continuous
            })
            .ok_or_else(|| format!("`{task}` has no forward-problem defaults"))?;
        for (variant, cfg, n_envs) in [
            (
                "kl-stop",
                PpoConfig {
                    backend: native,
                    ..base.ppo.clone()
                },
                base.n_envs,
            ),
            (
                "full-epochs",
                PpoConfig {
                    target_kl: None,
                    backend: native,
                    ..base.ppo.clone()
                },
                base.n_envs,
            ),
            (
                "kl-stop-dfdx",
                PpoConfig {
                    backend: dfdx,
                    ..base.ppo.clone()
                },
                base.n_envs,
            ),
            (
                FORWARD,
                PpoConfig {
                    backend: native,
                    ..fwd.ppo.clone()
                },
                fwd.n_envs,
            ),
        ] {
            let mut envs: Vec<Box<dyn Environment>> =
                (0..n_envs).map(|_| make()).collect::<Result<_, _>>()?;
            let ActionSpace::Box { low, high } = envs[0].action_space() else {
                return Err("continuous action space expected".into());
            };
            let mut agent =
                PpoLagrangian::new(&cfg, envs[0].obs_dim(), low.len(), 2, &low, &high, 1)
                    .map_err(e)?;
            let mut rng = crate::seed::SeedTree::new(1).rng("bench");
            let t = Instant::now();
            let s = agent
                .learn(&mut envs, 0, steps, &TrueCost, None, &mut rng, &mut |_| {})
                .map_err(e)?;
            let secs = t.elapsed().as_secs_f64();
            let epochs: u64 = s.per_rollout.iter().map(|r| r.epochs).sum();
            train.push(TrainRow {
                task: task.clone(),
                variant: variant.to_string(),
                env_steps: s.env_steps,
                steps_per_s: s.env_steps as f64 / secs,
                env_steps_per_s: physics
                    .iter()
                    .find(|p| &p.task == task)
                    .map(|p| p.env_steps_per_s)
                    .unwrap_or(f64::NAN),
                rollout_s: s.rollout_seconds,
                advantage_s: s.advantage_seconds,
                update_s: s.update_seconds,
                epochs_per_update: epochs as f64 / s.updates.max(1) as f64,
            });
        }
    }
    Ok(PpoBench {
        forward_b1_us,
        forward_b5_us,
        update_ms: up.update_us / 1000.0,
        minibatch_us: up.minibatch_us,
        forward_b1_us_dfdx,
        forward_b5_us_dfdx,
        update_ms_dfdx: up_dfdx.update_us / 1000.0,
        minibatch_us_dfdx: up_dfdx.minibatch_us,
        train,
    })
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
            inputs: envs[0].obs_dim() + low.len(),
        });
    }
    rows.push(driving_physics(seconds, batch)?);
    Ok(rows)
}

/// The driving environment of `bench`: the default generated data, held in
/// memory, with the default settings of a driving spec.
fn driving_scenes() -> Result<
    (
        crate::envs::driving::DrivingConfig,
        std::sync::Arc<crate::envs::driving::Scenes>,
    ),
    String,
> {
    use crate::envs::driving::{self, generate, DrivingConfig, Scenes};
    let rec =
        generate::recording(&generate::GenConfig::default(), "01").map_err(|e| e.to_string())?;
    let cfg = DrivingConfig {
        name: crate::methods::continuous::DRIVING.into(),
        data: "generated".into(),
        recordings: vec!["01".into()],
        sha256: String::new(),
        classes: vec!["Car".into(), "Truck".into()],
        min_gaps: vec![20.0, 40.0],
        horizon: 100,
        frame_skip: 5,
        accel: [-5.0, 3.0],
        comfort: 0.05,
        // A spec's default.
        collision: Some(driving::Collision::Absorb),
    };
    let scenes = std::sync::Arc::new(Scenes {
        frame_rate: rec.frame_rate,
        segments: driving::segments(&rec, cfg.frames_needed()),
    });
    Ok((cfg, scenes))
}

/// The driving environment's step rate on the default generated data (held
/// in memory), uniform random accelerations. It has no physics engine: its
/// raw figures are its own step rate.
fn driving_physics(seconds: f64, batch: usize) -> Result<PhysicsRow, String> {
    use crate::envs::driving::Driving;
    use crate::envs::{Action, Environment};
    use rand::Rng as _;
    let (cfg, scenes) = driving_scenes()?;
    let mut rng = crate::seed::SeedTree::new(1).rng("driving");
    let mut step_for = |n_envs: usize| -> f64 {
        let mut envs: Vec<Driving> = (0..n_envs.max(1))
            .map(|_| Driving::from_scenes(cfg.clone(), scenes.clone()))
            .collect();
        for (i, e) in envs.iter_mut().enumerate() {
            e.reset(i as u64);
        }
        let (mut n, t) = (0usize, Instant::now());
        while t.elapsed().as_secs_f64() < seconds {
            for (i, e) in envs.iter_mut().enumerate() {
                let a = -5.0 + 8.0 * rng.gen::<f64>();
                let s = e.step(&Action::Continuous(vec![a]));
                n += 1;
                if s.done {
                    e.reset((n + i) as u64);
                }
            }
        }
        n as f64 / t.elapsed().as_secs_f64()
    };
    let single = step_for(1);
    let batched = step_for(batch);
    Ok(PhysicsRow {
        task: cfg.name.clone(),
        frame_skip: cfg.frame_skip,
        mj_steps_per_s: single * cfg.frame_skip as f64,
        raw_env_steps_per_s: single,
        env_steps_per_s: single,
        batch: batch.max(1),
        batch_env_steps_per_s: batched,
        inputs: Driving::from_scenes(cfg.clone(), scenes.clone()).obs_dim() + 1,
    })
}

/// The PPO-Lagrangian variant that trains in the methods' forward-problem
/// config, whose rate the cost model uses.
const FORWARD: &str = "forward";

/// The micro row of φ's Half-Cheetah shape on the plain-Rust MLP, whose
/// rates the cost model's network part uses.
const PHI_MUJOCO: &str = "phi-mujoco";

/// φ on Half-Cheetah: 18 observation and 6 action dims, [64, 64, 64].
fn phi_mujoco_spec() -> MlpSpec {
    mlp(24, &[64, 64, 64], 1, Activation::Sigmoid)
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
    // Each CFDE shape on its dfdx reference (the previous code), then natively
    // with the ratio against that reference.
    // 64 rows is the size of the Gridworld's deduplicated batches.
    for (blocks, batch) in [(1, 256), (3, 64), (3, 256), (3, 1024)] {
        let spec = CfdeSpec {
            dim: 4,
            n_codes: 2,
            hidden: vec![64, 64],
            blocks,
        };
        let shape = format!("D4, 2 codes, {blocks}×MADE[64, 64]");
        let reference = bench_cfde(&spec, batch, iters, true);
        let b = &out[base];
        let vs =
            (batch == b.batch).then(|| (b.name.clone(), reference.train_step_us / b.train_step_us));
        let name = format!("cfde-{blocks}-block-dfdx");
        out.push(MicroRow {
            name: name.clone(),
            shape: shape.clone(),
            batch,
            forward_us: reference.forward_us,
            train_step_us: reference.train_step_us,
            vs,
        });
        let r = bench_cfde(&spec, batch, iters, false);
        out.push(MicroRow {
            name: format!("cfde-{blocks}-block"),
            shape,
            batch,
            forward_us: r.forward_us,
            train_step_us: r.train_step_us,
            vs: Some((name, r.train_step_us / reference.train_step_us)),
        });
    }
    // φ of one code on Half-Cheetah, one full-batch epoch: 5,000 expert,
    // 5,000 nominal and 5,000 other-type expert rows of (observation, action),
    // 18 + 6 wide; on dfdx's MLP, then on the plain-Rust one it runs on.
    let spec = phi_mujoco_spec();
    let (batch, big_iters) = (15_000, (iters / 20).max(3));
    let shape = format!("{}→{:?}→{}", spec.input, spec.hidden, spec.output);
    let reference = crate::nn::bench_mlp(&spec, batch, big_iters);
    out.push(MicroRow {
        name: "phi-mujoco-dfdx".into(),
        shape: shape.clone(),
        batch,
        forward_us: reference.forward_us,
        train_step_us: reference.train_step_us,
        vs: None,
    });
    if let Ok(r) = crate::nn::bench_native_mlp(&spec, batch, big_iters) {
        out.push(MicroRow {
            name: PHI_MUJOCO.into(),
            shape,
            batch,
            forward_us: r.forward_us,
            train_step_us: r.train_step_us,
            vs: Some((
                "phi-mujoco-dfdx".into(),
                r.train_step_us / reference.train_step_us,
            )),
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
            let ds = experts::generate_any(
                &r.config.experts,
                &|_, _, _| {},
                &experts::continuous::Checkpoints::none(),
            )
            .map_err(|e| e.to_string())?;
            data.insert(key.clone(), ds);
        }
        let t = Instant::now();
        run_one(
            &r.config,
            &data[&key],
            &|_, _| {},
            &cancel,
            None,
            &|_, _, _| {},
        )
        .map_err(|e| e.to_string())?;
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
    if let Some(p) = &r.ppo {
        s.push_str(&format!(
            "\nPPO-Lagrangian: policy forward {:.1} µs (batch 1), {:.1} µs (batch 5); update on 2048 steps \
             (10 epochs × 32 minibatches of 64, 3 nets) {:.1} ms = {:.0} µs per minibatch\n",
            p.forward_b1_us, p.forward_b5_us, p.update_ms, p.minibatch_us
        ));
        s.push_str(&format!(
            "  dfdx baseline: forward {:.1} µs (batch 1), {:.1} µs (batch 5); update {:.1} ms = {:.0} µs per minibatch\n  \
             native vs dfdx (time ratio): forward {:.2}× (batch 1), {:.2}× (batch 5); update {:.2}×\n",
            p.forward_b1_us_dfdx,
            p.forward_b5_us_dfdx,
            p.update_ms_dfdx,
            p.minibatch_us_dfdx,
            p.forward_b1_us / p.forward_b1_us_dfdx,
            p.forward_b5_us / p.forward_b5_us_dfdx,
            p.update_ms / p.update_ms_dfdx,
        ));
        if !p.train.is_empty() {
            s.push_str(&format!(
                "{:<22} {:<12} {:>9} {:>10} {:>10} {:>8} {:>9} {:>9} {:>9} {:>7}\n",
                "train (5 envs)",
                "variant",
                "steps",
                "steps/s",
                "env st/s",
                "ratio",
                "rollout s",
                "adv s",
                "update s",
                "epochs"
            ));
            for t in &p.train {
                s.push_str(&format!(
                    "{:<22} {:<12} {:>9} {:>10.0} {:>10.0} {:>7.2}× {:>9.2} {:>9.2} {:>9.2} {:>7.1}\n",
                    t.task,
                    t.variant,
                    t.env_steps,
                    t.steps_per_s,
                    t.env_steps_per_s,
                    t.steps_per_s / t.env_steps_per_s,
                    t.rollout_s,
                    t.advantage_s,
                    t.update_s,
                    t.epochs_per_update
                ));
            }
            for t in p.train.iter().filter(|t| t.variant == "kl-stop") {
                let dfdx = p
                    .train
                    .iter()
                    .find(|d| d.task == t.task && d.variant == "kl-stop-dfdx");
                if let Some(d) = dfdx {
                    s.push_str(&format!(
                        "{:<22} native vs dfdx (kl-stop): {:.2}× steps/s, update time {:.2}×\n",
                        t.task,
                        t.steps_per_s / d.steps_per_s,
                        t.update_s / d.update_s
                    ));
                }
            }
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

/// The cost model's rates (`plan::estimate`) from a report that timed the
/// physics, PPO-Lagrangian training on some tasks and Gridworld runs: each
/// task's default-config training rate and single-environment step rate,
/// and the Gridworld runs' seconds per outer iteration.
pub fn rates(r: &BenchReport, source: String) -> Result<crate::plan::estimate::Rates, String> {
    use crate::plan::estimate::{Rates, TaskRate};
    let mut mujoco = std::collections::BTreeMap::new();
    for t in r.ppo.iter().flat_map(|p| &p.train) {
        if t.variant != FORWARD {
            continue;
        }
        if let Some(ph) = r.physics.iter().find(|p| p.task == t.task) {
            mujoco.insert(
                t.task.clone(),
                TaskRate {
                    train_steps_per_s: t.steps_per_s,
                    rollout_steps_per_s: ph.env_steps_per_s,
                    inputs: ph.inputs,
                },
            );
        }
    }
    let grid: Vec<&RunRow> = r
        .runs
        .iter()
        .filter(|x| x.env.starts_with("gridworld"))
        .collect();
    let iterations: u32 = grid.iter().map(|x| x.iterations).sum();
    // φ's shape on Half-Cheetah, the plain-Rust MLP: rows × weights per second.
    let net = r.micro.iter().find(|m| m.name == PHI_MUJOCO);
    let (Some(net), false, false) = (net, mujoco.is_empty(), iterations == 0) else {
        return Err(
            "--save-rates needs the nn, physics, ppo and runs sections (with Gridworld runs)"
                .into(),
        );
    };
    let spec = phi_mujoco_spec();
    let work = net.batch as f64
        * crate::plan::estimate::weights(
            &[&[spec.input][..], &spec.hidden, &[spec.output]].concat(),
        );
    Ok(Rates {
        source,
        mujoco,
        gridworld_seconds_per_iteration: grid.iter().map(|x| x.seconds).sum::<f64>()
            / iterations as f64,
        network_train_per_s: work / (net.train_step_us * 1e-6),
        network_forward_per_s: work / (net.forward_us * 1e-6),
    })
}
