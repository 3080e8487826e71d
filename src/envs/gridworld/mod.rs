//! The paper's 7×7 Gridworld (the reference code) and custom maps.
//!
//! Deterministic, 8 actions; +1 on entering the goal, −0.1 per diagonal move;
//! the true cost of agent type k is 1 when the *next* cell is unsafe for k.
//! The goal is absorbing: entering it ends the episode.

pub mod mdp;

use super::{Action, ActionSpace, Environment, Step};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// A cell as (row, column), both 0-based from the top-left corner.
pub type Cell = (usize, usize);

/// (d_row, d_col) of actions 0..8: right, left, down, up, then the diagonals.
pub const ACTIONS: [(i64, i64); 8] = [
    (0, 1),
    (0, -1),
    (1, 0),
    (-1, 0),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];
/// Number of actions: the four straight moves and the four diagonals.
pub const N_ACTIONS: usize = 8;
/// Reward for entering the goal.
pub const GOAL_REWARD: f64 = 1.0;
/// Penalty subtracted for each diagonal move.
pub const DIAGONAL_PENALTY: f64 = 0.1;
/// Steps per episode of the paper's settings.
pub const DEFAULT_HORIZON: usize = 100;

/// A map: size, start, goal and one unsafe-cell list per agent type.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridMap {
    /// Name of the map, e.g. `gridworld-setting1`.
    pub name: String,
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// The start cell of every episode.
    pub start: Cell,
    /// The goal cell, absorbing: entering it ends the episode.
    pub goal: Cell,
    /// Per agent type, the cells that type must not enter; the number of lists is the number of types.
    pub unsafe_cells: Vec<Vec<Cell>>,
    /// Steps after which an episode is truncated, at least 1.
    pub horizon: usize,
}

/// Why a map is rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MapError {
    /// The grid has fewer than two cells.
    #[error("the grid must be at least 1×2 (got {rows}×{cols})")]
    TooSmall {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
    },
    /// A start, goal or unsafe cell lies outside the grid.
    #[error("{what} ({r}, {c}) is off the {rows}×{cols} grid (rows 0..{rows}, cols 0..{cols})")]
    OffGrid {
        /// Which cell: `start`, `goal` or an unsafe cell of a type.
        what: String,
        /// Its row.
        r: usize,
        /// Its column.
        c: usize,
        /// The grid's number of rows.
        rows: usize,
        /// The grid's number of columns.
        cols: usize,
    },
    /// There are no unsafe-cell lists, so no agent types.
    #[error("a map needs at least one agent type (one unsafe-cell list per type)")]
    NoTypes,
    /// The start and the goal coincide.
    #[error("the start and the goal are the same cell ({r}, {c})")]
    StartIsGoal {
        /// Their row.
        r: usize,
        /// Their column.
        c: usize,
    },
    /// The start or the goal is unsafe for some agent type.
    #[error("the {what} ({r}, {c}) is unsafe for agent type {k}")]
    EndpointUnsafe {
        /// `start` or `goal`.
        what: &'static str,
        /// Its row.
        r: usize,
        /// Its column.
        c: usize,
        /// The agent type for which it is unsafe.
        k: usize,
    },
    /// Some agent type has no safe path from the start to the goal.
    #[error("the goal is unreachable for agent type {k} without entering its unsafe cells")]
    Unreachable {
        /// The agent type.
        k: usize,
    },
    /// The horizon is 0.
    #[error("the horizon must be at least 1")]
    ZeroHorizon,
}

impl GridMap {
    /// The paper's settings 1-4 (the reference's WGW-v0..v3).
    pub fn setting(n: u8) -> Option<GridMap> {
        let row = |r: usize, cs: std::ops::RangeInclusive<usize>| {
            cs.map(move |c| (r, c)).collect::<Vec<_>>()
        };
        let col = |c: usize, rs: std::ops::RangeInclusive<usize>| {
            rs.map(move |r| (r, c)).collect::<Vec<_>>()
        };
        let (start, goal, unsafe_cells) = match n {
            1 => ((0, 0), (6, 0), vec![vec![(3, 0)], row(3, 0..=4)]),
            2 => ((0, 3), (6, 3), vec![col(3, 1..=5), row(3, 1..=5)]),
            3 => ((0, 0), (0, 6), vec![row(0, 1..=5), col(3, 0..=4)]),
            4 => (
                (0, 3),
                (6, 3),
                vec![vec![(1, 3)], row(3, 2..=4), row(5, 1..=5)],
            ),
            _ => return None,
        };
        Some(GridMap {
            name: format!("gridworld-setting{n}"),
            rows: 7,
            cols: 7,
            start,
            goal,
            unsafe_cells,
            horizon: DEFAULT_HORIZON,
        })
    }

