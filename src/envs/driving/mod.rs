//! Car following in one lane on highD-format data (paper §5.4).
//!
//! The lead vehicle's trajectory is replayed from the data; the ego vehicle
//! starts where one of the data's followers was at a random frame of one of
//! its car-following segments, and its action is its longitudinal
//! acceleration in [`DrivingConfig::accel`]. Each step lasts
//! `frame_skip / frameRate` seconds:
//!
//! - v' = max(0, v + a dt); the distance driven Δs = (v + v') dt / 2 (or
//!   v² / (−2a) where the vehicle stops within the step);
//! - gap' = the leader's rear bumper − the ego's front bumper, after the step;
//! - the observation is (gap, v, v_leader, v_leader − v, previous a): the gap
//!   first, so that the continuous loop's boundary reads φ along it;
//! - the reward is progress minus a comfort term,
//!   Δs / (v_ref dt) − c (a − a_prev)², v_ref = [`V_REF`], c = `comfort`;
//! - the true cost of type k is 1 when gap' < `min_gaps[k]`;
//! - a gap' ≤ 0 is a collision. The ego stays crashed to the horizon
//!   (`collision: absorb`, what a spec gets by default): every later step
//!   repeats the collision's observation, with no progress and every type's
//!   true cost 1. Or it ends the episode (`collision: end`, the config's
//!   `None`). The horizon truncates the episode.
//!
//! [`generate`] writes the default data, [`highd`] reads any highD recording.

pub mod generate;
pub mod highd;
mod scenes;

pub use scenes::{data_hash, segments, Scenes, Segment};

/// The scenes of `cfg`, read once per process (see [`Driving::new`]).
pub fn scenes_for(cfg: &DrivingConfig) -> Result<Arc<Scenes>, DrivingError> {
    scenes::load(cfg)
}

use super::{Action, ActionSpace, Environment, Step};
use rand::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The speed that makes one step's progress reward 1 (m/s).
pub const V_REF: f64 = 30.0;

/// A resolved driving environment, as a run config names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivingConfig {
    /// The label in plans and reports.
    pub name: String,
    /// The folder of the highD files, as resolved against the spec's folder.
    /// Never serialised: the data is its content (`sha256`), so the folder a
    /// sweep is started from, or a copy of the data elsewhere, changes no
    /// run id.
    #[serde(skip_serializing, default)]
    pub data: String,
    /// The recordings read, e.g. `["01"]`.
    pub recordings: Vec<String>,
    /// SHA-256 over the recordings' files: other data, other runs.
    pub sha256: String,
    /// highD `class` of each agent type's vehicles (type k: `classes[k]`).
    pub classes: Vec<String>,
    /// Type k violates its constraint where the gap is below `min_gaps[k]` m.
    pub min_gaps: Vec<f64>,
    /// Steps per episode.
    pub horizon: usize,
    /// Data frames per step.
    pub frame_skip: usize,
    /// The acceleration range [min, max], m/s².
    pub accel: [f64; 2],
    /// Weight c of the comfort term c (a − a_prev)².
    pub comfort: f64,
    /// What a collision does; `None` is `end`, left out of the run config so
    /// that the runs from before the key keep their ids. A spec that does
    /// not set the key gets `absorb`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision: Option<Collision>,
}

/// What a collision (gap ≤ 0) does to the episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Collision {
    /// It ends the episode: the lost future progress is its only penalty,
    /// and a learned cost stops with it.
    #[default]
    End,
    /// The ego stays crashed to the horizon: each later step repeats the
    /// collision's observation, earns no progress and costs every type 1, so
    /// a learned cost goes on being charged at the crashed state.
    Absorb,
}

// The floats are checked finite at plan time, so equality is reflexive.
impl Eq for DrivingConfig {}

impl DrivingConfig {
    /// Number of agent types: one per minimum gap.
    pub fn n_types(&self) -> usize {
        self.min_gaps.len()
    }
    /// Frames a segment needs for one episode.
    pub fn frames_needed(&self) -> usize {
        self.horizon * self.frame_skip + 1
    }
}

/// Why a driving environment cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DrivingError {
    /// The highD files could not be read or are malformed.
    #[error(transparent)]
    Data(#[from] highd::HighDError),
    /// The recordings' content hash differs from the one planned.
    #[error("{data}: the recordings changed since the plan was made (SHA-256 {found}, planned {planned}); run again to re-plan")]
    Changed {
        /// The data folder.
        data: String,
        /// SHA-256 of the files as read now.
        found: String,
        /// SHA-256 recorded in the plan.
        planned: String,
    },
    /// No car-following segment is long enough for one episode.
    #[error("{data}: no car-following segment of at least {frames} frames ({horizon} steps of {skip} frames); expected vehicles with the same precedingId over that many frames")]
    NoSegments {
        /// The data folder.
        data: String,
        /// Frames an episode needs.
        frames: usize,
        /// Steps per episode.
        horizon: usize,
        /// Data frames per step.
        skip: usize,
    },
}

