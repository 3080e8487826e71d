//! The exact solver of an entropy-regularised constrained MDP with known,
//! deterministic dynamics:
//!
//! ```text
//! max_π  J_r(π) + β·H(π)   s.t.   J_c(π) ≤ ε
//! ```
//!
//! where J_r and J_c are the discounted reward and cost from the start state and
//! H is the discounted causal entropy. The problem is convex in the occupancy
//! measure; its Lagrange dual g(ν) = max_π [J_r + βH − ν(J_c − ε)] is convex in
//! the one scalar ν ≥ 0, and g'(ν) = ε − J_c(π_ν), where π_ν is the soft-optimal
//! policy for the reward r − ν·c. J_c(π_ν) does not increase with ν, so the
//! optimal ν* is the root of J_c(π_ν) = ε, found here by bracketing and a
//! safeguarded regula falsi, with soft value iteration inside.
//!
//! Every call returns a [`Certificate`]: the returned policy's own cost (by
//! policy evaluation, independent of the search), its primal objective, the
//! best dual bound met on the way (weak duality: g(ν) ≥ the optimum for every
//! ν ≥ 0), and the gap between the two. Where the search ends with a feasible
//! policy strictly inside the budget and an infeasible one just outside, the
//! two are mixed in occupancy space so that the budget binds exactly (the
//! optimum of a one-constraint CMDP mixes at most two Lagrangian policies; with
//! β = 0 the mixture is the only way to reach it). A budget below the least
//! achievable cost is reported as [`Status::Infeasible`], never solved.

use super::tabular::{SolverSettings, TabularMdp};

/// Settings of the search over ν.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactSettings {
    /// Target duality gap and feasibility tolerance of the certificate.
    pub tol: f64,
    /// The largest ν tried; a budget that needs more is treated as the least
    /// achievable cost (the boundary case ε = min J_c).
    pub nu_max: f64,
    /// Evaluations of π_ν allowed in the search.
    pub max_evaluations: usize,
}

impl Default for ExactSettings {
    fn default() -> Self {
        ExactSettings {
            tol: 1e-9,
            nu_max: 1e6,
            max_evaluations: 200,
        }
    }
}

/// How the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The unconstrained optimum (ν = 0) is within budget.
    Inactive,
    /// The budget binds: ν* > 0 with J_c = ε.
    Active,
    /// The budget is the least achievable cost, reached only as ν → ∞; the
    /// policy returned is that of `nu_max`.
    Boundary,
    /// No policy meets the budget; the policy returned is the least-cost one
    /// (that of `nu_max`).
    Infeasible,
}

/// What the returned policy is proven to be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate {
    /// How the search ended.
    pub status: Status,
    /// J_c(π) of the returned policy, by its own policy evaluation.
    pub cost: f64,
    /// max(0, J_c(π) − ε).
    pub violation: f64,
    /// J_r(π) + β·H(π) of the returned policy.
    pub primal: f64,
    /// The least g(ν) evaluated: an upper bound on the constrained optimum.
    pub dual: f64,
    /// dual − primal.
    pub gap: f64,
    /// The least achievable discounted cost (min over all policies of J_c).
    pub least_cost: f64,
}

impl Certificate {
    /// Primal feasibility within `tol` and a duality gap of at most `tol`.
    pub fn holds(&self, tol: f64) -> bool {
        self.violation <= tol && self.gap <= tol && self.gap >= -tol
    }
}

/// The solver's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactSolution {
    /// The policy π(a|s), indexed `s * n_actions + a` (where the budget binds, the occupancy mixture of two Lagrangian policies).
    pub probs: Vec<f64>,
    /// The Lagrange multiplier ν the search ended at.
    pub nu: f64,
    /// Discounted reward J_r(π) from the start (no entropy term).
    pub value: f64,
    /// What the policy is proven to be.
    pub certificate: Certificate,
    /// Soft value iterations run (one per ν tried).
    pub evaluations: usize,
}

