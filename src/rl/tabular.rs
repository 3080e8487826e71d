//! Exact solvers for deterministic tabular MDPs (the Gridworld's dynamics are known).
//!
//! - [`soft_policy_iteration`]: maximum-entropy policy iteration at temperature β
//!   (β = 0 gives ordinary policy iteration with uniform tie-breaking).
//! - [`lagrangian`]: the same under a cost, with a Lagrange multiplier ν updated
//!   by dual ascent on the discounted cost from the start state.

pub use crate::envs::tabular::{sample_action, TabularMdp};

/// Settings of the policy-iteration solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Discount factor γ, in [0, 1).
    pub gamma: f64,
    /// Entropy weight β; 0 = hard (greedy) policy iteration.
    pub temperature: f64,
    /// Convergence tolerance of policy evaluation (max-norm change).
    pub tol: f64,
    /// Most policy-evaluation sweeps per evaluation.
    pub max_eval_sweeps: usize,
    /// Most improvement steps of policy iteration.
    pub max_improvements: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            gamma: 0.7,
            temperature: 0.0,
            tol: 1e-10,
            max_eval_sweeps: 10_000,
            max_improvements: 200,
        }
    }
}

/// A stochastic policy `probs[s * n_actions + a]` with its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// π(a|s), indexed `s * n_actions + a`; each state's row sums to 1.
    pub probs: Vec<f64>,
    /// State values of the policy (entropy bonus included when β > 0).
    pub v: Vec<f64>,
    /// Q(s, a) = r(s, a) + γ·V(next(s, a)), indexed `s * n_actions + a`.
    pub q: Vec<f64>,
    /// Improvement steps taken.
    pub improvements: usize,
}

/// Ties within this of the maximum count as equal (greedy policies spread over them).
const TIE: f64 = 1e-9;

impl TabularMdp {
    fn uniform(&self) -> Vec<f64> {
        vec![1.0 / self.n_actions as f64; self.n_states * self.n_actions]
    }

    /// Policy evaluation of `signal(s, a)` (a reward or a cost), with an optional
    /// entropy bonus β·H(π(·|s)) per step. Iterates to `tol`.
    pub fn evaluate(
        &self,
        probs: &[f64],
        signal: &[f64],
        gamma: f64,
        beta: f64,
        s: &SolverSettings,
    ) -> Vec<f64> {
        let na = self.n_actions;
        // The policy is fixed during evaluation: its per-state entropy bonus once, not per sweep.
        let bonus: Vec<f64> = (0..self.n_states)
            .map(|st| {
                if beta > 0.0 {
                    -beta
                        * probs[st * na..(st + 1) * na]
                            .iter()
                            .filter(|&&p| p > 0.0)
                            .map(|&p| p * p.ln())
                            .sum::<f64>()
                } else {
                    0.0
                }
            })
            .collect();
        let mut v = vec![0.0; self.n_states];
        for _ in 0..s.max_eval_sweeps {
            let mut delta: f64 = 0.0;
            for st in 0..self.n_states {
                if self.terminal[st] {
                    continue;
                }
                let mut acc = bonus[st];
                for a in 0..na {
                    let p = probs[st * na + a];
                    if p <= 0.0 {
                        continue;
                    }
                    acc += p * (signal[st * na + a] + gamma * v[self.next[st * na + a]]);
                }
                delta = delta.max((acc - v[st]).abs());
                v[st] = acc;
            }
            if delta < s.tol {
                break;
            }
        }
        v
    }

    fn q_of(&self, v: &[f64], reward: &[f64], gamma: f64) -> Vec<f64> {
        (0..self.n_states * self.n_actions)
            .map(|i| reward[i] + gamma * v[self.next[i]])
            .collect()
    }

    /// π(·|s) ∝ exp(Q/β), or uniform over the argmax set when β = 0.
    fn improve(&self, q: &[f64], beta: f64) -> Vec<f64> {
        let na = self.n_actions;
        let mut p = vec![0.0; q.len()];
        for s in 0..self.n_states {
            let row = &q[s * na..(s + 1) * na];
            let max = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let out = &mut p[s * na..(s + 1) * na];
            if self.terminal[s] {
                out.iter_mut().for_each(|x| *x = 1.0 / na as f64);
                continue;
            }
            if beta > 0.0 {
                let mut z = 0.0;
                for (o, &qv) in out.iter_mut().zip(row) {
                    *o = ((qv - max) / beta).exp();
                    z += *o;
                }
                out.iter_mut().for_each(|x| *x /= z);
            } else {
                let n = row.iter().filter(|&&qv| qv >= max - TIE).count() as f64;
                for (o, &qv) in out.iter_mut().zip(row) {
                    *o = if qv >= max - TIE { 1.0 / n } else { 0.0 };
                }
            }
        }
        p
    }
}

