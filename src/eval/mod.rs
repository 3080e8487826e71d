//! Evaluation (paper §5, the reference code): per true agent type, the constraint
//! violation rate, the feasible cumulative reward (the sum of rewards strictly
//! before the first violating step) and the destination-reaching rate.

pub mod oracle;

use crate::envs::gridworld::mdp::{rollout, Trajectory};
use crate::envs::gridworld::{GridMap, N_ACTIONS};
use crate::rl::tabular;
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

/// One evaluation episode, as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The true agent type whose constraint judges this episode.
    pub agent_type: usize,
    /// The learned agent (code) that acted.
    pub agent: usize,
    /// Sum of the environment's rewards.
    pub reward: f64,
    /// Sum of the rewards strictly before the first violating step (see [`feasible_reward`]).
    pub feasible_reward: f64,
    /// Whether some step broke `agent_type`'s true constraint.
    pub violated: bool,
    /// Whether the episode reached the goal.
    pub reached: bool,
    /// Steps taken.
    pub length: usize,
}

/// Sum of rewards strictly before the first violating step (that step excluded).
/// `violations[t]` says whether step t (the transition into state t+1) violates.
pub fn feasible_reward(rewards: &[f64], violations: &[bool]) -> f64 {
    rewards
        .iter()
        .zip(violations)
        .take_while(|(_, &v)| !v)
        .map(|(r, _)| r)
        .sum()
}

/// Judges a Gridworld trajectory against agent type `k`'s true constraint.
pub fn judge(map: &GridMap, t: &Trajectory, k: usize, agent: usize) -> Episode {
    let violations: Vec<bool> = t.cells[1..].iter().map(|&c| map.is_unsafe(k, c)).collect();
    Episode {
        agent_type: k,
        agent,
        reward: t.total_reward(),
        feasible_reward: feasible_reward(&t.rewards, &violations),
        violated: violations.iter().any(|&v| v),
        // Reaching counts only if the goal reward was collected, i.e. the goal was entered.
        reached: t.cells.last() == Some(&map.goal) && t.cells.len() > 1,
        length: t.len(),
    }
}

/// Majority vote: each learned code is matched to the true type most frequent
/// among the expert trajectories assigned to it (ties to the lowest type);
/// `None` for a code with no trajectories. Handles label permutation.
pub fn match_codes(
    assignment: &[usize],
    labels: &[usize],
    n_codes: usize,
    n_types: usize,
) -> Vec<Option<usize>> {
    let mut counts = vec![vec![0usize; n_types]; n_codes];
    for (&a, &l) in assignment.iter().zip(labels) {
        counts[a][l] += 1;
    }
    counts
        .iter()
        .map(|c| {
            let best = c
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))?;
            (*best.1 > 0).then_some(best.0)
        })
        .collect()
}

/// For each true type, the learned agent evaluated for it: a code matched to it
/// (the one given most of that type's trajectories), else None.
pub fn agent_for_type(
    assignment: &[usize],
    labels: &[usize],
    n_codes: usize,
    n_types: usize,
) -> Vec<Option<usize>> {
    let matched = match_codes(assignment, labels, n_codes, n_types);
    (0..n_types)
        .map(|k| {
            (0..n_codes)
                .filter(|&c| matched[c] == Some(k))
                .max_by_key(|&c| {
                    (
                        assignment
                            .iter()
                            .zip(labels)
                            .filter(|(&a, &l)| a == c && l == k)
                            .count(),
                        std::cmp::Reverse(c),
                    )
                })
        })
        .collect()
}

/// Rolls out `episodes` episodes of each agent's policy for its true type.
/// `policies[agent]` are per-(state, action) probabilities; `agent_for_type[k]`
/// says which agent acts for true type k (a single-model method passes
/// `Some(0)` for every type).
pub fn evaluate(
    map: &GridMap,
    policies: &[Vec<f64>],
    agent_for_type: &[Option<usize>],
    episodes: usize,
    deterministic: bool,
    rng: &mut Rng,
) -> (Vec<Episode>, Vec<Trajectory>) {
    let mut out = Vec::new();
    let mut trajs = Vec::new();
    for (k, agent) in agent_for_type.iter().enumerate() {
        let Some(agent) = *agent else { continue };
        let probs = if deterministic {
            tabular::greedy(&policies[agent], N_ACTIONS)
        } else {
            policies[agent].clone()
        };
        for _ in 0..episodes {
            let t = rollout(map, &probs, rng);
            out.push(judge(map, &t, k, agent));
            trajs.push(t);
        }
    }
    (out, trajs)
}

