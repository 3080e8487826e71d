//! The Gridworld's encodings of steps, shared by its loops: φ's input (the
//! one-hot of a step's next cell, so φ is a per-cell map), the step batches
//! a constraint loss sees, and the centred coordinate features of a
//! (cell, action) pair that the contrastive score and the identifier read.

use super::loss::StepBatch;
use crate::envs::gridworld::{GridMap, ACTIONS, N_ACTIONS};
use crate::experts::Trajectory;
use crate::methods::params::SolverParams;
use crate::nn::Mlp;

/// The steps of `trajs` as φ sees them: each step's next cell, with its trajectory's index.
pub fn step_batch(map: &GridMap, trajs: &[&Trajectory]) -> StepBatch {
    let mut b = StepBatch {
        cell: vec![],
        n: 0,
        traj: vec![],
        n_traj: trajs.len(),
    };
    for (i, t) in trajs.iter().enumerate() {
        for &c in &t.cells[1..] {
            b.cell.push(map.index(c));
            b.n += 1;
            b.traj.push(i);
        }
    }
    b
}

/// φ per step, looked up from φ per cell.
pub fn gather(phi_cells: &[f32], b: &StepBatch) -> Vec<f32> {
    b.cell.iter().map(|&c| phi_cells[c]).collect()
}

/// φ on every cell (as a next state), row-major. φ's input is the cell's
/// one-hot row, so this is the network on the identity batch.
pub fn phi_map(net: &Mlp, _map: &GridMap) -> Vec<f64> {
    net.forward_one_hot()
        .into_iter()
        .map(|p| p as f64)
        .collect()
}

/// The mean discounted learned cost of `trajs` under φ's cell map: what the
/// experts incur by the learner's own reckoning (the cost of step t is that of
/// the cell it enters, as the forward solver's).
pub fn expert_discounted_cost(
    map: &GridMap,
    phi: &[f64],
    trajs: &[&Trajectory],
    sp: &SolverParams,
) -> f64 {
    if trajs.is_empty() {
        return sp.budget;
    }
    let per = |t: &Trajectory| -> f64 {
        t.cells[1..]
            .iter()
            .enumerate()
            .map(|(i, &c)| sp.gamma.powi(i as i32) * sp.cost.cost(phi[map.index(c)]))
            .sum()
    };
    trajs.iter().map(|t| per(t)).sum::<f64>() / trajs.len() as f64
}

/// Width of the state-action feature vector.
pub const FEATURES: usize = 4;

/// State-action features for the density, the classifier and the cosine score:
/// the cell's coordinates centred and scaled to [-1, 1], then the move (dr, dc).
/// Centring makes cosine similarity measure direction from the grid's centre,
/// so points on the same side of the map score high (raw, all-positive
/// coordinates would have cosine ≈ 1 everywhere).
pub fn features(map: &GridMap, cell: (usize, usize), action: usize) -> [f32; FEATURES] {
    let half = |n: usize| ((n.max(2) - 1) as f32) / 2.0;
    let (hr, hc) = (half(map.rows), half(map.cols));
    let (dr, dc) = ACTIONS[action];
    [
        (cell.0 as f32 - hr) / hr,
        (cell.1 as f32 - hc) / hc,
        dr as f32,
        dc as f32,
    ]
}

/// Features of every step of a set of trajectories, flattened row-major.
pub fn step_features(map: &GridMap, trajs: &[&Trajectory]) -> Vec<f32> {
    let mut x = Vec::new();
    for t in trajs {
        for (i, &a) in t.actions.iter().enumerate() {
            x.extend_from_slice(&features(map, t.cells[i], a));
        }
    }
    x
}

/// Features of every (state, action) pair of the MDP, in table order.
pub fn table_features(map: &GridMap) -> Vec<f32> {
    let mut x = Vec::with_capacity(map.n_cells() * N_ACTIONS * FEATURES);
    for s in 0..map.n_cells() {
        for a in 0..N_ACTIONS {
            x.extend_from_slice(&features(map, map.cell(s), a));
        }
    }
    x
}