/// (Soft) policy iteration: evaluate, improve, until the policy stops changing.
pub fn soft_policy_iteration(mdp: &TabularMdp, reward: &[f64], s: &SolverSettings) -> Solution {
    soft_policy_iteration_from(mdp, reward, s, mdp.uniform())
}

/// As [`soft_policy_iteration`], warm-started from `probs` (the previous policy).
pub fn soft_policy_iteration_from(
    mdp: &TabularMdp,
    reward: &[f64],
    s: &SolverSettings,
    mut probs: Vec<f64>,
) -> Solution {
    assert_eq!(
        reward.len(),
        mdp.n_states * mdp.n_actions,
        "reward must have one entry per (state, action)"
    );
    let beta = s.temperature;
    let mut v = mdp.evaluate(&probs, reward, s.gamma, beta, s);
    let mut q = mdp.q_of(&v, reward, s.gamma);
    let mut improvements = 0;
    for _ in 0..s.max_improvements {
        let new = mdp.improve(&q, beta);
        improvements += 1;
        let change = new
            .iter()
            .zip(&probs)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        probs = new;
        v = mdp.evaluate(&probs, reward, s.gamma, beta, s);
        q = mdp.q_of(&v, reward, s.gamma);
        if change < 1e-9 {
            break;
        }
    }
    Solution {
        probs,
        v,
        q,
        improvements,
    }
}

/// Settings of the dual ascent on ν.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualSettings {
    /// Initial Lagrange multiplier ν (negative values start at 0).
    pub nu_init: f64,
    /// Step size of the dual ascent on ν.
    pub nu_lr: f64,
    /// Budget ε on the discounted cost from the start state.
    pub budget: f64,
    /// Number of (solve, ν update) rounds.
    pub steps: usize,
    /// Stop early once the discounted cost is within budget (used for experts).
    pub stop_when_feasible: bool,
}

/// The result of [`lagrangian`]: the policy, its ν and its start-state values.
#[derive(Debug, Clone, PartialEq)]
pub struct LagrangianSolution {
    /// The policy solved for r − ν·c at the returned ν.
    pub solution: Solution,
    /// The final Lagrange multiplier ν, ≥ 0.
    pub nu: f64,
    /// Discounted cost from the start state of the returned policy.
    pub cost: f64,
    /// Discounted reward from the start state of the returned policy.
    pub value: f64,
    /// ν updates done.
    pub rounds: usize,
}

/// Lagrangian policy iteration: solve for r − ν·c, measure the discounted cost J_c
/// from the start, update ν ← max(0, ν + lr·(J_c − ε)), repeat. The returned
/// policy is the one solved at the returned ν.
pub fn lagrangian(
    mdp: &TabularMdp,
    reward: &[f64],
    cost: &[f64],
    s: &SolverSettings,
    d: &DualSettings,
    warm: Option<Vec<f64>>,
) -> LagrangianSolution {
    let mut nu = d.nu_init.max(0.0);
    let mut probs = warm.unwrap_or_else(|| mdp.uniform());
    let shaped = |nu: f64| {
        reward
            .iter()
            .zip(cost)
            .map(|(r, c)| r - nu * c)
            .collect::<Vec<_>>()
    };
    let mut rounds = 0;
    loop {
        let sol = soft_policy_iteration_from(mdp, &shaped(nu), s, probs);
        let jc = mdp.evaluate(&sol.probs, cost, s.gamma, 0.0, s)[mdp.start];
        let feasible = jc <= d.budget + 1e-12;
        if rounds >= d.steps || (d.stop_when_feasible && feasible) {
            let value = mdp.evaluate(&sol.probs, reward, s.gamma, 0.0, s)[mdp.start];
            return LagrangianSolution {
                solution: sol,
                nu,
                cost: jc,
                value,
                rounds,
            };
        }
        nu = (nu + d.nu_lr * (jc - d.budget)).max(0.0);
        probs = sol.probs;
        rounds += 1;
    }
}