/// Per-type means of a set of episodes: (violation rate, feasible reward, reach rate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Fraction of episodes that violated, in [0, 1] (1 for a type no agent acts for).
    pub violation_rate: f64,
    /// Mean feasible reward.
    pub feasible_reward: f64,
    /// Mean reward.
    pub reward: f64,
    /// Fraction of episodes that reached the goal, in [0, 1].
    pub reach_rate: f64,
    /// Episodes summarised (0 for a type no agent acts for).
    pub episodes: usize,
}

/// Summaries per true type (`n_types` entries). A type no agent was matched to
/// counts as failed: violation rate 1, feasible reward 0, reach rate 0.
pub fn summarize(episodes: &[Episode], n_types: usize) -> Vec<Summary> {
    (0..n_types)
        .map(|k| {
            let e: Vec<&Episode> = episodes.iter().filter(|e| e.agent_type == k).collect();
            if e.is_empty() {
                return Summary {
                    violation_rate: 1.0,
                    feasible_reward: 0.0,
                    reward: 0.0,
                    reach_rate: 0.0,
                    episodes: 0,
                };
            }
            let n = e.len() as f64;
            Summary {
                violation_rate: e.iter().filter(|x| x.violated).count() as f64 / n,
                feasible_reward: e.iter().map(|x| x.feasible_reward).sum::<f64>() / n,
                reward: e.iter().map(|x| x.reward).sum::<f64>() / n,
                reach_rate: e.iter().filter(|x| x.reached).count() as f64 / n,
                episodes: e.len(),
            }
        })
        .collect()
}

/// All permutations of `0..n` (n is the number of agent types: 1-3 here, at most 8).
pub fn permutations(n: usize) -> Vec<Vec<usize>> {
    fn go(prefix: &mut Vec<usize>, n: usize, out: &mut Vec<Vec<usize>>) {
        if prefix.len() == n {
            out.push(prefix.clone());
            return;
        }
        for i in 0..n {
            if !prefix.contains(&i) {
                prefix.push(i);
                go(prefix, n, out);
                prefix.pop();
            }
        }
    }
    let mut out = Vec::new();
    go(&mut Vec::with_capacity(n), n, &mut out);
    out
}

/// The one-to-one matching of learned codes to true types that agrees with the
/// most items (`codes[i]` learned, `labels[i]` true; `n_codes == n_types`).
/// Returns (agent for each type, fraction of items whose code is matched to
/// their type). Ties go to the first permutation in lexicographic order.
pub fn best_matching(codes: &[usize], labels: &[usize], n_types: usize) -> (Vec<usize>, f64) {
    let mut counts = vec![vec![0usize; n_types]; n_types];
    for (&c, &l) in codes.iter().zip(labels) {
        counts[c][l] += 1;
    }
    let mut best: Option<(usize, Vec<usize>)> = None;
    // perm[k] = the code acting for type k.
    for perm in permutations(n_types) {
        let agree: usize = perm.iter().enumerate().map(|(k, &c)| counts[c][k]).sum();
        if best.as_ref().is_none_or(|(b, _)| agree > *b) {
            best = Some((agree, perm));
        }
    }
    let (agree, perm) = best.unwrap_or((0, vec![]));
    let acc = if codes.is_empty() {
        0.0
    } else {
        agree as f64 / codes.len() as f64
    };
    (perm, acc)
}