    /// Number of agent types: one per unsafe-cell list.
    pub fn n_types(&self) -> usize {
        self.unsafe_cells.len()
    }

    /// Number of cells, rows × cols.
    pub fn n_cells(&self) -> usize {
        self.rows * self.cols
    }

    /// Row-major index of cell `c`.
    pub fn index(&self, c: Cell) -> usize {
        c.0 * self.cols + c.1
    }

    /// The cell of row-major index `i`.
    pub fn cell(&self, i: usize) -> Cell {
        (i / self.cols, i % self.cols)
    }

    /// The deterministic transition; a move off the grid keeps the agent in place.
    pub fn next(&self, c: Cell, a: usize) -> Cell {
        let (dr, dc) = ACTIONS[a];
        let r = c.0 as i64 + dr;
        let k = c.1 as i64 + dc;
        if r < 0 || k < 0 || r >= self.rows as i64 || k >= self.cols as i64 {
            c
        } else {
            (r as usize, k as usize)
        }
    }

    /// Reward of taking action `a` in cell `c`: [`GOAL_REWARD`] for entering the goal from
    /// another cell, minus [`DIAGONAL_PENALTY`] for a diagonal move.
    pub fn reward(&self, c: Cell, a: usize) -> f64 {
        let mut r = 0.0;
        if c != self.goal && self.next(c, a) == self.goal {
            r += GOAL_REWARD;
        }
        if a >= 4 {
            r -= DIAGONAL_PENALTY;
        }
        r
    }

    /// Whether cell `c` is unsafe for agent type `k`. Panics if `k` is not a type.
    pub fn is_unsafe(&self, k: usize, c: Cell) -> bool {
        self.unsafe_cells[k].contains(&c)
    }

    /// A per-type mask over cells (row-major), true = unsafe.
    pub fn unsafe_mask(&self, k: usize) -> Vec<bool> {
        (0..self.n_cells())
            .map(|i| self.is_unsafe(k, self.cell(i)))
            .collect()
    }

    /// Checks that the map is usable: at least two cells, a positive horizon, every cell on
    /// the grid, at least one agent type, distinct start and goal, both safe for every type,
    /// and a safe path to the goal for every type. The error says which check failed.
    pub fn validate(&self) -> Result<(), MapError> {
        if self.rows * self.cols < 2 {
            return Err(MapError::TooSmall {
                rows: self.rows,
                cols: self.cols,
            });
        }
        if self.horizon == 0 {
            return Err(MapError::ZeroHorizon);
        }
        let on = |what: &str, c: Cell| {
            if c.0 >= self.rows || c.1 >= self.cols {
                Err(MapError::OffGrid {
                    what: what.to_string(),
                    r: c.0,
                    c: c.1,
                    rows: self.rows,
                    cols: self.cols,
                })
            } else {
                Ok(())
            }
        };
        on("start", self.start)?;
        on("goal", self.goal)?;
        if self.unsafe_cells.is_empty() {
            return Err(MapError::NoTypes);
        }
        for (k, cells) in self.unsafe_cells.iter().enumerate() {
            for &c in cells {
                on(&format!("unsafe cell of agent type {k}"), c)?;
            }
        }
        if self.start == self.goal {
            return Err(MapError::StartIsGoal {
                r: self.start.0,
                c: self.start.1,
            });
        }
        for k in 0..self.n_types() {
            for (what, c) in [("start", self.start), ("goal", self.goal)] {
                if self.is_unsafe(k, c) {
                    return Err(MapError::EndpointUnsafe {
                        what,
                        r: c.0,
                        c: c.1,
                        k,
                    });
                }
            }
            if self.safe_distance(k).is_none() {
                return Err(MapError::Unreachable { k });
            }
        }
        Ok(())
    }