/// One ν's soft-optimal policy with its start-state values.
struct Point {
    nu: f64,
    probs: Vec<f64>,
    /// J_c(π_ν) − ε.
    excess: f64,
}

/// Solves the entropy-regularised CMDP for the budget `budget`. `warm_nu` is a
/// guess for ν* (the previous iteration's), which only speeds the bracketing.
pub fn solve(
    mdp: &TabularMdp,
    reward: &[f64],
    cost: &[f64],
    budget: f64,
    s: &SolverSettings,
    e: &ExactSettings,
    warm_nu: f64,
) -> ExactSolution {
    let n = mdp.n_states * mdp.n_actions;
    assert!(
        reward.len() == n && cost.len() == n,
        "reward and cost need one entry per (state, action)"
    );
    let mut search = Search {
        mdp,
        reward,
        cost,
        budget,
        s,
        v: vec![0.0; mdp.n_states],
        evaluations: 0,
        best_dual: f64::INFINITY,
    };
    let least_cost = least_cost(mdp, cost, s);
    let free = search.at(0.0);
    if free.excess <= e.tol {
        return search.finish(free.probs, 0.0, Status::Inactive, least_cost);
    }
    if least_cost > budget + e.tol {
        let p = search.at(e.nu_max);
        return search.finish(p.probs, e.nu_max, Status::Infeasible, least_cost);
    }
    // Bracket ν*: lo infeasible, hi feasible.
    let mut lo = free;
    let mut hi = search.at(warm_nu.clamp(1.0, e.nu_max));
    while hi.excess > 0.0 {
        if hi.nu >= e.nu_max {
            return search.finish(hi.probs, hi.nu, Status::Boundary, least_cost);
        }
        let next = (hi.nu * 4.0).min(e.nu_max);
        lo = hi;
        hi = search.at(next);
    }
    // Regula falsi (Illinois: the end that stays twice has its weight halved),
    // bisection where the interpolant falls near an end.
    let (mut fl, mut fh) = (lo.excess, hi.excess);
    let mut side = 0i8;
    while search.evaluations < e.max_evaluations
        && -hi.excess * hi.nu > e.tol * 0.1
        && hi.nu - lo.nu > 1e-14 * hi.nu
    {
        let width = hi.nu - lo.nu;
        let mut nu = hi.nu - fh * width / (fh - fl);
        if !(nu > lo.nu + 0.01 * width && nu < hi.nu - 0.01 * width) {
            nu = 0.5 * (lo.nu + hi.nu);
        }
        let p = search.at(nu);
        if p.excess > 0.0 {
            fl = p.excess;
            lo = p;
            if side == -1 {
                fh *= 0.5;
            }
            side = -1;
        } else {
            fh = p.excess;
            hi = p;
            if side == 1 {
                fl *= 0.5;
            }
            side = 1;
        }
    }
    let probs = if -hi.excess * hi.nu > e.tol * 0.1 {
        search.mix(&lo, &hi)
    } else {
        hi.probs
    };
    let nu = hi.nu;
    search.finish(probs, nu, Status::Active, least_cost)
}

struct Search<'a> {
    mdp: &'a TabularMdp,
    reward: &'a [f64],
    cost: &'a [f64],
    budget: f64,
    s: &'a SolverSettings,
    /// Soft values of the last ν, the warm start of the next.
    v: Vec<f64>,
    evaluations: usize,
    best_dual: f64,
}