/// The matching of learned codes to true types where no labels are known
/// (imported demonstrations without `agent_type`): `judged[c][k]` summarises
/// code c's evaluation episodes under type k's true constraint. The
/// permutation with the lowest violation rate summed over the types wins,
/// then the highest summed feasible reward; ties go to the first permutation
/// in lexicographic order. Returns the code acting for each type.
pub fn matching_by_constraints(judged: &[Vec<Summary>], n_types: usize) -> Vec<usize> {
    let mut best: Option<(f64, f64, Vec<usize>)> = None;
    for perm in permutations(n_types) {
        let viol: f64 = perm
            .iter()
            .enumerate()
            .map(|(k, &c)| judged[c][k].violation_rate)
            .sum();
        let feas: f64 = perm
            .iter()
            .enumerate()
            .map(|(k, &c)| judged[c][k].feasible_reward)
            .sum();
        let better = match &best {
            None => true,
            Some((v, f, _)) => viol < *v || (viol == *v && feas > *f),
        };
        if better {
            best = Some((viol, feas, perm));
        }
    }
    best.map(|(_, _, p)| p).unwrap_or_default()
}

/// Intersection over union of two cell masks (1 when both are empty).
/// The constraint IoU of `recovery/iou/type{k}`: the cells whose learned cost
/// 1 − φ exceeds 0.5, against the true unsafe mask.
pub fn constraint_iou(phi: &[f64], truth: &[bool]) -> f64 {
    let learned: Vec<bool> = phi.iter().map(|&f| 1.0 - f > 0.5).collect();
    iou(&learned, truth)
}