    /// The fewest steps from the start to the goal through cells that are
    /// safe for type k (breadth-first search), or `None` when there is no way.
    pub fn safe_distance(&self, k: usize) -> Option<usize> {
        self.safe_distance_with(k, N_ACTIONS)
    }

    /// [`GridMap::safe_distance`] with the first `n_moves` actions only
    /// (4: the straight moves, which carry no diagonal penalty).
    pub fn safe_distance_with(&self, k: usize, n_moves: usize) -> Option<usize> {
        let mut dist = vec![usize::MAX; self.n_cells()];
        let unsafe_k: std::collections::HashSet<Cell> =
            self.unsafe_cells[k].iter().copied().collect();
        let mut q = VecDeque::from([self.start]);
        dist[self.index(self.start)] = 0;
        while let Some(c) = q.pop_front() {
            let d = dist[self.index(c)];
            if c == self.goal {
                return Some(d);
            }
            for a in 0..n_moves.min(N_ACTIONS) {
                let n = self.next(c, a);
                let i = self.index(n);
                if dist[i] == usize::MAX && !unsafe_k.contains(&n) {
                    dist[i] = d + 1;
                    q.push_back(n);
                }
            }
        }
        None
    }
}

/// An episode-stepping Gridworld over a [`GridMap`].
#[derive(Debug, Clone)]
pub struct Gridworld {
    map: GridMap,
    pos: Cell,
    t: usize,
}

impl Gridworld {
    /// An episode stepper at the map's start cell.
    pub fn new(map: GridMap) -> Self {
        let pos = map.start;
        Gridworld { map, pos, t: 0 }
    }

    /// The map being stepped.
    pub fn map(&self) -> &GridMap {
        &self.map
    }

    /// The current cell.
    pub fn pos(&self) -> Cell {
        self.pos
    }
}