impl Search<'_> {
    /// π_ν by soft value iteration on r − ν·c, with its excess cost and g(ν).
    fn at(&mut self, nu: f64) -> Point {
        self.evaluations += 1;
        let shaped: Vec<f64> = self
            .reward
            .iter()
            .zip(self.cost)
            .map(|(r, c)| r - nu * c)
            .collect();
        soft_value_iteration(self.mdp, &shaped, self.s, &mut self.v);
        let probs = soft_policy(self.mdp, &shaped, &self.v, self.s);
        let jc = discounted(self.mdp, &probs, self.cost, self.s.gamma, 0.0);
        // g(ν) = V_soft(start) + ν·ε bounds the constrained optimum from above.
        self.best_dual = self
            .best_dual
            .min(self.v[self.mdp.start] + nu * self.budget);
        Point {
            nu,
            excess: jc - self.budget,
            probs,
        }
    }

    /// The stationary policy whose occupancy mixes lo's and hi's so that the
    /// cost is exactly the budget.
    fn mix(&self, lo: &Point, hi: &Point) -> Vec<f64> {
        let g = self.s.gamma;
        let (d_lo, d_hi) = (
            occupancy(self.mdp, &lo.probs, g),
            occupancy(self.mdp, &hi.probs, g),
        );
        let jc = |d: &[f64]| dot_occ(d, self.cost);
        let (c_lo, c_hi) = (jc(&d_lo), jc(&d_hi));
        if c_lo - c_hi <= 0.0 {
            return hi.probs.clone();
        }
        let lambda = ((self.budget - c_hi) / (c_lo - c_hi)).clamp(0.0, 1.0);
        let na = self.mdp.n_actions;
        let mut out = hi.probs.clone();
        for st in 0..self.mdp.n_states {
            let (wl, wh) = (
                lambda * occ_state(&d_lo, st, na),
                (1.0 - lambda) * occ_state(&d_hi, st, na),
            );
            if wl + wh <= 0.0 {
                continue;
            }
            for a in 0..na {
                let i = st * na + a;
                out[i] = (lambda * d_lo[i] + (1.0 - lambda) * d_hi[i]) / (wl + wh);
            }
        }
        out
    }

    fn finish(&self, probs: Vec<f64>, nu: f64, status: Status, least_cost: f64) -> ExactSolution {
        let g = self.s.gamma;
        let beta = self.s.temperature;
        let cost = discounted(self.mdp, &probs, self.cost, g, 0.0);
        let value = discounted(self.mdp, &probs, self.reward, g, 0.0);
        let primal = discounted(self.mdp, &probs, self.reward, g, beta);
        let dual = self.best_dual;
        ExactSolution {
            certificate: Certificate {
                status,
                cost,
                violation: (cost - self.budget).max(0.0),
                primal,
                dual,
                gap: dual - primal,
                least_cost,
            },
            probs,
            nu,
            value,
            evaluations: self.evaluations,
        }
    }
}

/// Relative precision of the value iterations (values are O(1) at ν = 0 and
/// O(ν) under a large multiplier).
const VI_TOL: f64 = 1e-13;
const MAX_SWEEPS: usize = 100_000;

/// Gauss-Seidel soft value iteration from `v` (updated in place):
/// V(s) = β·log Σ_a exp(Q(s,a)/β), or max_a Q(s,a) when β = 0.
fn soft_value_iteration(mdp: &TabularMdp, signal: &[f64], s: &SolverSettings, v: &mut [f64]) {
    let (na, g, beta) = (mdp.n_actions, s.gamma, s.temperature);
    let mut q = vec![0.0; na];
    for _ in 0..MAX_SWEEPS {
        let (mut delta, mut scale) = (0.0f64, 1.0f64);
        for st in 0..mdp.n_states {
            if mdp.terminal[st] {
                v[st] = 0.0;
                continue;
            }
            for (a, qa) in q.iter_mut().enumerate() {
                *qa = signal[st * na + a] + g * v[mdp.next[st * na + a]];
            }
            let new = soft_max(&q, beta);
            delta = delta.max((new - v[st]).abs());
            scale = scale.max(new.abs());
            v[st] = new;
        }
        if delta <= VI_TOL * scale {
            return;
        }
    }
}

fn soft_max(q: &[f64], beta: f64) -> f64 {
    let m = q.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if beta <= 0.0 {
        return m;
    }
    m + beta * q.iter().map(|x| ((x - m) / beta).exp()).sum::<f64>().ln()
}