/// The driving environment over shared, immutable scenes.
pub struct Driving {
    cfg: DrivingConfig,
    scenes: Arc<Scenes>,
    dt: f64,
    seg: usize,
    frame: usize,
    front: f64,
    speed: f64,
    prev_accel: f64,
    t: usize,
    /// The collision's observation, while the ego stays crashed.
    crashed: Option<Vec<f64>>,
}

impl Driving {
    /// Loads (or takes from the process-wide cache) the config's scenes.
    pub fn new(cfg: &DrivingConfig) -> Result<Self, DrivingError> {
        Ok(Self::from_scenes(cfg.clone(), scenes::load(cfg)?))
    }

    /// An environment over scenes already in memory.
    pub fn from_scenes(cfg: DrivingConfig, scenes: Arc<Scenes>) -> Self {
        let dt = cfg.frame_skip as f64 / scenes.frame_rate;
        Driving {
            cfg,
            scenes,
            dt,
            seg: 0,
            frame: 0,
            front: 0.0,
            speed: 0.0,
            prev_accel: 0.0,
            t: 0,
            crashed: None,
        }
    }

    /// Seconds per step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The scenes being replayed.
    pub fn scenes(&self) -> &Scenes {
        &self.scenes
    }

    /// Starts at `frame` of segment `seg` (which must leave a whole episode).
    pub fn start_at(&mut self, seg: usize, frame: usize) -> Vec<f64> {
        let s = &self.scenes.segments[seg];
        self.seg = seg;
        self.frame = frame;
        self.front = s.follower_front[frame];
        self.speed = s.follower_speed[frame];
        self.prev_accel = s.follower_accel[frame];
        self.t = 0;
        self.crashed = None;
        self.obs()
    }

    fn obs(&self) -> Vec<f64> {
        let s = &self.scenes.segments[self.seg];
        let vl = s.leader_speed[self.frame];
        observation(
            s.leader_rear[self.frame] - self.front,
            self.speed,
            vl,
            self.prev_accel,
        )
    }
}

/// The observation (gap, v, v_leader, v_leader − v, previous a).
pub fn observation(gap: f64, v: f64, vl: f64, prev_accel: f64) -> Vec<f64> {
    vec![gap, v, vl, vl - v, prev_accel]
}

/// The distance driven in `dt` from speed `v` at constant acceleration `a`,
/// stopping at 0, and the speed after.
pub fn advance(v: f64, a: f64, dt: f64) -> (f64, f64) {
    let v1 = v + a * dt;
    if v1 >= 0.0 {
        (0.5 * (v + v1) * dt, v1)
    } else {
        (v * v / (-2.0 * a), 0.0)
    }
}

/// The reward of driving `ds` in `dt` with acceleration `a` after `prev`.
pub fn reward(ds: f64, dt: f64, a: f64, prev: f64, comfort: f64) -> f64 {
    ds / (V_REF * dt) - comfort * (a - prev) * (a - prev)
}

impl Environment for Driving {
    fn name(&self) -> &str {
        &self.cfg.name
    }
    fn obs_dim(&self) -> usize {
        5
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box {
            low: vec![self.cfg.accel[0]],
            high: vec![self.cfg.accel[1]],
        }
    }
    fn n_types(&self) -> usize {
        self.cfg.n_types()
    }
    fn horizon(&self) -> usize {
        self.cfg.horizon
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = crate::seed::Rng::seed_from_u64(seed);
        let seg = rng.gen_range(0..self.scenes.segments.len());
        let slack = self.scenes.segments[seg].len() - self.cfg.frames_needed();
        let frame = rng.gen_range(0..=slack);
        self.start_at(seg, frame)
    }
    fn step(&mut self, action: &Action) -> Step {
        if let Some(obs) = &self.crashed {
            self.t += 1;
            let truncated = self.t >= self.cfg.horizon;
            return Step {
                obs: obs.clone(),
                reward: 0.0,
                costs: vec![1.0; self.cfg.n_types()],
                done: truncated,
                truncated,
                reached: false,
            };
        }
        let raw = match action {
            Action::Continuous(v) => v.first().copied().unwrap_or(0.0),
            Action::Discrete(_) => 0.0,
        };
        let [lo, hi] = self.cfg.accel;
        let a = if raw.is_finite() {
            raw.clamp(lo, hi)
        } else {
            0.0
        };
        let (ds, v1) = advance(self.speed, a, self.dt);
        let r = reward(ds, self.dt, a, self.prev_accel, self.cfg.comfort);
        self.front += ds;
        self.speed = v1;
        self.prev_accel = a;
        self.frame += self.cfg.frame_skip;
        self.t += 1;
        let obs = self.obs();
        let gap = obs[0];
        let costs = self
            .cfg
            .min_gaps
            .iter()
            .map(|&d| f64::from(u8::from(gap < d)))
            .collect();
        let mut crashed = gap <= 0.0;
        if crashed && self.cfg.collision == Some(Collision::Absorb) {
            self.crashed = Some(obs.clone());
            crashed = false;
        }
        let truncated = !crashed && self.t >= self.cfg.horizon;
        Step {
            obs,
            reward: r,
            costs,
            done: crashed || truncated,
            truncated,
            reached: false,
        }
    }
}

#[cfg(test)]
mod tests;