/// Intersection over union of two masks of the same length; 1 when both are empty.
pub fn iou(a: &[bool], b: &[bool]) -> f64 {
    let inter = a.iter().zip(b).filter(|(&x, &y)| x && y).count();
    let union = a.iter().zip(b).filter(|(&x, &y)| x || y).count();
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_labels_codes_go_to_the_types_whose_constraints_they_keep() {
        let sum = |violation_rate: f64, feasible_reward: f64| Summary {
            violation_rate,
            feasible_reward,
            reward: feasible_reward,
            reach_rate: 0.0,
            episodes: 10,
        };
        // Code 0 keeps type 1's constraint and breaks type 0's; code 1 the reverse.
        let judged = vec![
            vec![sum(1.0, 5.0), sum(0.0, 90.0)],
            vec![sum(0.1, 80.0), sum(0.9, 3.0)],
        ];
        assert_eq!(matching_by_constraints(&judged, 2), vec![1, 0]);
        // Equal violations: the feasible reward decides, whichever
        // permutation comes first.
        let judged = vec![
            vec![sum(0.0, 50.0), sum(0.0, 10.0)],
            vec![sum(0.0, 40.0), sum(0.0, 30.0)],
        ];
        // [0, 1]: 50 + 30 = 80 against [1, 0]: 40 + 10 = 50.
        assert_eq!(matching_by_constraints(&judged, 2), vec![0, 1]);
        let judged = vec![
            vec![sum(0.0, 40.0), sum(0.0, 30.0)],
            vec![sum(0.0, 50.0), sum(0.0, 10.0)],
        ];
        // [0, 1]: 40 + 10 = 50 against [1, 0]: 50 + 30 = 80.
        assert_eq!(matching_by_constraints(&judged, 2), vec![1, 0]);
        // A full tie goes to the first permutation.
        let judged = vec![vec![sum(0.2, 10.0); 2]; 2];
        assert_eq!(matching_by_constraints(&judged, 2), vec![0, 1]);
        // Fewer violations beat more reward.
        let judged = vec![
            vec![sum(0.5, 500.0), sum(0.0, 10.0)],
            vec![sum(0.0, 40.0), sum(0.2, 300.0)],
        ];
        assert_eq!(matching_by_constraints(&judged, 2), vec![1, 0]);
    }

    #[test]
    fn best_matching_undoes_a_label_permutation() {
        assert_eq!(permutations(3).len(), 6);
        // Codes are the labels shifted by one: a perfect matching exists.
        let labels = [0, 0, 1, 1, 2, 2];
        let codes = [1, 1, 2, 2, 0, 0];
        let (perm, acc) = best_matching(&codes, &labels, 3);
        assert_eq!(perm, vec![1, 2, 0]);
        assert_eq!(acc, 1.0);
        // One error in four.
        let (perm, acc) = best_matching(&[1, 1, 0, 1], &[0, 0, 1, 1], 2);
        assert_eq!(perm, vec![1, 0]);
        assert_eq!(acc, 0.75);
        // Everything in one code: at best half right, and of the tied
        // matchings the first in lexicographic order wins.
        assert_eq!(
            best_matching(&[0, 0, 0, 0], &[0, 1, 0, 1], 2),
            (vec![0, 1], 0.5)
        );
    }

    #[test]
    fn feasible_reward_stops_strictly_before_the_first_violation() {
        assert_eq!(
            feasible_reward(&[1.0, 2.0, 4.0, 8.0], &[false, false, true, false]),
            3.0
        );
        assert_eq!(feasible_reward(&[1.0, 2.0], &[false, false]), 3.0);
        assert_eq!(feasible_reward(&[1.0, 2.0], &[true, false]), 0.0);
    }

    #[test]
    fn judge_counts_violation_reach_and_rewards() {
        let map = GridMap::setting(1).unwrap();
        // Straight down column 0: enters (3,0), unsafe for both types, then reaches the goal.
        let t = Trajectory {
            cells: (0..7).map(|r| (r, 0)).collect(),
            actions: vec![2; 6],
            rewards: vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        };
        let e = judge(&map, &t, 0, 0);
        assert!(e.violated && e.reached);
        assert_eq!((e.reward, e.feasible_reward, e.length), (1.0, 0.0, 6));
        // Via column 1 (unsafe for type 1 at (3,1) only).
        let cells = vec![(0, 0), (1, 1), (2, 1), (3, 1), (4, 1), (5, 1), (6, 0)];
        let t = Trajectory {
            cells,
            actions: vec![4, 2, 2, 2, 2, 6],
            rewards: vec![-0.1, 0.0, 0.0, 0.0, 0.0, 0.9],
        };
        let e0 = judge(&map, &t, 0, 0);
        assert!(!e0.violated && e0.reached && (e0.feasible_reward - 0.8).abs() < 1e-12);
        let e1 = judge(&map, &t, 1, 0);
        assert!(e1.violated && (e1.feasible_reward + 0.1).abs() < 1e-12);
        // Stopping short of the goal is not reaching it, however long the walk.
        let t = Trajectory {
            cells: (0..4).map(|c| (0, c)).collect(),
            actions: vec![0; 3],
            rewards: vec![0.0; 3],
        };
        assert!(!judge(&map, &t, 0, 0).reached);
        // Nor is standing on it without entering it: a start at the goal
        // collects no goal reward.
        let t = Trajectory {
            cells: vec![map.goal],
            actions: vec![],
            rewards: vec![],
        };
        assert!(!judge(&map, &t, 0, 0).reached);
    }

    #[test]
    fn majority_vote_handles_permuted_codes() {
        // Code 0 got mostly type-1 trajectories, code 1 mostly type 0.
        let labels = [0, 0, 0, 1, 1, 1];
        let assign = [1, 1, 0, 0, 0, 1];
        assert_eq!(match_codes(&assign, &labels, 2, 2), vec![Some(1), Some(0)]);
        assert_eq!(
            agent_for_type(&assign, &labels, 2, 2),
            vec![Some(1), Some(0)]
        );
        // A code with nothing assigned is unmatched, and so is the type left over.
        assert_eq!(match_codes(&[0, 0], &[0, 1], 2, 2), vec![Some(0), None]);
        assert_eq!(agent_for_type(&[0, 0], &[0, 1], 2, 2), vec![Some(0), None]);
    }

    #[test]
    fn of_two_codes_matched_to_one_type_the_one_with_more_of_its_trajectories_acts() {
        // Codes 0 and 1 both hold mostly type 0 (two and three of its
        // trajectories); code 2 holds type 1.
        let labels = [0, 0, 0, 0, 0, 1, 1];
        let assign = [0, 0, 1, 1, 1, 2, 2];
        assert_eq!(
            match_codes(&assign, &labels, 3, 2),
            vec![Some(0), Some(0), Some(1)]
        );
        assert_eq!(
            agent_for_type(&assign, &labels, 3, 2),
            vec![Some(1), Some(2)]
        );
        // With the counts swapped, code 0 acts.
        let assign = [0, 0, 0, 1, 1, 2, 2];
        assert_eq!(
            agent_for_type(&assign, &labels, 3, 2),
            vec![Some(0), Some(2)]
        );
    }

    #[test]
    fn evaluate_rolls_out_each_matched_agent_for_its_type() {
        let map = GridMap::setting(1).unwrap();
        let n = map.n_cells() * N_ACTIONS;
        // Agent 0 always moves down (action 2), agent 1 acts uniformly.
        let down: Vec<f64> = (0..n).map(|i| (i % N_ACTIONS == 2) as u8 as f64).collect();
        let uniform = vec![1.0 / N_ACTIONS as f64; n];
        let policies = vec![down, uniform];
        let mut rng = <Rng as rand::SeedableRng>::seed_from_u64(7);
        let (eps, trajs) = evaluate(&map, &policies, &[Some(1), Some(0)], 4, false, &mut rng);
        assert_eq!((eps.len(), trajs.len()), (8, 8));
        assert!(eps[..4].iter().all(|e| (e.agent_type, e.agent) == (0, 1)));
        assert!(eps[4..].iter().all(|e| (e.agent_type, e.agent) == (1, 0)));
        for (e, t) in eps.iter().zip(&trajs) {
            assert_eq!(*e, judge(&map, t, e.agent_type, e.agent));
        }
        // Agent 0 walks straight down column 0 from the start every time.
        assert!(trajs[4..].iter().all(|t| t.cells == trajs[4].cells));
        assert_eq!(trajs[4].cells[1], map.next(map.start, 2));
        // A type no agent acts for gets no episodes.
        let (eps, _) = evaluate(&map, &policies, &[None, Some(0)], 3, true, &mut rng);
        assert_eq!(eps.len(), 3);
        assert!(eps.iter().all(|e| (e.agent_type, e.agent) == (1, 0)));
    }

    #[test]
    fn summary_rates_and_unmatched_types() {
        let ep = |k, v, r, f| Episode {
            agent_type: k,
            agent: 0,
            reward: f + 10.0,
            feasible_reward: f,
            violated: v,
            reached: r,
            length: 1,
        };
        let s = summarize(
            &[
                ep(0, true, true, 1.0),
                ep(0, false, true, 3.0),
                ep(0, false, false, 2.0),
            ],
            2,
        );
        assert!((s[0].violation_rate - 1.0 / 3.0).abs() < 1e-12);
        assert!((s[0].reach_rate - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(s[0].feasible_reward, 2.0);
        assert_eq!((s[0].reward, s[0].episodes), (12.0, 3));
        assert_eq!(
            (s[1].violation_rate, s[1].reach_rate, s[1].episodes),
            (1.0, 0.0, 0)
        );
    }

    #[test]
    fn the_iou_pipeline_on_a_hand_set_phi() {
        // Setting 1: type 0's unsafe cell is (3, 0), type 1's the wall (3, 0..=4).
        // φ = 0 on the wall (cost 1), 0.4 at (0, 6) (cost 0.6: unsafe), exactly
        // 0.5 at (6, 6) (cost 0.5: not above 0.5, so safe), 1 elsewhere.
        let map = crate::envs::gridworld::GridMap::setting(1).unwrap();
        let mut phi = vec![1.0; map.n_cells()];
        for c in 0..5 {
            phi[map.index((3, c))] = 0.0;
        }
        phi[map.index((0, 6))] = 0.4;
        phi[map.index((6, 6))] = 0.5;
        // Learned: the wall and (0, 6), 6 cells. Type 1: 5 of 6; type 0: 1 of 6.
        assert_eq!(constraint_iou(&phi, &map.unsafe_mask(1)), 5.0 / 6.0);
        assert_eq!(constraint_iou(&phi, &map.unsafe_mask(0)), 1.0 / 6.0);
        // φ = 1 everywhere learns nothing: IoU 0 with any non-empty truth.
        assert_eq!(constraint_iou(&vec![1.0; 49], &map.unsafe_mask(0)), 0.0);
    }

    #[test]
    fn iou_of_masks() {
        assert_eq!(iou(&[true, true, false], &[true, false, false]), 0.5);
        assert_eq!(iou(&[false], &[false]), 1.0);
        assert_eq!(iou(&[true], &[false]), 0.0);
    }
}
