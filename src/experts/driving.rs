//! The driving environment's experts: the data's own followers. A follower's
//! agent type is the index of its highD `class` in the environment's
//! `classes` (by default Car → 0, Truck → 1); followers of other classes are
//! not used. Each car-following segment gives one demonstration: the episode
//! that starts at the segment's first frame, its observations read from the
//! data and its actions the follower's speed change per step, (v_{t+1} − v_t)
//! / dt, clipped to the action range. The labels are for evaluation only.

use super::demos::{DemoSet, DemoTrajectory};
use super::{ExpertError, ExpertQuality};
use crate::envs::driving::{self, DrivingConfig, Segment};
use serde::{Deserialize, Serialize};

/// Where a driving environment's demonstrations come from: part of the expert key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivingExpert {
    /// The driving environment: its scenes and agent types.
    pub driving: DrivingConfig,
    /// Demonstrations per agent type at most (the first segments in the data's order).
    pub per_type: usize,
}

/// One demonstration from `seg`'s first `horizon` steps, and whether it
/// violates each type's constraint.
pub fn demonstration(cfg: &DrivingConfig, seg: &Segment, dt: f64) -> (DemoTrajectory, Vec<bool>) {
    let skip = cfg.frame_skip;
    let mut t = DemoTrajectory {
        obs: vec![],
        actions: vec![],
        rewards: vec![],
        terminated: false,
    };
    let mut violates = vec![false; cfg.n_types()];
    let mut prev = seg.follower_accel[0];
    for s in 0..cfg.horizon {
        let (f, g) = (s * skip, (s + 1) * skip);
        let v = seg.follower_speed[f];
        let a = ((seg.follower_speed[g] - v) / dt).clamp(cfg.accel[0], cfg.accel[1]);
        let obs = driving::observation(seg.gap(f), v, seg.leader_speed[f], prev);
        t.obs.extend(obs.iter().map(|&x| x as f32));
        t.actions.push(a as f32);
        let ds = seg.follower_front[g] - seg.follower_front[f];
        t.rewards
            .push(driving::reward(ds, dt, a, prev, cfg.comfort) as f32);
        for (k, &d) in cfg.min_gaps.iter().enumerate() {
            violates[k] |= seg.gap(g) < d;
        }
        prev = a;
    }
    (t, violates)
}

/// The demonstrations of `cfg`, interleaved by type, with each type's quality
/// (its demonstrations' mean return and the share that violate its own
/// constraint somewhere).
pub fn generate(cfg: &DrivingExpert) -> Result<(DemoSet, Vec<ExpertQuality>), ExpertError> {
    let env = &cfg.driving;
    let scenes = driving::scenes_for(env).map_err(|e| ExpertError::Import(e.to_string()))?;
    let dt = env.frame_skip as f64 / scenes.frame_rate;
    let n = env.n_types();
    let mut per_type: Vec<Vec<DemoTrajectory>> = vec![vec![]; n];
    let mut quality = Vec::with_capacity(n);
    for (k, class) in env.classes.iter().enumerate() {
        let (mut ret, mut viol) = (0.0, 0usize);
        for seg in scenes.segments.iter().filter(|s| &s.class == class) {
            if per_type[k].len() == cfg.per_type {
                break;
            }
            let (t, v) = demonstration(env, seg, dt);
            ret += t.total_reward();
            viol += usize::from(v[k]);
            per_type[k].push(t);
        }
        let have = per_type[k].len();
        if have == 0 {
            return Err(ExpertError::Import(format!(
                "{}: no car-following segment of a `{class}` (agent type {k}) of at least {} frames",
                env.data,
                env.frames_needed()
            )));
        }
        quality.push(ExpertQuality {
            agent_type: k,
            mean_return: ret / have as f64,
            violation_rate: viol as f64 / have as f64,
            reach_rate: 0.0,
            nu: 0.0,
            rounds: 0,
            mean_final_x: None,
        });
    }
    let mut set = DemoSet {
        obs_dim: 5,
        act_dim: 1,
        trajectories: vec![],
        labels: Some(vec![]),
        source: format!(
            "highD followers of {} ({})",
            env.data,
            env.recordings.join(", ")
        ),
    };
    let longest = per_type.iter().map(Vec::len).max().unwrap_or(0);
    let mut iters: Vec<_> = per_type.into_iter().map(Vec::into_iter).collect();
    for _ in 0..longest {
        for (k, it) in iters.iter_mut().enumerate() {
            if let Some(t) = it.next() {
                set.trajectories.push(t);
                set.labels.get_or_insert_with(Vec::new).push(k);
            }
        }
    }
    Ok((set, quality))
}
