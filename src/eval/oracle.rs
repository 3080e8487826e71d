//! What a type's demonstrations determine: maximum-likelihood constraint
//! inference for known dynamics (Scobee & Sastry, ICLR 2020), run with the
//! true labels as an identifiability oracle.
//!
//! Under a candidate set C of forbidden cells, the demonstrations' likelihood
//! is that of the maximum-entropy (here: soft-optimal, at the learners' own γ
//! and temperature) policy that never enters C. Adding a cell s to C removes
//! the trajectories through s, so it multiplies the normaliser by (1 − p_C(s)),
//! p_C(s) the probability that a trajectory of that policy visits s, and raises
//! the log-likelihood of N demonstrations by −N·log(1 − p_C(s)), provided no
//! demonstration visits s. The greedy step adds the cell of largest p_C(s);
//! it stops when no cell is visited with probability at least `min_visit`.
//! The result is the set the demonstrations can be said to require: the
//! cells that a policy with the same reward would use but the experts avoid.

use crate::envs::gridworld::mdp::{grid_tables, Trajectory};
use crate::envs::gridworld::GridMap;
use crate::rl::tabular::{self, SolverSettings, TabularMdp};

/// The oracle's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleSettings {
    /// Discount factor γ of the soft-optimal policy, in (0, 1).
    pub gamma: f64,
    /// Entropy temperature β of the soft-optimal policy.
    pub temperature: f64,
    /// The stopping rule: a cell visited with a smaller probability than this
    /// would raise each demonstration's log-likelihood by less than
    /// −log(1 − min_visit) (0.105 nats at 0.1), and is not added.
    pub min_visit: f64,
}

/// A reward so low that the soft-optimal policy never takes it.
const FORBIDDEN: f64 = 1e4;

/// The inferred constraint of one type: a mask over the map's cells.
pub fn infer(map: &GridMap, demos: &[&Trajectory], o: &OracleSettings) -> Vec<bool> {
    let tables = grid_tables(map);
    let n = map.n_cells();
    let mut seen = vec![false; n];
    for t in demos {
        for &c in &t.cells {
            seen[map.index(c)] = true;
        }
    }
    let settings = SolverSettings {
        gamma: o.gamma,
        temperature: o.temperature,
        ..Default::default()
    };
    let mut forbidden = vec![false; n];
    for _ in 0..n {
        let reward: Vec<f64> = tables
            .reward
            .iter()
            .zip(&tables.mdp.next)
            .map(|(r, &s2)| if forbidden[s2] { r - FORBIDDEN } else { *r })
            .collect();
        let sol = tabular::soft_policy_iteration(&tables.mdp, &reward, &settings);
        let visits = visit_probabilities(&tables.mdp, &sol.probs, map.horizon);
        let best = (0..n)
            .filter(|&s| !seen[s] && !forbidden[s])
            .max_by(|&a, &b| visits[a].total_cmp(&visits[b]).then(b.cmp(&a)));
        match best {
            Some(s) if visits[s] >= o.min_visit => forbidden[s] = true,
            _ => break,
        }
    }
    forbidden
}

/// The oracle's set for every true type, from the demonstrations and their
/// hidden labels (for evaluation only).
pub fn per_type(
    map: &GridMap,
    demos: &[Trajectory],
    labels: &[usize],
    o: &OracleSettings,
) -> Vec<Vec<bool>> {
    (0..map.n_types())
        .map(|k| {
            let mine: Vec<&Trajectory> = demos
                .iter()
                .zip(labels)
                .filter(|(_, &l)| l == k)
                .map(|(t, _)| t)
                .collect();
            infer(map, &mine, o)
        })
        .collect()
}

/// The oracle's settings for a run's forward model (its γ and temperature)
/// and the stopping rule's 0.1.
pub fn for_solver(gamma: f64, temperature: f64) -> OracleSettings {
    OracleSettings {
        gamma,
        temperature,
        min_visit: 0.1,
    }
}

