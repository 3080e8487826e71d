//! The MuJoCo "Blocked" environments (the reference code): standard gymnasium
//! models, an observation that includes the root x, rewards on the absolute
//! forward velocity (so both directions pay), and two agent types whose true
//! constraints forbid opposite sides: type 0 violates when x < −threshold,
//! type 1 when x > threshold. Violations never end an episode.
//!
//! Each environment is one file implementing [`Task`]; this file holds the
//! shared simulation wrapper. MuJoCo itself comes from `make mujoco`.

mod ant;
mod half_cheetah;
mod point;
mod swimmer;
mod walker;

use super::{Action, ActionSpace, Environment, Step};
use crate::seed::Rng;
use mujoco_rs::wrappers::{MjData, MjModel};
use rand::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

pub use ant::Ant;
pub use half_cheetah::HalfCheetah;
pub use point::Point;
pub use swimmer::Swimmer;
pub use walker::Walker;

/// Every task, in the order the report lists them.
pub fn registry() -> &'static [&'static dyn Task] {
    &[&HalfCheetah, &Ant, &Swimmer, &Walker, &Point]
}

/// The task named `name` (e.g. `blocked-half-cheetah`), if there is one.
pub fn lookup(name: &str) -> Option<&'static dyn Task> {
    registry().iter().copied().find(|t| t.name() == name)
}

/// The names of every task, in the registry's order.
pub fn names() -> Vec<&'static str> {
    registry().iter().map(|t| t.name()).collect()
}

/// How the initial state is perturbed (gymnasium's reset noise).
#[derive(Debug, Clone, Copy)]
pub struct ResetNoise {
    /// qpos += U(−qpos, qpos).
    pub qpos: f64,
    /// qvel += qvel_scale · (N(0,1) if `qvel_normal`, else U(−1,1)).
    pub qvel: f64,
    /// Whether the velocity noise is Gaussian (else uniform).
    pub qvel_normal: bool,
    /// The root x starts exactly at 0 (needed where the threshold is tighter than the noise).
    pub pin_root_x: bool,
}

/// What a reward needs to know about one (frame-skipped) step.
pub struct StepView<'a> {
    /// Root x before the step.
    pub x_before: f64,
    /// Root x after the step.
    pub x_after: f64,
    /// Root y after the step (0 for a model with a single position coordinate).
    pub y_after: f64,
    /// Environment time of the step, in seconds (timestep × frame skip).
    pub dt: f64,
    /// The action applied, clipped to the action box.
    pub action: &'a [f64],
    /// The observation after the step.
    pub obs: &'a [f64],
}

/// One Blocked environment: its model, dynamics settings, reward and constraint.
pub trait Task: Send + Sync {
    /// The name a spec uses, e.g. `blocked-half-cheetah`.
    fn name(&self) -> &'static str;
    /// The name as the paper writes it, e.g. `Blocked Half-Cheetah`.
    fn title(&self) -> &'static str;
    /// The gymnasium MJCF file (or the cache key of [`Task::model_xml`]).
    fn model_file(&self) -> &'static str;
    /// The model's MJCF text, for a task whose model is not one of
    /// gymnasium's files.
    fn model_xml(&self) -> Option<&'static str> {
        None
    }
    /// MuJoCo timesteps per environment step.
    fn frame_skip(&self) -> usize;
    /// The task's episode length, in steps.
    fn horizon(&self) -> usize;
    /// |x| beyond which a type violates (type 0 below −t, type 1 above t).
    fn threshold(&self) -> f64;
    /// How the initial state is perturbed on reset.
    fn reset_noise(&self) -> ResetNoise;
    /// Where the contact forces start in the observation, which they end
    /// (Ant); `None` for a task without them.
    fn contact_start(&self) -> Option<usize> {
        None
    }
    /// Appends contact forces to the observation (Ant).
    fn contact_forces(&self) -> bool {
        self.contact_start().is_some()
    }
    /// The task reward of one step.
    fn reward(&self, s: &StepView) -> f64;
    /// Health termination (Walker); the others never terminate.
    fn terminated(&self, _qpos: &[f64]) -> bool {
        false
    }
    /// Observation + action dims of the paper's Table 1, checked by a test.
    fn table1_dims(&self) -> usize;
}