/// π(a|s) ∝ exp(Q/β); with β = 0, uniform over the maximisers.
fn soft_policy(mdp: &TabularMdp, signal: &[f64], v: &[f64], s: &SolverSettings) -> Vec<f64> {
    let (na, g, beta) = (mdp.n_actions, s.gamma, s.temperature);
    let mut p = vec![1.0 / na as f64; mdp.n_states * na];
    for st in (0..mdp.n_states).filter(|&st| !mdp.terminal[st]) {
        let q: Vec<f64> = (0..na)
            .map(|a| signal[st * na + a] + g * v[mdp.next[st * na + a]])
            .collect();
        let m = q.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let row = &mut p[st * na..(st + 1) * na];
        if beta > 0.0 {
            let z: f64 = q.iter().map(|x| ((x - m) / beta).exp()).sum();
            for (o, x) in row.iter_mut().zip(&q) {
                *o = ((x - m) / beta).exp() / z;
            }
        } else {
            let tie = 1e-9 * (1.0 + m.abs());
            let k = q.iter().filter(|&&x| x >= m - tie).count() as f64;
            for (o, x) in row.iter_mut().zip(&q) {
                *o = if *x >= m - tie { 1.0 / k } else { 0.0 };
            }
        }
    }
    p
}

/// The least discounted cost from the start over all policies (value
/// iteration on −c).
fn least_cost(mdp: &TabularMdp, cost: &[f64], s: &SolverSettings) -> f64 {
    let neg: Vec<f64> = cost.iter().map(|c| -c).collect();
    let hard = SolverSettings {
        temperature: 0.0,
        ..*s
    };
    let mut v = vec![0.0; mdp.n_states];
    soft_value_iteration(mdp, &neg, &hard, &mut v);
    -v[mdp.start]
}

/// Discounted state-action occupancy from the start: d(s,a) = Σ_t γ^t P(s_t = s, a_t = a)
/// (terminal states absorb and carry none).
pub fn occupancy(mdp: &TabularMdp, probs: &[f64], gamma: f64) -> Vec<f64> {
    let na = mdp.n_actions;
    let mut ds = vec![0.0; mdp.n_states];
    for _ in 0..MAX_SWEEPS {
        let mut next = vec![0.0; mdp.n_states];
        next[mdp.start] = 1.0;
        for st in (0..mdp.n_states).filter(|&st| !mdp.terminal[st]) {
            for a in 0..na {
                next[mdp.next[st * na + a]] += gamma * ds[st] * probs[st * na + a];
            }
        }
        let delta = next
            .iter()
            .zip(&ds)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        ds = next;
        if delta <= VI_TOL {
            break;
        }
    }
    let mut d = vec![0.0; mdp.n_states * na];
    for st in (0..mdp.n_states).filter(|&st| !mdp.terminal[st]) {
        for a in 0..na {
            d[st * na + a] = ds[st] * probs[st * na + a];
        }
    }
    d
}

fn occ_state(d: &[f64], st: usize, na: usize) -> f64 {
    d[st * na..(st + 1) * na].iter().sum()
}

fn dot_occ(d: &[f64], signal: &[f64]) -> f64 {
    d.iter().zip(signal).map(|(a, b)| a * b).sum()
}

/// J(π) = Σ_{s,a} d(s,a)·(signal(s,a) + β·H(π(·|s))) from the start.
pub fn discounted(mdp: &TabularMdp, probs: &[f64], signal: &[f64], gamma: f64, beta: f64) -> f64 {
    let na = mdp.n_actions;
    let d = occupancy(mdp, probs, gamma);
    let mut j = dot_occ(&d, signal);
    if beta > 0.0 {
        for st in 0..mdp.n_states {
            let row = &probs[st * na..(st + 1) * na];
            let h: f64 = -row
                .iter()
                .filter(|&&p| p > 0.0)
                .map(|p| p * p.ln())
                .sum::<f64>();
            j += beta * occ_state(&d, st, na) * h;
        }
    }
    j
}

#[cfg(test)]
mod tests;