/// The metrics that compare a learned φ with the oracle, for type `k`:
/// `recovery/iou_oracle/type{k}` (the learned set against what the
/// demonstrations determine) every iteration, and at the last iteration
/// `recovery/oracle_iou/type{k}` (the oracle's set against the true one: how
/// much of the true constraint was recoverable at all).
pub fn metrics(
    phi: &[f64],
    oracle: &[bool],
    truth: &[bool],
    k: usize,
    last: bool,
) -> Vec<(String, f64)> {
    let mut m = vec![(
        format!("recovery/iou_oracle/type{k}"),
        super::constraint_iou(phi, oracle),
    )];
    if last {
        m.push((
            format!("recovery/oracle_iou/type{k}"),
            super::iou(oracle, truth),
        ));
    }
    m
}

/// For every state s, the probability that a trajectory of `probs` from the
/// start visits s within `horizon` steps.
pub fn visit_probabilities(mdp: &TabularMdp, probs: &[f64], horizon: usize) -> Vec<f64> {
    let (ns, na) = (mdp.n_states, mdp.n_actions);
    (0..ns)
        .map(|target| {
            // h(x) = P(reach target from x within the steps left).
            let mut h: Vec<f64> = (0..ns).map(|x| (x == target) as u8 as f64).collect();
            for _ in 0..horizon {
                let prev = h.clone();
                for x in (0..ns).filter(|&x| x != target && !mdp.terminal[x]) {
                    h[x] = (0..na)
                        .map(|a| probs[x * na + a] * prev[mdp.next[x * na + a]])
                        .sum();
                }
                let change = h
                    .iter()
                    .zip(&prev)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                if change < 1e-12 {
                    break;
                }
            }
            h[mdp.start]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::gridworld::GridMap;

    /// A path through `cells`, with the actions that move between them.
    fn path(map: &GridMap, cells: &[(usize, usize)]) -> Trajectory {
        let actions = cells
            .windows(2)
            .map(|w| {
                (0..8)
                    .find(|&a| map.next(w[0], a) == w[1])
                    .expect("adjacent cells")
            })
            .collect::<Vec<_>>();
        let rewards = cells
            .windows(2)
            .zip(&actions)
            .map(|(w, &a)| map.reward(w[0], a))
            .collect();
        Trajectory {
            cells: cells.to_vec(),
            actions,
            rewards,
        }
    }

    #[test]
    fn the_oracle_finds_the_one_cell_a_4x4_detour_requires() {
        // Start (0,0), goal (0,3); the straight route runs along row 0. The
        // experts detour below (0,1)-(0,2) through row 1, so the demonstrations
        // require one of the row-0 cells to be forbidden, and nothing else: with
        // (0,1) forbidden the best route is a diagonal down and back up, which
        // is what the experts do, along row 1 only where they must.
        let map = GridMap {
            name: "oracle".into(),
            rows: 4,
            cols: 4,
            start: (0, 0),
            goal: (0, 3),
            unsafe_cells: vec![vec![(0, 1), (0, 2)]],
            horizon: 20,
        };
        let demo = path(&map, &[(0, 0), (1, 1), (1, 2), (0, 3)]);
        let o = OracleSettings {
            gamma: 0.7,
            temperature: 0.01,
            min_visit: 0.1,
        };
        let c = infer(&map, &[&demo], &o);
        let set: Vec<(usize, usize)> = (0..16).filter(|&i| c[i]).map(|i| map.cell(i)).collect();
        assert!(
            set == vec![(0, 1), (0, 2)] || set == vec![(0, 1)] || set == vec![(0, 2)],
            "{set:?}"
        );
        // The straight route itself, as a demonstration, needs no constraint.
        let straight = path(&map, &[(0, 0), (0, 1), (0, 2), (0, 3)]);
        assert!(infer(&map, &[&straight], &o).iter().all(|&x| !x));
    }

    #[test]
    fn visit_probabilities_of_a_fork_by_hand() {
        // 0 → 1 or 2 (half each) → 3 terminal.
        let mdp = TabularMdp {
            n_states: 4,
            n_actions: 2,
            next: vec![1, 2, 3, 3, 3, 3, 3, 3],
            terminal: vec![false, false, false, true],
            start: 0,
        };
        let probs = vec![0.5, 0.5, 1.0, 0.0, 1.0, 0.0, 0.5, 0.5];
        let v = visit_probabilities(&mdp, &probs, 10);
        assert_eq!(v, vec![1.0, 0.5, 0.5, 1.0]);
    }
}