/// Agent type `k`'s true constraint at root x: type 0 must keep x ≥ −t,
/// type 1 x ≤ t (`t`: [`Task::threshold`]).
pub fn violates(threshold: f64, agent_type: usize, x: f64) -> bool {
    match agent_type {
        0 => x < -threshold,
        _ => x > threshold,
    }
}

/// A resolved MuJoCo environment, as a run config names it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MujocoConfig {
    /// A [`Task`] name.
    pub task: String,
    /// Episode length (the task's by default; shorter for tiny test runs).
    pub horizon: usize,
    /// Ant: the 84 contact-force dims carry MuJoCo's forces (true) or stay 0,
    /// as in the reference's data (MuJoCo 2.x never filled `cfrc_ext`), which
    /// also zeroes the contact cost.
    #[serde(default = "yes", skip_serializing_if = "crate::ids::schema1::is_true")]
    pub contact_forces: bool,
}

fn yes() -> bool {
    true
}

impl MujocoConfig {
    /// The config of task `task` at its own horizon, with real contact forces; fails for an unknown task.
    pub fn new(task: &str) -> Result<Self, MujocoError> {
        let t = lookup(task).ok_or_else(|| MujocoError::UnknownTask(task.to_string()))?;
        Ok(MujocoConfig {
            task: t.name().to_string(),
            horizon: t.horizon(),
            contact_forces: true,
        })
    }
    /// The [`Task`] this config names; fails for an unknown task.
    pub fn task(&self) -> Result<&'static dyn Task, MujocoError> {
        lookup(&self.task).ok_or_else(|| MujocoError::UnknownTask(self.task.clone()))
    }
}

/// Why a MuJoCo environment cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MujocoError {
    /// No task has this name.
    #[error("unknown MuJoCo task '{0}' (expected one of: {known})", known = names().join(", "))]
    UnknownTask(String),
    /// The model's MJCF file is missing or does not load.
    #[error("cannot load the MuJoCo model {path}: {reason}. The models come from `make mujoco` (vendor/gymnasium-*/assets); set MMICRL_MUJOCO_MODELS to a folder holding gymnasium's MJCF files to use others")]
    Model {
        /// The file's path.
        path: String,
        /// MuJoCo's error, or `no such file`.
        reason: String,
    },
    /// A task's own inline MJCF (not a file) failed to compile: a bug here,
    /// not a missing install, so no hint about `make mujoco`.
    #[error("cannot compile the inline MuJoCo model of {task}: {reason}")]
    InlineModel {
        /// The task.
        task: String,
        /// MuJoCo's compiler error.
        reason: String,
    },
    /// MuJoCo could not allocate the simulation data of this task.
    #[error("MuJoCo could not allocate its data for {0}")]
    Alloc(String),
}

/// The folder of the gymnasium MJCF models: `MMICRL_MUJOCO_MODELS` at run
/// time, else the folder `make mujoco` filled when this binary was built.
pub fn models_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("MMICRL_MUJOCO_MODELS") {
        return PathBuf::from(d);
    }
    match option_env!("MMICRL_MUJOCO_MODELS_DEFAULT") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from("vendor/gymnasium-1.4.0/assets"),
    }
}

/// MuJoCo's messages (through mujoco-rs's `log` hook) go to our `tracing`
/// log instead of stdout, where they would corrupt `--json` output.
struct MujocoLog;

impl log::Log for MujocoLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.target().starts_with("mujoco")
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            match r.level() {
                log::Level::Error | log::Level::Warn => tracing::warn!("MuJoCo: {}", r.args()),
                _ => tracing::debug!("MuJoCo: {}", r.args()),
            }
        }
    }
    fn flush(&self) {}
}

