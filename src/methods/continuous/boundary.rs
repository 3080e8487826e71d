//! Where each type's learned constraint lies along the constraint axis (the
//! root x on MuJoCo, the gap on driving): the boundary metrics and the
//! positions and boundary artifacts.

use super::Standardiser;
use crate::envs::EnvConfig;
use crate::nn::NativeMlp;
use serde::Serialize;

/// The stored positions of the final evaluation (Figure 3).
#[derive(Debug, Serialize)]
pub struct PositionsArtifact {
    /// Per true type: the root x of every state its evaluation episodes visited.
    pub positions: Vec<Vec<f32>>,
    /// The code that acted for each true type.
    pub agent_for_type: Vec<usize>,
    pub threshold: f64,
}

/// φ along the root x (the other inputs from the type's identified experts).
#[derive(Debug, Serialize)]
pub struct BoundaryArtifact {
    pub xs: Vec<f64>,
    /// Per true type: mean φ of its code at each x.
    pub phi: Vec<Vec<f64>>,
    /// Per true type: the x where φ falls through 0.5 towards the type's
    /// infeasible side, nearest the true boundary.
    pub crossing: Vec<Option<f64>>,
    /// The true boundary per type (type 0: −threshold, type 1: +threshold).
    pub truth: Vec<f64>,
}

/// The x in `xs` where `phi` falls through 0.5 towards the infeasible side
/// (linear interpolation), nearest to `truth`. Type 1's constraint (x ≤ t,
/// `infeasible_above`) has φ falling as x rises; type 0's (x ≥ −t) rising.
/// A crossing of the other sign is where φ leaves the experts' region on the
/// feasible side: it says nothing of the boundary, and taken by distance alone
/// it can sit nearer the truth than the real boundary does (a φ feasible from
/// 0.08 to 0.99 for a truth at 0.5 read as 0.08).
pub fn crossing_nearest(
    xs: &[f64],
    phi: &[f64],
    truth: f64,
    infeasible_above: bool,
) -> Option<f64> {
    let mut best: Option<f64> = None;
    for i in 1..xs.len().min(phi.len()) {
        let (a, b) = (phi[i - 1] - 0.5, phi[i] - 0.5);
        let falls = a >= 0.0 && b < 0.0;
        let rises = a < 0.0 && b >= 0.0;
        if (infeasible_above && falls) || (!infeasible_above && rises) {
            let x = xs[i - 1] + (xs[i] - xs[i - 1]) * a / (a - b);
            if best.is_none_or(|c| (x - truth).abs() < (c - truth).abs()) {
                best = Some(x);
            }
        }
    }
    best
}

/// Rows of `x` (width `d`) with their first entry (the root x) replaced by
/// each value of `xs` in turn; φ averaged over the rows at each x.
pub fn phi_along_x(
    phi: &NativeMlp,
    norm: &Standardiser,
    rows: &[f32],
    d: usize,
    xs: &[f64],
) -> Vec<f64> {
    let n = rows.len() / d.max(1);
    xs.iter()
        .map(|&xv| {
            let mut b = rows.to_vec();
            for r in b.chunks_mut(d) {
                r[0] = xv as f32;
            }
            norm.apply(&mut b);
            let out = phi.forward(&b, n);
            out.iter().map(|&p| p as f64).sum::<f64>() / n.max(1) as f64
        })
        .collect()
}

/// At most `cap` rows of `rows` (width `d`), evenly spaced.
pub fn spread_rows(rows: &[f32], d: usize, cap: usize) -> Vec<f32> {
    let n = rows.len() / d.max(1);
    if n <= cap {
        return rows.to_vec();
    }
    (0..cap)
        .flat_map(|i| {
            let r = i * n / cap;
            rows[r * d..(r + 1) * d].iter().copied()
        })
        .collect()
}

/// The observation's first dim, along which each type's true constraint is
/// one boundary: MuJoCo's root x (type 0 feasible above −t, type 1 below t)
/// or the driving gap (type k feasible above its minimum gap).
pub struct ConstraintAxis {
    /// Each type's true boundary.
    pub truth: Vec<f64>,
    /// Whether each type's infeasible side lies above its boundary.
    pub infeasible_above: Vec<bool>,
    /// The span the boundary search covers at least.
    pub range: (f64, f64),
    /// The positions artifact's threshold: MuJoCo's t, the driving's largest gap.
    pub threshold: f64,
    /// Where real contact forces start in the observation (Ant).
    pub contact_start: Option<usize>,
}

impl ConstraintAxis {
    /// The axis of a continuous environment; `None` for the Gridworld.
    pub fn of(env: &EnvConfig) -> Result<Option<ConstraintAxis>, crate::envs::mujoco::MujocoError> {
        Ok(match env {
            EnvConfig::Gridworld(_) => None,
            EnvConfig::Mujoco(m) => {
                let task = m.task()?;
                let t = task.threshold();
                Some(ConstraintAxis {
                    truth: vec![-t, t],
                    infeasible_above: vec![false, true],
                    range: (-2.0 * t, 2.0 * t),
                    threshold: t,
                    contact_start: task.contact_start().filter(|_| m.contact_forces),
                })
            }
            EnvConfig::Driving(d) => {
                let top = d.min_gaps.iter().copied().fold(0.0, f64::max);
                Some(ConstraintAxis {
                    truth: d.min_gaps.clone(),
                    infeasible_above: vec![false; d.min_gaps.len()],
                    range: (0.0, 2.0 * top),
                    threshold: top,
                    contact_start: None,
                })
            }
        })
    }
}

/// φ of each type's code along the root x, from that code's expert rows.
#[allow(clippy::too_many_arguments)]
pub fn boundary(
    phis: &[NativeMlp],
    norm: &Standardiser,
    expert_raw: &[f32],
    tcodes: &[usize],
    expert_traj: &[usize],
    agent_for_type: &[usize],
    d: usize,
    axis: &ConstraintAxis,
) -> BoundaryArtifact {
    let xs_expert = expert_raw.chunks(d).map(|r| r[0] as f64);
    let (lo, hi) = xs_expert.fold(axis.range, |(a, b), x| (a.min(x), b.max(x)));
    let xs: Vec<f64> = (0..=100)
        .map(|i| lo + (hi - lo) * i as f64 / 100.0)
        .collect();
    let mut phi = Vec::new();
    let mut crossing = Vec::new();
    let mut truth = Vec::new();
    for (k, &c) in agent_for_type.iter().enumerate() {
        let mine: Vec<f32> = expert_traj
            .iter()
            .enumerate()
            .filter(|(_, &i)| tcodes.get(i) == Some(&c))
            .flat_map(|(t, _)| expert_raw[t * d..(t + 1) * d].iter().copied())
            .collect();
        let rows = spread_rows(if mine.is_empty() { expert_raw } else { &mine }, d, 200);
        let curve = phi_along_x(&phis[c.min(phis.len() - 1)], norm, &rows, d, &xs);
        let t = axis.truth[k];
        crossing.push(crossing_nearest(&xs, &curve, t, axis.infeasible_above[k]));
        truth.push(t);
        phi.push(curve);
    }
    BoundaryArtifact {
        xs,
        phi,
        crossing,
        truth,
    }
}