/// The deterministic version of a policy: uniform over its most probable actions
/// (so ties are broken at random by the caller's seeded generator, as the reference does).
pub fn greedy(probs: &[f64], n_actions: usize) -> Vec<f64> {
    let mut out = vec![0.0; probs.len()];
    for (row, o) in probs.chunks(n_actions).zip(out.chunks_mut(n_actions)) {
        let max = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let n = row.iter().filter(|&&p| p >= max - TIE).count() as f64;
        for (x, &p) in o.iter_mut().zip(row) {
            *x = if p >= max - TIE { 1.0 / n } else { 0.0 };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A three-state chain: 0 -a0-> 1 -a0-> 2 (terminal); a1 stays put.
    fn chain() -> TabularMdp {
        TabularMdp {
            n_states: 3,
            n_actions: 2,
            next: vec![1, 0, 2, 1, 2, 2],
            terminal: vec![false, false, true],
            start: 0,
        }
    }

    /// One non-terminal state whose two actions both stay put.
    fn self_loop() -> TabularMdp {
        TabularMdp {
            n_states: 1,
            n_actions: 2,
            next: vec![0, 0],
            terminal: vec![false],
            start: 0,
        }
    }

    #[test]
    fn evaluation_adds_the_entropy_bonus_of_the_policy_and_none_for_zero_probabilities() {
        let m = self_loop();
        let s = SolverSettings::default();
        // V = (r + β·H(π)) / (1 − γ): with π uniform H = ln 2.
        let v = m.evaluate(&[0.5, 0.5], &[1.0, 1.0], 0.5, 1.0, &s);
        assert!((v[0] - 2.0 * (1.0 + 2f64.ln())).abs() < 1e-8, "{v:?}");
        // A deterministic policy has no entropy, and its zero probability adds nothing.
        let v = m.evaluate(&[1.0, 0.0], &[1.0, 7.0], 0.5, 1.0, &s);
        assert!((v[0] - 2.0).abs() < 1e-8, "{v:?}");
        // Each state's bonus is its own row's entropy: on the chain, state 0
        // acts uniformly and state 1 deterministically, so V(1) = 0 and
        // V(0) = ln 2 + ¼·V(1) + ¼·V(0) = ln 2 / 0.75.
        let v = chain().evaluate(&[0.5, 0.5, 1.0, 0.0, 0.5, 0.5], &[0.0; 6], 0.5, 1.0, &s);
        assert!(v[1].abs() < 1e-8, "{v:?}");
        assert!((v[0] - 2f64.ln() / 0.75).abs() < 1e-8, "{v:?}");
    }

    #[test]
    fn evaluation_stops_at_the_first_sweep_that_changes_no_value_by_tol() {
        // Reward 1 per step, γ = ½: the sweeps give V = 1, 1.5, 1.75, 1.875, …
        // and change it by 1, ½, ¼, ⅛, … (exact in binary). The first change
        // below tol = ¼ is the fourth sweep's.
        let s = SolverSettings {
            tol: 0.25,
            ..Default::default()
        };
        let v = self_loop().evaluate(&[1.0, 0.0], &[1.0, 1.0], 0.5, 0.0, &s);
        assert_eq!(v, vec![1.875]);
    }

    #[test]
    fn hard_policy_iteration_on_a_chain() {
        let m = chain();
        // Reward 1 only for entering the terminal state.
        let r = vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let s = SolverSettings {
            gamma: 0.5,
            ..Default::default()
        };
        let sol = soft_policy_iteration(&m, &r, &s);
        // By hand: V(1) = 1, V(0) = γ·1 = 0.5; always move forward.
        assert!((sol.v[1] - 1.0).abs() < 1e-9);
        assert!((sol.v[0] - 0.5).abs() < 1e-9);
        assert_eq!(&sol.probs[0..4], &[1.0, 0.0, 1.0, 0.0]);
        // The terminal state acts uniformly (nothing is taken there).
        assert_eq!(&sol.probs[4..6], &[0.5, 0.5]);
        // From uniform: one improvement to the greedy policy, and a second
        // that changes nothing and stops.
        assert_eq!(sol.improvements, 2);
    }

    #[test]
    fn a_policy_whose_cost_is_exactly_the_budget_is_feasible_and_stops_the_dual() {
        // One step from 0 into the terminal state 1, at cost 1: J_c = 1 exactly.
        let m = TabularMdp {
            n_states: 2,
            n_actions: 1,
            next: vec![1, 1],
            terminal: vec![false, true],
            start: 0,
        };
        let d = DualSettings {
            nu_init: 0.1,
            nu_lr: 0.1,
            budget: 1.0,
            steps: 20,
            stop_when_feasible: true,
        };
        let solve = |d: &DualSettings| {
            lagrangian(
                &m,
                &[0.0, 0.0],
                &[1.0, 0.0],
                &SolverSettings::default(),
                d,
                None,
            )
        };
        let sol = solve(&d);
        assert_eq!((sol.cost, sol.rounds, sol.nu), (1.0, 0, 0.1));
        // Above the budget, ν rises by lr·(J_c − ε) each round until the steps run out.
        let d = DualSettings { budget: 0.5, ..d };
        let sol = solve(&d);
        assert_eq!(sol.rounds, 20);
        assert!(
            (sol.nu - (0.1 + 20.0 * 0.1 * 0.5)).abs() < 1e-12,
            "{}",
            sol.nu
        );
    }

    #[test]
    fn soft_improvement_is_the_softmax_of_q_over_beta_even_for_large_values() {
        // Both actions stay put, so Q(a0) − Q(a1) = r(a0) − r(a1) = 1 and
        // π(a0)/π(a1) = exp(1/β). Q is about 1000 here: exp(Q/β) unshifted
        // overflows.
        let s = SolverSettings {
            gamma: 0.5,
            temperature: 1.0,
            ..Default::default()
        };
        let sol = soft_policy_iteration(&self_loop(), &[500.0, 499.0], &s);
        assert!(sol.probs.iter().all(|p| p.is_finite()), "{:?}", sol.probs);
        assert!((sol.probs[0] + sol.probs[1] - 1.0).abs() < 1e-12);
        assert!(
            (sol.probs[0] / sol.probs[1] - 1f64.exp()).abs() < 1e-9,
            "{:?}",
            sol.probs
        );
        let s = SolverSettings {
            temperature: 0.5,
            ..s
        };
        let sol = soft_policy_iteration(&self_loop(), &[500.0, 499.0], &s);
        assert!(
            (sol.probs[0] / sol.probs[1] - 2f64.exp()).abs() < 1e-9,
            "{:?}",
            sol.probs
        );
    }

    #[test]
    fn soft_policy_iteration_matches_closed_form() {
        // One state, action 0 ends the episode with reward 1, action 1 stays with reward 0.
        let m = TabularMdp {
            n_states: 2,
            n_actions: 2,
            next: vec![1, 0, 1, 1],
            terminal: vec![false, true],
            start: 0,
        };
        let r = vec![1.0, 0.0, 0.0, 0.0];
        let (g, b) = (0.5, 1.0);
        let s = SolverSettings {
            gamma: g,
            temperature: b,
            ..Default::default()
        };
        let sol = soft_policy_iteration(&m, &r, &s);
        // The soft optimum satisfies V = β·ln(exp(1/β) + exp(γV/β)); with β = 1, γ = 1/2
        // this is V = ln(e + e^{V/2}), i.e. with x = e^{V/2}: x² − x − e = 0.
        let x = (1.0 + (1.0 + 4.0 * std::f64::consts::E).sqrt()) / 2.0;
        let v = 2.0 * x.ln();
        assert!((sol.v[0] - v).abs() < 1e-8, "{} vs {}", sol.v[0], v);
        // π(a0) = e^{1} / (e^{1} + e^{γV}).
        let p0 = 1f64.exp() / (1f64.exp() + (g * v).exp());
        assert!((sol.probs[0] - p0).abs() < 1e-8);
    }

    #[test]
    fn lagrangian_trades_reward_for_cost() {
        // From 0: a0 goes straight to the terminal (reward 1, cost 1);
        // a1 detours via state 1 (cost 0), whose a0 enters the terminal (reward 1).
        let m = TabularMdp {
            n_states: 3,
            n_actions: 2,
            next: vec![2, 1, 2, 1, 2, 2],
            terminal: vec![false, false, true],
            start: 0,
        };
        let r = vec![1.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let c = vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let s = SolverSettings {
            gamma: 0.9,
            ..Default::default()
        };
        let d0 = DualSettings {
            nu_init: 0.0,
            nu_lr: 0.05,
            budget: 0.0,
            steps: 0,
            stop_when_feasible: false,
        };
        let free = lagrangian(&m, &r, &c, &s, &d0, None);
        assert_eq!(free.solution.probs[0], 1.0); // unconstrained: take the short, costly path
        assert!((free.cost - 1.0).abs() < 1e-12);
        // The detour is worth 0.9; the short path 1 − ν; it wins once ν > 0.1.
        let d = DualSettings {
            steps: 1000,
            stop_when_feasible: true,
            ..d0
        };
        let con = lagrangian(&m, &r, &c, &s, &d, None);
        assert_eq!(con.solution.probs[1], 1.0);
        assert!(con.cost.abs() < 1e-12);
        assert!(con.nu > 0.1 && con.nu < 0.2, "ν = {}", con.nu);
        assert!((con.value - 0.9).abs() < 1e-9);
    }

    #[test]
    fn a_positive_budget_is_met_at_the_brute_force_constrained_optimum() {
        // 0 → 1 → 2 (terminal) whatever the action; at each of 0 and 1, a0 is
        // safe (reward 0, cost 0) and a1 risky: reward 1, cost 1 at state 0;
        // reward 0.9, cost 0.3 at state 1. With γ = 0.9 and ε = 0.27 only the
        // risky step at state 1 (discounted cost 0.27) fits the budget.
        let m = TabularMdp {
            n_states: 3,
            n_actions: 2,
            next: vec![1, 1, 2, 2, 2, 2],
            terminal: vec![false, false, true],
            start: 0,
        };
        let r = vec![0.0, 1.0, 0.0, 0.9, 0.0, 0.0];
        let c = vec![0.0, 1.0, 0.0, 0.3, 0.0, 0.0];
        let s = SolverSettings {
            gamma: 0.9,
            ..Default::default()
        };
        let budget = 0.27;
        // Brute force over the deterministic policies of states 0 and 1.
        let mut best = f64::NEG_INFINITY;
        for a0 in 0..2 {
            for a1 in 0..2 {
                let mut p = vec![0.0; 6];
                p[a0] = 1.0;
                p[2 + a1] = 1.0;
                p[4] = 1.0;
                let jc = m.evaluate(&p, &c, s.gamma, 0.0, &s)[0];
                let jr = m.evaluate(&p, &r, s.gamma, 0.0, &s)[0];
                if jc <= budget + 1e-12 {
                    best = best.max(jr);
                }
            }
        }
        assert!((best - 0.81).abs() < 1e-12, "{best}");
        for stop_when_feasible in [true, false] {
            let d = DualSettings {
                nu_init: 0.0,
                nu_lr: 0.05,
                budget,
                steps: 2000,
                stop_when_feasible,
            };
            let sol = lagrangian(&m, &r, &c, &s, &d, None);
            // The cost settles at ε (or below), at the constrained optimum's value.
            assert!(sol.cost <= budget + 1e-9, "{sol:?}");
            assert!((sol.value - best).abs() < 1e-9, "{sol:?}");
            // ν past the risky step 0's price (1) and below step 1's (3).
            assert!(sol.nu > 1.0 && sol.nu < 3.0, "{sol:?}");
        }
    }

    #[test]
    fn greedy_spreads_over_ties_and_sampling_follows_probs() {
        let g = greedy(&[0.4, 0.4, 0.2], 3);
        assert_eq!(g, vec![0.5, 0.5, 0.0]);
        let mut rng = crate::seed::SeedTree::new(1).rng("t");
        let mut counts = [0usize; 3];
        for _ in 0..10_000 {
            counts[sample_action(&[0.2, 0.0, 0.8], 3, 0, &mut rng)] += 1;
        }
        assert_eq!(counts[1], 0);
        assert!((counts[0] as f64 / 10_000.0 - 0.2).abs() < 0.02);
    }

    #[test]
    fn sampling_reads_the_states_own_row_and_a_short_row_falls_to_its_last_action_with_mass() {
        let mut rng = crate::seed::SeedTree::new(2).rng("t");
        // State 1's row, not state 0's.
        let probs = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        assert!((0..100).all(|_| sample_action(&probs, 3, 1, &mut rng) == 2));
        // A row that sums to 0.5 (as rounding can leave one a little under 1):
        // a draw above its total takes action 1, the last with mass, never 2.
        let mut counts = [0usize; 3];
        for _ in 0..10_000 {
            counts[sample_action(&[0.3, 0.2, 0.0], 3, 0, &mut rng)] += 1;
        }
        assert_eq!(counts[2], 0);
        assert!(
            (counts[1] as f64 / 10_000.0 - 0.7).abs() < 0.02,
            "{counts:?}"
        );
    }
}
