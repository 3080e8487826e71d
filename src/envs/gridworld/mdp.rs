//! The Gridworld as a tabular MDP: its transition, reward and per-type cost
//! tables (the goal absorbing), a trajectory through its cells, and a
//! tabular policy's rollout from the start.

use super::{Cell, GridMap, N_ACTIONS};
use crate::envs::tabular::{sample_action, TabularMdp};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

/// One trajectory: states s_0..s_T (the goal last when reached), actions a_0..a_{T-1}, rewards r_0..r_{T-1}.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Visited cells s_0..s_T, one more than the actions.
    pub cells: Vec<Cell>,
    /// Action indices a_0..a_{T-1} (see [`N_ACTIONS`]).
    pub actions: Vec<usize>,
    /// Rewards r_0..r_{T-1}, one per action.
    pub rewards: Vec<f64>,
}

impl Trajectory {
    /// Number of steps (actions) taken.
    pub fn len(&self) -> usize {
        self.actions.len()
    }
    /// Whether no step was taken.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
    /// Undiscounted sum of the rewards.
    pub fn total_reward(&self) -> f64 {
        self.rewards.iter().sum()
    }
}

/// The Gridworld as a tabular MDP (the goal absorbing) with reward and per-type cost tables.
pub struct GridTables {
    /// The transition structure, with the goal absorbing.
    pub mdp: TabularMdp,
    /// Reward of each (state, action), indexed `s * N_ACTIONS + a`.
    pub reward: Vec<f64>,
    /// Per type, the cost of each (state, action): 1 where the next cell is unsafe for that type, else 0.
    pub costs: Vec<Vec<f64>>,
}

/// Builds the tabular MDP, reward and per-type cost tables of `map`.
pub fn grid_tables(map: &GridMap) -> GridTables {
    let n = map.n_cells();
    let mut next = Vec::with_capacity(n * N_ACTIONS);
    let mut reward = Vec::with_capacity(n * N_ACTIONS);
    let mut costs = vec![Vec::with_capacity(n * N_ACTIONS); map.n_types()];
    for s in 0..n {
        let c = map.cell(s);
        for a in 0..N_ACTIONS {
            let nc = map.next(c, a);
            next.push(map.index(nc));
            reward.push(map.reward(c, a));
            for (k, ck) in costs.iter_mut().enumerate() {
                ck.push(if map.is_unsafe(k, nc) { 1.0 } else { 0.0 });
            }
        }
    }
    let terminal = (0..n).map(|s| map.cell(s) == map.goal).collect();
    GridTables {
        mdp: TabularMdp {
            n_states: n,
            n_actions: N_ACTIONS,
            next,
            terminal,
            start: map.index(map.start),
        },
        reward,
        costs,
    }
}

/// Rolls `probs` out from the start until the goal or the horizon.
pub fn rollout(map: &GridMap, probs: &[f64], rng: &mut Rng) -> Trajectory {
    let mut c = map.start;
    let mut t = Trajectory {
        cells: vec![c],
        actions: vec![],
        rewards: vec![],
    };
    for _ in 0..map.horizon {
        let a = sample_action(probs, N_ACTIONS, map.index(c), rng);
        t.rewards.push(map.reward(c, a));
        c = map.next(c, a);
        t.actions.push(a);
        t.cells.push(c);
        if c == map.goal {
            break;
        }
    }
    t
}