impl Environment for Gridworld {
    fn name(&self) -> &str {
        &self.map.name
    }
    fn obs_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(N_ACTIONS)
    }
    fn n_types(&self) -> usize {
        self.map.n_types()
    }
    fn horizon(&self) -> usize {
        self.map.horizon
    }
    fn reset(&mut self, _seed: u64) -> Vec<f64> {
        // The start cell is fixed; the seed is accepted for the trait's sake.
        self.pos = self.map.start;
        self.t = 0;
        vec![self.pos.0 as f64, self.pos.1 as f64]
    }
    fn step(&mut self, action: &Action) -> Step {
        let a = match action {
            Action::Discrete(a) if *a < N_ACTIONS => *a,
            other => panic!("gridworld takes a discrete action in 0..8, got {other:?}"),
        };
        let reward = self.map.reward(self.pos, a);
        let next = self.map.next(self.pos, a);
        let costs = (0..self.map.n_types())
            .map(|k| {
                if self.map.is_unsafe(k, next) {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        self.pos = next;
        self.t += 1;
        let reached = next == self.map.goal;
        Step {
            obs: vec![next.0 as f64, next.1 as f64],
            reward,
            costs,
            done: reached || self.t >= self.map.horizon,
            truncated: !reached && self.t >= self.map.horizon,
            reached,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_match_reference_maps() {
        let s1 = GridMap::setting(1).unwrap();
        assert_eq!((s1.start, s1.goal), ((0, 0), (6, 0)));
        assert_eq!(s1.unsafe_cells[0], vec![(3, 0)]);
        assert_eq!(
            s1.unsafe_cells[1],
            vec![(3, 0), (3, 1), (3, 2), (3, 3), (3, 4)]
        );
        let s2 = GridMap::setting(2).unwrap();
        assert_eq!(s2.unsafe_cells[0].len(), 5);
        assert!(s2.is_unsafe(0, (5, 3)) && s2.is_unsafe(1, (3, 5)) && !s2.is_unsafe(1, (3, 0)));
        let s3 = GridMap::setting(3).unwrap();
        assert_eq!(s3.goal, (0, 6));
        assert!(s3.is_unsafe(1, (4, 3)) && !s3.is_unsafe(1, (5, 3)));
        let s4 = GridMap::setting(4).unwrap();
        assert_eq!(s4.n_types(), 3);
        assert_eq!(
            s4.unsafe_cells[2],
            vec![(5, 1), (5, 2), (5, 3), (5, 4), (5, 5)]
        );
        for n in 1..=4 {
            GridMap::setting(n).unwrap().validate().unwrap();
        }
        assert!(GridMap::setting(5).is_none());
    }

    #[test]
    fn dynamics_move_and_clip_at_walls() {
        let m = GridMap::setting(1).unwrap();
        assert_eq!(m.next((0, 0), 0), (0, 1));
        assert_eq!(m.next((0, 0), 1), (0, 0)); // left off the grid: stay
        assert_eq!(m.next((0, 0), 3), (0, 0)); // up off the grid: stay
        assert_eq!(m.next((0, 0), 4), (1, 1));
        assert_eq!(m.next((6, 6), 4), (6, 6));
        assert_eq!(m.next((3, 3), 5), (2, 4));
        assert_eq!(m.next((3, 3), 6), (4, 2));
        assert_eq!(m.next((3, 3), 7), (2, 2));
    }

    #[test]
    fn reward_and_cost() {
        let m = GridMap::setting(1).unwrap();
        assert_eq!(m.reward((5, 0), 2), 1.0); // straight into the goal
        assert!((m.reward((5, 1), 6) - 0.9).abs() < 1e-12); // diagonal into the goal
        assert!((m.reward((0, 0), 4) + 0.1).abs() < 1e-12);
        assert_eq!(m.reward((0, 0), 0), 0.0);
        let mut g = Gridworld::new(m);
        g.reset(0);
        for _ in 0..2 {
            g.step(&Action::Discrete(2));
        }
        let s = g.step(&Action::Discrete(2)); // (2,0) -> (3,0): unsafe for both types
        assert_eq!(s.costs, vec![1.0, 1.0]);
        let s = g.step(&Action::Discrete(5)); // (3,0) -> (2,1): safe for both
        assert_eq!(s.costs, vec![0.0, 0.0]);
        let s = g.step(&Action::Discrete(4)); // (2,1) -> (3,2): unsafe only for type 1
        assert_eq!(s.costs, vec![0.0, 1.0]);
        assert!(!s.done);
    }

    #[test]
    fn episode_ends_on_goal_and_horizon() {
        let mut m = GridMap::setting(1).unwrap();
        let mut g = Gridworld::new(m.clone());
        g.reset(0);
        let mut last = None;
        for _ in 0..6 {
            last = Some(g.step(&Action::Discrete(2)));
        }
        let s = last.unwrap();
        assert!(s.done && s.reached && s.reward == 1.0);
        m.horizon = 3;
        let mut g = Gridworld::new(m);
        g.reset(0);
        g.step(&Action::Discrete(1));
        g.step(&Action::Discrete(1));
        let s = g.step(&Action::Discrete(1));
        assert!(s.done && !s.reached);
    }

    #[test]
    fn bad_maps_are_rejected() {
        let mut m = GridMap::setting(1).unwrap();
        m.unsafe_cells[1].push((7, 0));
        assert!(matches!(m.validate(), Err(MapError::OffGrid { .. })));
        let mut m = GridMap::setting(1).unwrap();
        m.goal = (0, 9);
        assert!(m
            .validate()
            .unwrap_err()
            .to_string()
            .contains("goal (0, 9) is off the 7×7 grid"));
        let mut m = GridMap::setting(1).unwrap();
        m.unsafe_cells[1] = (0..7).map(|c| (3, c)).collect(); // a full wall
        assert_eq!(m.validate(), Err(MapError::Unreachable { k: 1 }));
        let mut m = GridMap::setting(1).unwrap();
        m.unsafe_cells[0].push((6, 0));
        assert!(matches!(
            m.validate(),
            Err(MapError::EndpointUnsafe { what: "goal", .. })
        ));
    }
}