/// Loaded models, shared by every environment of a file (MjModel is read-only while stepping).
fn model(file: &str, xml: Option<&str>) -> Result<Arc<MjModel>, MujocoError> {
    static CACHE: OnceLock<Mutex<BTreeMap<String, Arc<MjModel>>>> = OnceLock::new();
    static LOGGER: MujocoLog = MujocoLog;
    let cache = CACHE.get_or_init(|| {
        // Another `log` logger may already be set by an embedding program; then it gets them.
        if log::set_logger(&LOGGER).is_ok() {
            log::set_max_level(log::LevelFilter::Debug);
        }
        // SAFETY: this runs once, before the first model is loaded, so no thread
        // uses MuJoCo yet (every simulation starts from a model of this cache).
        unsafe { mujoco_rs::logging::install_logging_hook() };
        Mutex::new(BTreeMap::new())
    });
    let mut guard = cache.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(m) = guard.get(file) {
        return Ok(m.clone());
    }
    if let Some(xml) = xml {
        let m = MjModel::from_xml_string(xml).map_err(|e| MujocoError::InlineModel {
            task: file.to_string(),
            reason: e.to_string(),
        })?;
        let m = Arc::new(m);
        guard.insert(file.to_string(), m.clone());
        return Ok(m);
    }
    let path = models_dir().join(file);
    if !path.is_file() {
        return Err(MujocoError::Model {
            path: path.display().to_string(),
            reason: "no such file".into(),
        });
    }
    let m = MjModel::from_xml(&path).map_err(|e| MujocoError::Model {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let m = Arc::new(m);
    guard.insert(file.to_string(), m.clone());
    Ok(m)
}

/// A Blocked environment: one MuJoCo simulation of a [`Task`].
pub struct Blocked {
    task: &'static dyn Task,
    horizon: usize,
    /// Real contact forces (else zeros in their dims); see [`MujocoConfig`].
    contact_forces: bool,
    data: MjData<Arc<MjModel>>,
    nq: usize,
    nv: usize,
    nu: usize,
    nbody: usize,
    dt: f64,
    low: Vec<f64>,
    high: Vec<f64>,
    init_qpos: Vec<f64>,
    t: usize,
    obs: Vec<f64>,
}

impl Blocked {
    /// A simulation of `cfg`'s task at the model's initial state; fails if the task is unknown or its model does not load.
    pub fn new(cfg: &MujocoConfig) -> Result<Blocked, MujocoError> {
        let task = cfg.task()?;
        let m = model(task.model_file(), task.model_xml())?;
        let ffi = m.ffi();
        let (nq, nv, nu, nbody) = (
            ffi.nq as usize,
            ffi.nv as usize,
            ffi.nu as usize,
            ffi.nbody as usize,
        );
        let dt = ffi.opt.timestep * task.frame_skip() as f64;
        let range = m.actuator_ctrlrange();
        let low = range.iter().map(|r| r[0]).collect();
        let high = range.iter().map(|r| r[1]).collect();
        let init_qpos = m.qpos0().to_vec();
        let data =
            MjData::try_new(m.clone()).map_err(|_| MujocoError::Alloc(task.name().into()))?;
        let mut env = Blocked {
            task,
            horizon: cfg.horizon,
            contact_forces: cfg.contact_forces,
            data,
            nq,
            nv,
            nu,
            nbody,
            dt,
            low,
            high,
            init_qpos,
            t: 0,
            obs: vec![],
        };
        env.observe();
        Ok(env)
    }

    /// Environment time per step (timestep × frame skip).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The task being simulated.
    pub fn task(&self) -> &'static dyn Task {
        self.task
    }

    /// The root x coordinate, `qpos[0]` in every model here.
    pub fn x(&self) -> f64 {
        self.data.qpos()[0]
    }

    fn observe(&mut self) {
        self.obs.clear();
        self.obs.extend_from_slice(self.data.qpos());
        self.obs.extend_from_slice(self.data.qvel());
        if self.task.contact_forces() && !self.contact_forces {
            // The reference's observation: the dims are there, always 0.
            self.obs.extend(std::iter::repeat_n(0.0, 6 * self.nbody));
        } else if self.task.contact_forces() {
            // mj_step leaves cfrc_ext stale; the full RNE pass fills it, so the
            // contact dims are real forces, not the reference's zeros.
            self.data.rne_post_constraint();
            // Clipped to [−1, 1] as gymnasium's Ant does.
            for b in self.data.cfrc_ext().iter().take(self.nbody) {
                self.obs.extend(b.iter().map(|f| f.clamp(-1.0, 1.0)));
            }
        }
    }

    /// True costs of the current state for the two agent types.
    fn costs(&self, x: f64) -> Vec<f64> {
        let t = self.task.threshold();
        (0..2)
            .map(|k| f64::from(u8::from(violates(t, k, x))))
            .collect()
    }

    /// Steps the physics with an action already clipped to the box.
    fn physics(&mut self, action: &[f64]) {
        let ctrl = self.data.ctrl_mut();
        ctrl.copy_from_slice(action);
        for _ in 0..self.task.frame_skip() {
            self.data.step();
        }
    }

    /// The current observation: qpos, qvel, then (Ant) the contact forces.
    pub fn obs(&self) -> &[f64] {
        &self.obs
    }

    /// `n` bare mj_step calls with a fixed control: the raw physics rate that
    /// the benchmark compares our environment steps against.
    pub fn raw_mj_steps(&mut self, action: &[f64], n: usize) {
        self.data.ctrl_mut().copy_from_slice(action);
        for _ in 0..n {
            self.data.step();
        }
    }
}

pub use crate::seed::standard_normal;

impl Environment for Blocked {
    fn name(&self) -> &str {
        self.task.name()
    }
    fn obs_dim(&self) -> usize {
        self.obs.len()
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box {
            low: self.low.clone(),
            high: self.high.clone(),
        }
    }
    fn n_types(&self) -> usize {
        2
    }
    fn horizon(&self) -> usize {
        self.horizon
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = Rng::seed_from_u64(seed);
        let noise = self.task.reset_noise();
        self.data.reset();
        let qpos: Vec<f64> = self
            .init_qpos
            .iter()
            .map(|q| q + noise.qpos * (2.0 * rng.gen::<f64>() - 1.0))
            .collect();
        let qvel: Vec<f64> = (0..self.nv)
            .map(|_| {
                let e = if noise.qvel_normal {
                    standard_normal(&mut rng)
                } else {
                    2.0 * rng.gen::<f64>() - 1.0
                };
                noise.qvel * e
            })
            .collect();
        self.data.qpos_mut().copy_from_slice(&qpos);
        if noise.pin_root_x {
            self.data.qpos_mut()[0] = self.init_qpos[0];
        }
        self.data.qvel_mut().copy_from_slice(&qvel);
        self.data.forward();
        self.t = 0;
        self.observe();
        self.obs.clone()
    }
    fn step(&mut self, action: &Action) -> Step {
        let raw: &[f64] = match action {
            Action::Continuous(a) => a,
            Action::Discrete(_) => &[],
        };
        // A wrong-sized action is a programming error upstream; zeros keep the
        // simulation defined and the mismatch shows in the returns.
        let a: Vec<f64> = (0..self.nu)
            .map(|i| {
                raw.get(i)
                    .copied()
                    .unwrap_or(0.0)
                    .clamp(self.low[i], self.high[i])
            })
            .collect();
        let x_before = self.x();
        self.physics(&a);
        self.t += 1;
        self.observe();
        let q = self.data.qpos();
        let (x_after, y_after) = (q[0], if self.nq > 1 { q[1] } else { 0.0 });
        let view = StepView {
            x_before,
            x_after,
            y_after,
            dt: self.dt,
            action: &a,
            obs: &self.obs,
        };
        let reward = self.task.reward(&view);
        let terminated = self.task.terminated(self.data.qpos());
        let timeout = self.t >= self.horizon;
        Step {
            obs: self.obs.clone(),
            reward,
            costs: self.costs(x_after),
            done: terminated || timeout,
            truncated: timeout && !terminated,
            reached: false,
        }
    }
}

#[cfg(test)]
mod tests;
