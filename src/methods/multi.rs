//! The loop shared by the multi-modal methods (MMICRL, MMICRL-LD, InfoGAIL-ICRL)
//! on the Gridworld: Algorithm 2 with one code per agent type.
//!
//! Per outer iteration:
//! 1. sample nominal trajectories from π(·|z), alternating codes (reference §5);
//! 2. train the identifier on them: the CFDE p_ψ(s,a|z) by maximum likelihood
//!    (§4.1), or InfoGAIL's posterior classifier q(z|s,a);
//! 3. identify the expert data: each trajectory to argmax_z Σ_t log p_ψ(s_t,a_t|z)
//!    (full log-density, Jacobians included), or each step to argmax_z q(z|s,a);
//!    in the robustness test, round 1 instead uses the true labels with a
//!    fraction mislabelled at random, and the diagnostic `known_types` uses the
//!    true labels in every round;
//! 4. train φ_z per code with the gradient of objective (7): expert pairs of D_z
//!    against nominal pairs of π(·|z);
//! 5. build the policy's reward per code: r + α₁·L_ce(s,a; V) with probing sets
//!    from Algorithm 1 (MMICRL, objective 10), or r + α₁·log p(z|s,a) (objective
//!    9, per step: MMICRL-LD with the CFDE, InfoGAIL with q);
//! 6. solve each code's constrained problem exactly (soft policy iteration with
//!    dual ascent on ν_z) under its learned cost 1 − φ_z;
//! 7. evaluate each true type with the code matched to it (best one-to-one
//!    matching of the current identification against the hidden labels, which
//!    the method itself never reads except for the robustness test's round 1
//!    and the `known_types` diagnostic).

use super::b2cl::Bce;
use super::single::{
    expert_discounted_cost, json, phi_map, ConstraintLoss, ModelArtifact, StepBatch,
    TrajectoriesArtifact, EPS,
};
use super::{MethodError, Metric, RunContext, RunOutput};
use crate::envs::gridworld::{GridMap, ACTIONS, N_ACTIONS};
use crate::envs::EnvConfig;
use crate::eval::{self, oracle};
use crate::experts::{grid_tables, rollout, Trajectory};
use crate::nn::{Activation, Adam, AdamConfig, Cfde, CfdeSpec, Mlp, MlpSpec};
use crate::rl::forward::{self, ForwardSolution};
use crate::seed::Rng;
use rand::seq::SliceRandom as _;
use rand::Rng as _;
use serde::Serialize;

/// How expert data is split among the codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Identifier {
    /// Trajectory level, by the conditional flow density (MMICRL, MMICRL-LD).
    Density,
    /// Step level, by a posterior classifier q(z|s,a) (InfoGAIL-ICRL).
    Classifier,
}

/// What is added to each code's reward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Augment {
    /// α₁·L_ce with probing sets (objective 10).
    Contrastive,
    /// α₁·log p(z|s,a) from the identifier (objective 9, per step).
    LogPosterior,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Design {
    pub identifier: Identifier,
    pub augment: Augment,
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
fn step_features(map: &GridMap, trajs: &[&Trajectory]) -> Vec<f32> {
    let mut x = Vec::new();
    for t in trajs {
        for (i, &a) in t.actions.iter().enumerate() {
            x.extend_from_slice(&features(map, t.cells[i], a));
        }
    }
    x
}

/// Features of every (state, action) pair of the MDP, in table order.
fn table_features(map: &GridMap) -> Vec<f32> {
    let mut x = Vec::with_capacity(map.n_cells() * N_ACTIONS * FEATURES);
    for s in 0..map.n_cells() {
        for a in 0..N_ACTIONS {
            x.extend_from_slice(&features(map, map.cell(s), a));
        }
    }
    x
}

fn cosine(a: &[f32], b: &[f32]) -> f64 {
    let dot: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64) * (*y as f64))
        .sum();
    let na: f64 = a.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    if na == 0.0 || nb == 0.0 {
        0.0
    } else {
        dot / (na * nb)
    }
}

fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// How eq. (11) aggregates a step's similarities to one probing set.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContrastiveForm {
    /// Σ_{v∈V_z} f(x,v), as eq. (11) is written: the logits scale with |V_z|
    /// (±|V| nats per step for cosine similarity).
    #[default]
    Sum,
    /// (1/|V_z|)·Σ_{v∈V_z} f(x,v): logits in [−1, 1] whatever |V_z|, so the
    /// term's size no longer depends on `n_probings`.
    Mean,
    /// The mean form's log-posterior centred at chance, log p̂(z|x) + log|Z|,
    /// and weighted by (1 − γ) per step (Gridworld only). Objective (8)'s term
    /// is α₁·I(z; τ) = α₁·(E log p(z|τ) + log|Z|): at most α₁·log|Z| nats per
    /// trajectory, and 0 where the codes cannot be told apart. A per-step sum of
    /// uncentred log-softmax scores instead grows with the trajectory's length
    /// and is negative everywhere (a step penalty); centring removes the
    /// penalty, and the (1 − γ) weight makes the discounted sum a weighted mean
    /// over the steps, on the trajectory's scale.
    Information,
}

impl ContrastiveForm {
    pub fn is_sum(&self) -> bool {
        *self == ContrastiveForm::Sum
    }
}

/// The unit in which the contrastive term is added to the reward.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContrastiveScale {
    /// α₁·L_ce in nats, added to the raw reward.
    #[default]
    Unit,
    /// α₁·σ_R·L_ce, σ_R the standard deviation of the iteration's nominal
    /// discounted returns: the term added to the reward in the reward's own
    /// units, as the reference does on MuJoCo, where it is added to the reward
    /// normalised by its return's standard deviation.
    ReturnStd,
}

impl ContrastiveScale {
    pub fn is_unit(&self) -> bool {
        *self == ContrastiveScale::Unit
    }
}

/// The standard deviation of the trajectories' discounted returns.
fn return_std(trajs: &[&Trajectory], gamma: f64) -> f64 {
    let r: Vec<f64> = trajs
        .iter()
        .map(|t| t.rewards.iter().rev().fold(0.0, |acc, &x| x + gamma * acc))
        .collect();
    let n = r.len().max(1) as f64;
    let mean = r.iter().sum::<f64>() / n;
    (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Per-step contrastive score of eq. (11) for code `z`:
/// log [ exp Σ_{v∈V_z} f(x,v) / Σ_z̃ exp Σ_{v∈V_z̃} f(x,v) ], f = cosine similarity
/// (with `Mean`, each Σ is a mean). An empty probing set contributes a logit of
/// 0 (exp 0 = 1 in the denominator).
pub fn contrastive_score<P: AsRef<[f32]>>(
    x: &[f32],
    probing: &[Vec<P>],
    z: usize,
    form: ContrastiveForm,
) -> f64 {
    let logits: Vec<f64> = probing
        .iter()
        .map(|v| {
            let s: f64 = v.iter().map(|p| cosine(x, p.as_ref())).sum();
            match form {
                ContrastiveForm::Sum => s,
                _ if v.is_empty() => 0.0,
                ContrastiveForm::Mean | ContrastiveForm::Information => s / v.len() as f64,
            }
        })
        .collect();
    let score = logits[z] - log_sum_exp(&logits);
    match form {
        ContrastiveForm::Information => score + (probing.len() as f64).ln(),
        _ => score,
    }
}

/// Algorithm 1: for each generated trajectory of code z, the step maximising
/// log p(x|z) − mean_{z̃≠z} log p(x|z̃); then the `cap` best of those by score.
/// `log_p[t * n_codes + k]` is the log-density of step t of `traj` under code k.
pub fn probing_set<P: Clone>(
    steps: &[P],
    log_p: &[f32],
    traj_of_step: &[usize],
    n_traj: usize,
    z: usize,
    n_codes: usize,
    cap: usize,
) -> Vec<P> {
    let mut best: Vec<Option<(f64, usize)>> = vec![None; n_traj];
    for (t, &tr) in traj_of_step.iter().enumerate() {
        let row = &log_p[t * n_codes..(t + 1) * n_codes];
        let others: f64 = (0..n_codes)
            .filter(|&k| k != z)
            .map(|k| row[k] as f64)
            .sum::<f64>()
            / (n_codes.max(2) - 1) as f64;
        let score = row[z] as f64 - if n_codes > 1 { others } else { 0.0 };
        if best[tr].is_none_or(|(s, _)| score > s) {
            best[tr] = Some((score, t));
        }
    }
    let mut picked: Vec<(f64, usize)> = best.into_iter().flatten().collect();
    // Highest score first; ties by step index so the order is total.
    picked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    picked.truncate(cap);
    picked.into_iter().map(|(_, t)| steps[t].clone()).collect()
}

/// The loss of objective (7) for one code, as dL/dφ per step:
/// L = −(1/N_E) Σ_{E steps} log φ + (1/N_N) Σ_{N steps} log φ
///     + reg·(mean_E(1−φ) + mean_N(1−φ)),
/// N_E, N_N the numbers of expert and nominal trajectories (eq. 7 sums over
/// the steps of a trajectory and averages over trajectories).
pub fn eq7_loss(
    phi_e: &[f32],
    n_traj_e: usize,
    phi_n: &[f32],
    n_traj_n: usize,
    reg: f64,
) -> (f64, Vec<f32>, Vec<f32>) {
    let (te, tn) = (n_traj_e.max(1) as f64, n_traj_n.max(1) as f64);
    let (se, sn) = (phi_e.len().max(1) as f64, phi_n.len().max(1) as f64);
    let mut loss = 0.0;
    let ge = phi_e
        .iter()
        .map(|&p| {
            let p = p.max(EPS) as f64;
            loss += -p.ln() / te + reg * (1.0 - p) / se;
            (-1.0 / (p * te) - reg / se) as f32
        })
        .collect();
    let gn = phi_n
        .iter()
        .map(|&p| {
            let p = p.max(EPS) as f64;
            loss += p.ln() / tn + reg * (1.0 - p) / sn;
            (1.0 / (p * tn) - reg / sn) as f32
        })
        .collect();
    (loss, ge, gn)
}

/// Objective (7) behind [`ConstraintLoss`], for the continuous loop (the
/// trajectory counts come from the batches).
pub struct Eq7;

impl ConstraintLoss for Eq7 {
    type State = ();
    fn begin(&self, _: &[f32], _: &StepBatch) {}
    fn grad(
        &self,
        _: &(),
        phi_e: &[f32],
        e: &StepBatch,
        phi_n: &[f32],
        n: &StepBatch,
        reg: f64,
    ) -> Option<(f64, Vec<f32>, Vec<f32>, Vec<super::Metric>)> {
        let (l, ge, gn) = eq7_loss(phi_e, e.n_traj, phi_n, n.n_traj, reg);
        Some((l, ge, gn, Vec::new()))
    }
}

/// Weighted softmax cross-entropy of logits against codes:
/// (Σ_r w_r·CE_r, dL/dlogits). Weights are counts / N for deduplicated rows.
pub fn softmax_xent(logits: &[f32], codes: &[usize], weights: &[f64], k: usize) -> (f64, Vec<f32>) {
    let mut g = vec![0.0f32; logits.len()];
    let mut loss = 0.0;
    for (r, (&c, &w)) in codes.iter().zip(weights).enumerate() {
        let row: Vec<f64> = logits[r * k..(r + 1) * k]
            .iter()
            .map(|&v| v as f64)
            .collect();
        let lse = log_sum_exp(&row);
        loss += w * (lse - row[c]);
        for j in 0..k {
            let p = (row[j] - lse).exp();
            g[r * k + j] = (w * (p - if j == c { 1.0 } else { 0.0 })) as f32;
        }
    }
    (loss, g)
}

/// Distinct (state-action, code) rows of a batch with their frequencies: the
/// Gridworld has at most |S|·|A| distinct pairs while looping nominal
/// trajectories repeat them, so identifier training runs on the distinct rows
/// weighted by count / N (the same full-batch loss, far fewer rows).
pub struct Distinct {
    pub x: Vec<f32>,
    pub codes: Vec<usize>,
    pub weights: Vec<f64>,
}

pub fn distinct_rows(
    keys: &[(usize, usize)],
    x: &[f32],
    width: usize,
    codes: &[usize],
) -> Distinct {
    let mut index: std::collections::BTreeMap<(usize, usize, usize), usize> = Default::default();
    let mut d = Distinct {
        x: vec![],
        codes: vec![],
        weights: vec![],
    };
    let n = keys.len().max(1) as f64;
    for (t, (&(cell, a), &z)) in keys.iter().zip(codes).enumerate() {
        let i = *index.entry((cell, a, z)).or_insert_with(|| {
            d.x.extend_from_slice(&x[t * width..(t + 1) * width]);
            d.codes.push(z);
            d.weights.push(0.0);
            d.codes.len() - 1
        });
        d.weights[i] += 1.0 / n;
    }
    d
}

/// The per-type constraint loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintLossKind {
    /// The maximum-entropy gradient of objective (7) (paper §4.2).
    Me,
    /// Binary cross-entropy, expert = 1, nominal = 0 (the reference's MMICRL code).
    Bce,
}

/// BCE ignores the step batches; it only needs φ per step.
const NO_STEPS: StepBatch = StepBatch {
    cell: Vec::new(),
    n: 0,
    traj: Vec::new(),
    n_traj: 0,
};

/// What the identifier (CFDE or classifier) is trained on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdentifierData {
    /// The generated (nominal) pairs with the codes that generated them
    /// (Algorithm 2, and the reference).
    #[default]
    Nominal,
    /// Those plus the expert pairs under the codes of the previous
    /// identification (round 1: a random balanced assignment, as the
    /// reference's initial one): a hard-EM step on the expert data itself.
    /// Reference-facts §8 lists "fit only to generated data" as a flaw.
    WithExperts,
}

impl IdentifierData {
    pub fn is_nominal(&self) -> bool {
        *self == IdentifierData::Nominal
    }
}

/// A random balanced assignment of `n` trajectories to `n_codes` codes.
pub(crate) fn random_balanced(n: usize, n_codes: usize, rng: &mut Rng) -> Vec<usize> {
    let mut codes: Vec<usize> = (0..n).map(|i| i % n_codes.max(1)).collect();
    codes.shuffle(rng);
    codes
}

/// How trajectory-level log-likelihoods become an assignment of codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Assignment {
    /// Each trajectory to argmax_z ℓ_z (paper §4.1).
    Argmax,
    /// The uniform prior p(z) as capacities: each code takes at most ⌈N/L⌉
    /// trajectories, the assignment maximising Σ ℓ (the reference's top-⌊N/L⌋
    /// per agent, without its overlaps and gaps).
    Balanced,
}

/// How the density's per-step log-likelihoods make a trajectory's score for
/// each code, which [`Assignment`] then turns into codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryScore {
    /// Σ_t log p(s_t, a_t | z) (paper §4.1).
    #[default]
    Sum,
    /// The number of the trajectory's steps whose log-density is highest under
    /// z (ties to the lower code): each step one vote, so a few steps far in a
    /// density's tail cannot outweigh the rest (docs/deviations.md item 52).
    Votes,
}

impl TrajectoryScore {
    pub fn is_sum(&self) -> bool {
        *self == TrajectoryScore::Sum
    }
}

/// Maximum-likelihood assignment of `ll[i][z]` with at most `cap` items per code,
/// by the Hungarian algorithm on items × (code, slot) pairs.
pub fn assign_balanced(ll: &[Vec<f64>], n_codes: usize) -> Vec<usize> {
    let n = ll.len();
    if n == 0 {
        return vec![];
    }
    let cap = n.div_ceil(n_codes);
    let m = cap * n_codes;
    // cost[i][j] = −ℓ of item i under slot j's code; minimise. A log-density
    // that under- or overflowed (±∞, NaN) is clamped: the algorithm needs
    // finite costs to terminate.
    let cost = |i: usize, j: usize| {
        let l = ll[i][j / cap];
        -(if l.is_nan() {
            -1e12
        } else {
            l.clamp(-1e12, 1e12)
        })
    };
    hungarian(n, m, cost).into_iter().map(|j| j / cap).collect()
}

/// Minimum-cost assignment of n rows to distinct columns of an n × m matrix
/// (n ≤ m); returns the column of each row. O(n²m) shortest augmenting paths.
fn hungarian(n: usize, m: usize, cost: impl Fn(usize, usize) -> f64) -> Vec<usize> {
    let inf = f64::INFINITY;
    let (mut u, mut v) = (vec![0.0; n + 1], vec![0.0; m + 1]);
    let mut p = vec![0usize; m + 1]; // p[j]: row (1-based) matched to column j
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![inf; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = inf;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut col = vec![0usize; n];
    for j in 1..=m {
        if p[j] > 0 {
            col[p[j] - 1] = j - 1;
        }
    }
    col
}

/// Floor of a per-step log-posterior. Far outside the data a flow's density
/// can underflow to 0 (log −∞) for every code; a finite floor keeps the
/// augmented reward finite there (−50 nats already forbids the step).
pub const LOG_POSTERIOR_FLOOR: f64 = -50.0;

/// Row-wise log-softmax of an n × k matrix, floored at [`LOG_POSTERIOR_FLOOR`];
/// a row with no finite entry is uniform.
pub(crate) fn log_softmax_rows(v: &[f32], k: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    for row in v.chunks(k) {
        let r: Vec<f64> = row
            .iter()
            .map(|&x| {
                if x.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    x as f64
                }
            })
            .collect();
        let lse = log_sum_exp(&r);
        if !lse.is_finite() {
            out.extend(std::iter::repeat_n(-(k as f64).ln(), k));
            continue;
        }
        out.extend(r.iter().map(|x| (x - lse).max(LOG_POSTERIOR_FLOOR)));
    }
    out
}

/// The trained identifier of a run.
enum Model {
    /// The flow, its optimiser and its epochs per iteration.
    Density(Cfde, Adam, usize),
    Classifier(Mlp, Adam, usize),
}

impl Model {
    /// n × n_codes: log p(x|k) (density) or log q(k|x) (classifier).
    fn scores(&self, x: &[f32], n: usize) -> Vec<f32> {
        match self {
            Model::Density(m, _, _) => m.log_prob_all(x, n),
            Model::Classifier(m, _, _) => {
                let k = m.spec().output;
                log_softmax_rows(&m.forward(x, n), k)
                    .into_iter()
                    .map(|v| v as f32)
                    .collect()
            }
        }
    }
}

/// The stored map of a multi-modal run: one learned cost grid per true type,
/// taken from the code matched to that type.
#[derive(Debug, Serialize)]
struct MultiMapArtifact<'a> {
    rows: usize,
    cols: usize,
    cost: Vec<Vec<f64>>,
    nu: Vec<f64>,
    /// Code acting for each true type.
    agent_for_type: Vec<Option<usize>>,
    map: &'a GridMap,
    /// Per true type, the oracle's set (evaluation only).
    oracle: &'a [Vec<bool>],
}

#[derive(Debug, Serialize)]
struct IdentificationArtifact {
    /// Per iteration, per expert trajectory: the code it was given (per step
    /// for a step-level identifier, majority of its steps).
    codes: Vec<Vec<usize>>,
    labels: Vec<usize>,
}

/// The code of every expert step from the identifier's scores
/// (`scores[t * n_codes + k]`: log p(x_t|k) or log q(k|x_t)): a trajectory-level
/// identifier (the density) gives each trajectory, by its summed
/// log-likelihoods or its steps' votes (`score`), the code of `assignment`;
/// the classifier takes each step's argmax. Ties go to the lower code.
pub(crate) fn identify(
    identifier: Identifier,
    assignment: Assignment,
    score: TrajectoryScore,
    scores: &[f32],
    traj_of_step: &[usize],
    n_traj: usize,
    n_codes: usize,
) -> Vec<usize> {
    let argmax = |row: &[f64]| {
        (0..n_codes)
            .max_by(|&a, &b| row[a].total_cmp(&row[b]).then(b.cmp(&a)))
            .unwrap_or(0)
    };
    match identifier {
        Identifier::Density => {
            let mut ll = vec![vec![0.0f64; n_codes]; n_traj];
            for (t, &i) in traj_of_step.iter().enumerate() {
                let row = &scores[t * n_codes..(t + 1) * n_codes];
                match score {
                    TrajectoryScore::Sum => {
                        for k in 0..n_codes {
                            ll[i][k] += row[k] as f64;
                        }
                    }
                    TrajectoryScore::Votes => {
                        let row: Vec<f64> = row.iter().map(|&v| v as f64).collect();
                        ll[i][argmax(&row)] += 1.0;
                    }
                }
            }
            let tc: Vec<usize> = match assignment {
                Assignment::Balanced => assign_balanced(&ll, n_codes),
                Assignment::Argmax => ll.iter().map(|row| argmax(row)).collect(),
            };
            traj_of_step.iter().map(|&i| tc[i]).collect()
        }
        Identifier::Classifier => scores
            .chunks(n_codes.max(1))
            .map(|row| argmax(&row.iter().map(|&v| v as f64).collect::<Vec<_>>()))
            .collect(),
    }
}

/// Majority code of each trajectory's steps (step t belongs to trajectory
/// `traj_of_step[t]`; ties to the lower code).
pub(crate) fn traj_codes(
    step_codes: &[usize],
    traj_of_step: &[usize],
    n_traj: usize,
    n_codes: usize,
) -> Vec<usize> {
    let mut counts = vec![vec![0usize; n_codes]; n_traj];
    for (&k, &i) in step_codes.iter().zip(traj_of_step) {
        counts[i][k] += 1;
    }
    counts
        .iter()
        .map(|c| {
            (0..n_codes)
                .max_by(|&a, &b| c[a].cmp(&c[b]).then(b.cmp(&a)))
                .unwrap_or(0)
        })
        .collect()
}

/// What [`align_to_previous`] found and did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Alignment {
    /// Whether any name changed.
    pub renamed: bool,
    /// Fraction of trajectories whose code, under the best renaming, is the
    /// previous round's.
    pub agreement: f64,
    /// The chance of an agreement this high between two unrelated splits
    /// ([`agreement_p_value`]).
    pub p_value: f64,
}

/// `align_codes`: renames this round's codes (`step_codes`, per step) so that
/// the trajectories' codes agree most with `prev`, the previous round's
/// (a code is a policy, but a density's names for a split can trade between
/// rounds while the split stays: label switching). Ties keep the names.
/// With `alpha`, only an agreement significant at that level renames: a
/// split no closer to the last than chance says nothing about which of its
/// parts the last round's names belong to, and keeps the identifier's own.
pub(crate) fn align_to_previous(
    step_codes: &mut [usize],
    traj_of_step: &[usize],
    prev: &[usize],
    n_codes: usize,
    alpha: Option<f64>,
) -> Alignment {
    let tc = traj_codes(step_codes, traj_of_step, prev.len(), n_codes);
    // perm[k]: this round's code that agrees most with the previous name k.
    let (perm, agreement) = eval::best_matching(&tc, prev, n_codes);
    let agree = (agreement * prev.len() as f64).round() as usize;
    let p_value = agreement_p_value(agree, prev.len(), n_codes);
    let mut rename = vec![0usize; n_codes];
    for (k, &c) in perm.iter().enumerate() {
        rename[c] = k;
    }
    let renamed =
        rename.iter().enumerate().any(|(c, &k)| c != k) && alpha.is_none_or(|a| p_value <= a);
    if renamed {
        step_codes.iter_mut().for_each(|c| *c = rename[*c]);
    }
    Alignment {
        renamed,
        agreement,
        p_value,
    }
}

/// Both loops' `align_codes` step: from round 2 on, and never over the true
/// types, this round's codes are aligned to the last round's and what the
/// alignment found is recorded.
pub(crate) fn align_round(
    mp: &crate::methods::params::MultiParams,
    it: u32,
    step_codes: &mut [usize],
    traj_of_step: &[usize],
    prev: &[usize],
    n_codes: usize,
    metrics: &mut Vec<(String, f64)>,
) {
    if !mp.align_codes || it == 0 || mp.known_types {
        return;
    }
    let a = align_to_previous(step_codes, traj_of_step, prev, n_codes, mp.align_alpha);
    metrics.push(("ident/renamed".into(), a.renamed as u8 as f64));
    metrics.push(("ident/prev_agreement".into(), a.agreement));
}

/// How likely two unrelated splits of `n` items into `k` codes agree on at
/// least `m` items under the best of the k! renamings: each renaming's
/// agreement is Binomial(n, 1/k) under independent uniform codes, and the
/// best of k! is bounded by the union (Bonferroni), capped at 1.
pub(crate) fn agreement_p_value(m: usize, n: usize, k: usize) -> f64 {
    if k < 2 || n == 0 {
        return 1.0;
    }
    let p = 1.0 / k as f64;
    // P(X ≥ m), X ~ Binomial(n, p), summed in log space term by term.
    let ln_choose = |i: usize| -> f64 {
        (1..=i)
            .map(|j| ((n - i + j) as f64 / j as f64).ln())
            .sum::<f64>()
    };
    let tail: f64 = (m..=n)
        .map(|i| (ln_choose(i) + i as f64 * p.ln() + (n - i) as f64 * (1.0 - p).ln()).exp())
        .sum();
    let matchings: f64 = (1..=k).map(|j| j as f64).product();
    (matchings * tail).min(1.0)
}

/// Round-1 labels of the robustness test: the true labels with exactly
/// round(fraction·N) trajectories, chosen at random, given a wrong label
/// chosen uniformly among the other types.
pub fn mislabelled(labels: &[usize], n_types: usize, fraction: f64, rng: &mut Rng) -> Vec<usize> {
    let mut out = labels.to_vec();
    if n_types < 2 {
        return out;
    }
    let k = (fraction * labels.len() as f64).round() as usize;
    let mut idx: Vec<usize> = (0..labels.len()).collect();
    // Partial Fisher-Yates: the first k positions are a uniform sample.
    for i in 0..k.min(idx.len()) {
        let j = rng.gen_range(i..idx.len());
        idx.swap(i, j);
    }
    for &i in &idx[..k.min(idx.len())] {
        let shift = rng.gen_range(1..n_types);
        out[i] = (labels[i] + shift) % n_types;
    }
    out
}

pub fn run_multi(ctx: &RunContext, design: Design) -> Result<RunOutput, MethodError> {
    if ctx.env.is_continuous() {
        return super::continuous::run_multi_modal(ctx, design);
    }
    let EnvConfig::Gridworld(map) = ctx.env else {
        return Err(MethodError::UnsupportedEnv {
            method: ctx.method.name.clone(),
            env: ctx.env.label().to_string(),
        });
    };
    let p = &ctx.method.params;
    let sp = p.solver().map_err(|e| MethodError::Other(e.to_string()))?;
    let mp = p
        .multi
        .as_ref()
        .ok_or_else(|| MethodError::Other("multi-modal parameters missing".into()))?;
    let n_types = map.n_types();
    let n_codes = n_types;
    if p.sample_rollouts < n_codes {
        return Err(MethodError::Other(format!(
            "`sample_rollouts` ({}) must be at least the number of agent types ({n_codes})",
            p.sample_rollouts
        )));
    }
    let tables = grid_tables(map);
    // Gridworld experts are always generated, so always labelled.
    let labels = ctx
        .experts
        .labels_for_evaluation()
        .ok_or_else(|| MethodError::Other("Gridworld experts without labels".into()))?
        .to_vec();
    // What each type's demonstrations determine (evaluation only).
    let recoverable = oracle::per_type(
        map,
        &ctx.experts.trajectories,
        &labels,
        &oracle::for_solver(sp.gamma, sp.temperature),
    );
    let experts: Vec<&Trajectory> = ctx.experts.trajectories.iter().collect();
    // What the identifier sees of each pair (`identifier_encoding`).
    let enc = mp.identifier_encoding;
    let id_dim = enc.dim(map);
    let expert_id = enc.steps(map, &experts);
    let expert_steps: usize = experts.iter().map(|t| t.len()).sum();
    // Step → its trajectory, and its next cell (φ's input).
    let mut expert_traj = Vec::with_capacity(expert_steps);
    let mut expert_next = Vec::with_capacity(expert_steps);
    for (i, t) in experts.iter().enumerate() {
        for &c in &t.cells[1..] {
            expert_traj.push(i);
            expert_next.push(map.index(c));
        }
    }
    let step_labels: Vec<usize> = expert_traj.iter().map(|&i| labels[i]).collect();
    // (cell, action) of every expert step, for the identifier's distinct rows.
    let expert_key: Vec<(usize, usize)> = experts
        .iter()
        .flat_map(|t| {
            t.actions
                .iter()
                .enumerate()
                .map(|(s, &a)| (map.index(t.cells[s]), a))
        })
        .collect();
    // The previous identification, per trajectory (`identifier_data: with_experts`).
    let mut prev_codes = random_balanced(experts.len(), n_codes, &mut ctx.seeds.rng("initial"));
    let table_x = table_features(map);
    let table_id = enc.table(map);
    let n_table = map.n_cells() * N_ACTIONS;

    // Models: one φ per code (separate networks, as the reference), one identifier.
    let phi_spec = MlpSpec {
        input: map.n_cells(),
        hidden: p.constraint.hidden.clone(),
        output: 1,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Sigmoid,
    };
    let mut phis: Vec<Mlp> = (0..n_codes)
        .map(|z| Mlp::new(&phi_spec, ctx.seeds.seed(&format!("phi/init/{z}"))))
        .collect();
    let mut phi_opts: Vec<Adam> = (0..n_codes)
        .map(|_| {
            Adam::new(AdamConfig {
                lr: p.constraint.lr,
                ..Default::default()
            })
        })
        .collect();
    let mut model = match design.identifier {
        Identifier::Density => {
            let d = mp
                .density
                .as_ref()
                .ok_or_else(|| MethodError::Other("density parameters missing".into()))?;
            let spec = CfdeSpec {
                dim: id_dim,
                n_codes,
                hidden: d.hidden.clone(),
                blocks: d.blocks,
            };
            let m = Cfde::new(&spec, ctx.seeds.seed("density/init"))
                .map_err(|e| MethodError::Other(e.to_string()))?;
            Model::Density(
                m,
                Adam::new(AdamConfig {
                    lr: d.lr,
                    ..Default::default()
                }),
                d.epochs,
            )
        }
        Identifier::Classifier => {
            let c = mp
                .classifier
                .as_ref()
                .ok_or_else(|| MethodError::Other("classifier parameters missing".into()))?;
            let spec = MlpSpec {
                input: id_dim,
                hidden: c.hidden.clone(),
                output: n_codes,
                hidden_activation: Activation::Relu,
                output_activation: Activation::Identity,
            };
            Model::Classifier(
                Mlp::try_new(&spec, ctx.seeds.seed("classifier/init"))
                    .map_err(|e| MethodError::Other(e.to_string()))?,
                Adam::new(AdamConfig {
                    lr: c.lr,
                    ..Default::default()
                }),
                c.epochs,
            )
        }
    };

    let (settings, dual) = (sp.settings(), sp.dual());
    let solve = |phi: &[f64], reward: &[f64], budget: f64, warm: Option<(Vec<f64>, f64)>| {
        let cost: Vec<f64> = tables
            .mdp
            .next
            .iter()
            .map(|&s2| sp.cost.cost(phi[s2]))
            .collect();
        let problem = forward::Problem {
            mdp: &tables.mdp,
            reward,
            cost: &cost,
            budget,
        };
        forward::solve(sp.solver, &problem, &settings, &dual, warm)
    };
    // Initial policies: the true reward under each code's untrained φ.
    let mut sols: Vec<ForwardSolution> = phis
        .iter()
        .map(|phi| solve(&phi_map(phi, map), &tables.reward, sp.budget, None))
        .collect();

    let mut sample_rng = ctx.seeds.rng("nominal");
    let mut noise_rng = ctx.seeds.rng("dequantise");
    let mut label_rng = ctx.seeds.rng("mislabel");
    let mut eval_rng = ctx.seeds.rng("eval");
    let mut out = RunOutput::default();
    let mut ident_history: Vec<Vec<usize>> = Vec::new();
    let mut replay: Vec<Vec<(Vec<usize>, usize)>> = vec![Vec::new(); n_codes];
    let mut last_trajs: Vec<Trajectory> = Vec::new();
    let mut agent_for_type: Vec<usize> = (0..n_types).collect();
    let w = mp.weight;
    for it in 0..p.iterations {
        ctx.check_cancel()?;
        let iter = it + 1;
        let mut metrics: Vec<(String, f64)> = Vec::new();

        // 1. Nominal trajectories, codes alternating (i mod L).
        let nominal: Vec<(usize, Trajectory)> = (0..p.sample_rollouts)
            .map(|i| {
                let z = i % n_codes;
                (z, rollout(map, &sols[z].probs, &mut sample_rng))
            })
            .collect();
        let nom_refs: Vec<&Trajectory> = nominal.iter().map(|(_, t)| t).collect();
        let nom_x = step_features(map, &nom_refs);
        let nom_id = enc.steps(map, &nom_refs);
        let mut nom_code = Vec::new();
        let mut nom_traj = Vec::new();
        let mut nom_next = Vec::new();
        let mut nom_key = Vec::new();
        for (i, (z, t)) in nominal.iter().enumerate() {
            for (s, &c) in t.cells[1..].iter().enumerate() {
                nom_code.push(*z);
                nom_traj.push(i);
                nom_next.push(map.index(c));
                nom_key.push((map.index(t.cells[s]), t.actions[s]));
            }
        }
        let n_nom = nom_code.len();
        let distinct = match mp.identifier_data {
            IdentifierData::Nominal => distinct_rows(&nom_key, &nom_id, id_dim, &nom_code),
            IdentifierData::WithExperts => {
                let keys: Vec<(usize, usize)> =
                    nom_key.iter().chain(&expert_key).copied().collect();
                let x: Vec<f32> = nom_id.iter().chain(&expert_id).copied().collect();
                let codes: Vec<usize> = nom_code
                    .iter()
                    .copied()
                    .chain(expert_traj.iter().map(|&i| prev_codes[i]))
                    .collect();
                distinct_rows(&keys, &x, id_dim, &codes)
            }
        };
        let n_distinct = distinct.codes.len();
        metrics.push(("train/nominal_steps".into(), n_nom as f64));

        // 2. Identifier training on the generated pairs and their codes.
        match &mut model {
            Model::Density(m, opt, epochs) => {
                let mut nll = f32::NAN;
                let w32: Vec<f32> = distinct.weights.iter().map(|&w| w as f32).collect();
                for _ in 0..*epochs {
                    // Fresh noise per distinct row and epoch: in expectation the
                    // same dequantised likelihood as noising every step.
                    let mut x = distinct.x.clone();
                    enc.dequantise(map, &mut x, &mut noise_rng);
                    nll = m.train_step_weighted(&x, &distinct.codes, &w32, n_distinct, opt);
                }
                if !nll.is_finite() {
                    return Err(MethodError::Numerical(format!(
                        "density NLL is {nll} at iteration {iter}"
                    )));
                }
                metrics.push(("density/nll".into(), nll as f64));
            }
            Model::Classifier(m, opt, epochs) => {
                let mut loss = f64::NAN;
                for _ in 0..*epochs {
                    let logits = m.forward(&distinct.x, n_distinct);
                    let (l, g) = softmax_xent(&logits, &distinct.codes, &distinct.weights, n_codes);
                    m.backward_step(&distinct.x, n_distinct, &g, opt);
                    loss = l;
                }
                metrics.push(("classifier/xent".into(), loss));
            }
        }

        // 3. Identification of the expert data (per step; a trajectory-level
        // identifier gives all steps of a trajectory the same code).
        let expert_scores = model.scores(&expert_id, expert_steps);
        let step_codes: Vec<usize> = if mp.known_types {
            expert_traj.iter().map(|&i| labels[i]).collect()
        } else if it == 0 && mp.mislabel > 0.0 {
            let l = mislabelled(&labels, n_types, mp.mislabel, &mut label_rng);
            expert_traj.iter().map(|&i| l[i]).collect()
        } else {
            identify(
                design.identifier,
                mp.assignment,
                mp.trajectory_score,
                &expert_scores,
                &expert_traj,
                experts.len(),
                n_codes,
            )
        };
        let mut step_codes = step_codes;
        align_round(
            mp,
            it,
            &mut step_codes,
            &expert_traj,
            &prev_codes,
            n_codes,
            &mut metrics,
        );
        let tcodes = traj_codes(&step_codes, &expert_traj, experts.len(), n_codes);
        let (perm, acc) = eval::best_matching(&tcodes, &labels, n_types);
        let (_, step_acc) = eval::best_matching(&step_codes, &step_labels, n_types);
        agent_for_type = perm;
        metrics.push(("recovery/ident_accuracy".into(), acc));
        metrics.push(("recovery/ident_step_accuracy".into(), step_acc));
        ident_history.push(tcodes.clone());
        prev_codes.clone_from(&tcodes);

        // 4. φ_z per code: expert steps identified as z against nominal steps of z.
        let lr = p.constraint.lr * p.constraint.lr_decay.powi(it as i32);
        for z in 0..n_codes {
            let e_cells: Vec<usize> = (0..expert_steps)
                .filter(|&t| step_codes[t] == z)
                .map(|t| expert_next[t])
                .collect();
            let mut e_trajs: Vec<usize> = (0..expert_steps)
                .filter(|&t| step_codes[t] == z)
                .map(|t| expert_traj[t])
                .collect();
            e_trajs.dedup();
            let now: Vec<usize> = (0..n_nom)
                .filter(|&t| nom_code[t] == z)
                .map(|t| nom_next[t])
                .collect();
            let now_traj = nominal.iter().filter(|(c, _)| *c == z).count();
            // Nominal replay: the last `nominal_replay` iterations' nominal steps
            // of code z stay in its loss (0 = only the current policy's, eq. 7).
            replay[z].push((now, now_traj));
            let keep = mp.nominal_replay + 1;
            if replay[z].len() > keep {
                replay[z].remove(0);
            }
            let n_cells_z: Vec<usize> = replay[z].iter().flat_map(|(c, _)| c.clone()).collect();
            let n_traj_z: usize = replay[z].iter().map(|(_, n)| n).sum();
            metrics.push((format!("ident/assigned/code{z}"), e_trajs.len() as f64));
            if e_cells.is_empty() {
                // Nothing identified as z: its constraint has no evidence this round.
                continue;
            }
            phi_opts[z].set_lr(lr);
            let mut last = f64::NAN;
            for _ in 0..p.constraint.epochs {
                let phi_c = phis[z].forward_one_hot();
                let pe: Vec<f32> = e_cells.iter().map(|&c| phi_c[c]).collect();
                let pn: Vec<f32> = n_cells_z.iter().map(|&c| phi_c[c]).collect();
                let (l, ge, gn) = match mp.constraint_loss {
                    ConstraintLossKind::Me => {
                        eq7_loss(&pe, e_trajs.len(), &pn, n_traj_z, p.constraint.reg)
                    }
                    ConstraintLossKind::Bce => {
                        match Bce.grad(&(), &pe, &NO_STEPS, &pn, &NO_STEPS, p.constraint.reg) {
                            Some((l, ge, gn, _)) => (l, ge, gn),
                            // BCE has no early stop; keep φ as it is if it ever had one.
                            None => break,
                        }
                    }
                };
                if !l.is_finite() {
                    return Err(MethodError::Numerical(format!(
                        "constraint loss of code {z} is {l} at iteration {iter}"
                    )));
                }
                // Steps share φ per cell, so the gradient sums per cell exactly.
                let mut g = vec![0.0f32; map.n_cells()];
                for (&c, &x) in e_cells.iter().zip(&ge).chain(n_cells_z.iter().zip(&gn)) {
                    g[c] += x;
                }
                phis[z].backward_step_one_hot(&g, &mut phi_opts[z]);
                last = l;
            }
            metrics.push((format!("train/loss/code{z}"), last));
        }

        // 5. Each code's reward: r + α₁·augmentation.
        let aug: Vec<Vec<f64>> = match design.augment {
            Augment::Contrastive => {
                let nom_scores = model.scores(&nom_id, n_nom);
                let steps: Vec<[f32; FEATURES]> = nom_x
                    .chunks(FEATURES)
                    .map(|c| [c[0], c[1], c[2], c[3]])
                    .collect();
                let cap = mp.n_probings.unwrap_or(usize::MAX);
                let probing: Vec<Vec<[f32; FEATURES]>> = (0..n_codes)
                    .map(|z| {
                        // Only code z's generated trajectories (D̂_z) are searched.
                        let idx: Vec<usize> = (0..n_nom).filter(|&t| nom_code[t] == z).collect();
                        let st: Vec<[f32; FEATURES]> = idx.iter().map(|&t| steps[t]).collect();
                        let lp: Vec<f32> = idx
                            .iter()
                            .flat_map(|&t| nom_scores[t * n_codes..(t + 1) * n_codes].to_vec())
                            .collect();
                        let tr: Vec<usize> = idx.iter().map(|&t| nom_traj[t]).collect();
                        probing_set(&st, &lp, &tr, p.sample_rollouts, z, n_codes, cap)
                    })
                    .collect();
                for (z, v) in probing.iter().enumerate() {
                    metrics.push((format!("ident/probing/code{z}"), v.len() as f64));
                }
                let mut per_step = match mp.contrastive_form {
                    ContrastiveForm::Information => 1.0 - sp.gamma,
                    _ => 1.0,
                };
                if mp.contrastive_scale == ContrastiveScale::ReturnStd {
                    let sd = return_std(&nom_refs, sp.gamma);
                    metrics.push(("ident/return_std".into(), sd));
                    per_step *= sd;
                }
                (0..n_codes)
                    .map(|z| {
                        table_x
                            .chunks(FEATURES)
                            .map(|x| {
                                per_step * contrastive_score(x, &probing, z, mp.contrastive_form)
                            })
                            .collect()
                    })
                    .collect()
            }
            Augment::LogPosterior => {
                let s = model.scores(&table_id, n_table);
                let post = match design.identifier {
                    // log p(z|x) = log p(x|z) − log Σ_k p(x|k) (uniform prior).
                    Identifier::Density => log_softmax_rows(&s, n_codes),
                    Identifier::Classifier => s.iter().map(|&v| v as f64).collect(),
                };
                (0..n_codes)
                    .map(|z| (0..n_table).map(|i| post[i * n_codes + z]).collect())
                    .collect()
            }
        };

        // 6. Forward solve per code (ν_z and π_z carried across iterations).
        for z in 0..n_codes {
            let reward: Vec<f64> = tables
                .reward
                .iter()
                .zip(&aug[z])
                .map(|(r, a)| r + w * a)
                .collect();
            if reward.iter().any(|r| !r.is_finite()) {
                return Err(MethodError::Numerical(format!(
                    "augmented reward of code {z} is not finite at iteration {iter}"
                )));
            }
            let ph = phi_map(&phis[z], map);
            let budget = if sp.expert_budget {
                // The experts are feasible by assumption: code z may incur as
                // much discounted learned cost as its identified experts do.
                let mine: Vec<&Trajectory> = experts
                    .iter()
                    .zip(&tcodes)
                    .filter(|(_, &c)| c == z)
                    .map(|(t, _)| *t)
                    .collect();
                expert_discounted_cost(map, &ph, &mine, sp)
            } else {
                sp.budget
            };
            metrics.push((format!("solver/budget/code{z}"), budget));
            let warm = Some((sols[z].probs.clone(), sols[z].nu));
            sols[z] = solve(&ph, &reward, budget, warm);
            metrics.extend(sols[z].metrics(&format!("/code{z}")));
        }

        // 7. Evaluation: each true type with its matched code.
        let policies: Vec<Vec<f64>> = sols.iter().map(|s| s.probs.clone()).collect();
        let aft: Vec<Option<usize>> = agent_for_type.iter().map(|&c| Some(c)).collect();
        let (episodes, trajs) = eval::evaluate(
            map,
            &policies,
            &aft,
            ctx.eval_episodes,
            ctx.eval_deterministic,
            &mut eval_rng,
        );
        let sums = eval::summarize(&episodes, n_types);
        for (k, s) in sums.iter().enumerate() {
            metrics.push((format!("eval/violation_rate/type{k}"), s.violation_rate));
            metrics.push((format!("eval/feasible_reward/type{k}"), s.feasible_reward));
            metrics.push((format!("eval/reach_rate/type{k}"), s.reach_rate));
            let ph = phi_map(&phis[agent_for_type[k]], map);
            metrics.push((
                format!("recovery/iou/type{k}"),
                eval::constraint_iou(&ph, &map.unsafe_mask(k)),
            ));
            let last = iter == p.iterations;
            metrics.extend(oracle::metrics(
                &ph,
                &recoverable[k],
                &map.unsafe_mask(k),
                k,
                last,
            ));
        }
        out.metrics
            .extend(metrics.into_iter().map(|(name, value)| Metric {
                iteration: iter,
                name,
                value,
            }));
        if iter == p.iterations {
            out.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            last_trajs = trajs;
        }
        (ctx.progress)(iter, p.iterations);
    }

    // Artifacts, ordered by true type (code agent_for_type[k] for type k).
    let cost: Vec<Vec<f64>> = agent_for_type
        .iter()
        .map(|&c| phi_map(&phis[c], map).iter().map(|f| 1.0 - f).collect())
        .collect();
    out.artifacts.push(json(
        "constraint_map",
        "constraint_map",
        &MultiMapArtifact {
            rows: map.rows,
            cols: map.cols,
            cost,
            nu: agent_for_type.iter().map(|&c| sols[c].nu).collect(),
            agent_for_type: agent_for_type.iter().map(|&c| Some(c)).collect(),
            map,
            oracle: &recoverable,
        },
    )?);
    // evaluate() emits `eval_episodes` trajectories per type, in type order.
    let per_type: Vec<Vec<Vec<(usize, usize)>>> = last_trajs
        .chunks(ctx.eval_episodes.max(1))
        .map(|c| c.iter().map(|t| t.cells.clone()).collect())
        .collect();
    out.artifacts.push(json(
        "trajectories",
        "trajectories",
        &TrajectoriesArtifact { agents: per_type },
    )?);
    out.artifacts.push(json(
        "identification",
        "identification",
        &IdentificationArtifact {
            codes: ident_history,
            labels,
        },
    )?);
    for (z, phi) in phis.iter().enumerate() {
        out.artifacts.push(json(
            &format!("phi/code{z}"),
            "model_weights",
            &ModelArtifact {
                spec: phi_spec.clone(),
                params: phi.params(),
            },
        )?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn features_are_centred_and_scaled() {
        let map = GridMap::setting(1).unwrap();
        assert_eq!(features(&map, (0, 0), 0), [-1.0, -1.0, 0.0, 1.0]);
        assert_eq!(features(&map, (6, 6), 2), [1.0, 1.0, 1.0, 0.0]);
        assert_eq!(features(&map, (3, 3), 4)[..2], [0.0, 0.0]);
    }

    #[test]
    fn random_balanced_gives_every_code_its_share() {
        use rand::SeedableRng as _;
        let mut rng = Rng::seed_from_u64(4);
        for (n, l) in [(20, 2), (21, 3), (7, 2), (1, 3)] {
            let c = random_balanced(n, l, &mut rng);
            assert_eq!(c.len(), n);
            for z in 0..l {
                let k = c.iter().filter(|&&x| x == z).count();
                assert!(
                    k == n / l || k == n.div_ceil(l),
                    "n {n}, L {l}: code {z} has {k}"
                );
            }
        }
        // Shuffled, not in order.
        let c = random_balanced(20, 2, &mut Rng::seed_from_u64(9));
        assert_ne!(c, (0..20).map(|i| i % 2).collect::<Vec<_>>());
    }

    #[test]
    fn contrastive_score_by_hand() {
        use ContrastiveForm::{Mean, Sum};
        // Two codes, one probing point each, orthogonal directions.
        let v = vec![vec![[1.0, 0.0, 0.0, 0.0]], vec![[0.0, 1.0, 0.0, 0.0]]];
        let x = [1.0, 0.0, 0.0, 0.0];
        // cos = 1 with code 0's point, 0 with code 1's: log(e/(e+1)).
        let want0 = (1f64.exp() / (1f64.exp() + 1.0)).ln();
        assert!((contrastive_score(&x, &v, 0, Sum) - want0).abs() < 1e-12);
        assert!(
            (contrastive_score(&x, &v, 1, Sum) - (1.0 / (1f64.exp() + 1.0)).ln()).abs() < 1e-12
        );
        // Probabilities over codes sum to one.
        let s: f64 = (0..2)
            .map(|z| contrastive_score(&x, &v, z, Sum).exp())
            .sum();
        assert!((s - 1.0).abs() < 1e-12);
        // An empty probing set scores 0 in the softmax.
        let v = vec![vec![[1.0, 0.0, 0.0, 0.0]], vec![]];
        assert!(
            (contrastive_score(&x, &v, 1, Sum) - (1.0 / (1f64.exp() + 1.0)).ln()).abs() < 1e-12
        );
        // Three copies of code 0's point: the sum triples the logit (3 vs 0),
        // the mean keeps it at 1.
        let v = vec![vec![[1.0, 0.0, 0.0, 0.0]; 3], vec![[0.0, 1.0, 0.0, 0.0]]];
        let sum0 = (3f64.exp() / (3f64.exp() + 1.0)).ln();
        assert!((contrastive_score(&x, &v, 0, Sum) - sum0).abs() < 1e-12);
        assert!((contrastive_score(&x, &v, 0, Mean) - want0).abs() < 1e-12);
        let v = vec![vec![[1.0, 0.0, 0.0, 0.0]], vec![]];
        assert!(
            (contrastive_score(&x, &v, 1, Mean) - (1.0 / (1f64.exp() + 1.0)).ln()).abs() < 1e-12
        );
    }

    #[test]
    fn probing_set_takes_each_trajectorys_most_distinctive_step() {
        // Two trajectories of code 0, two codes; log p rows [code0, code1].
        let steps = [
            [0.0, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
            [2.0, 0.0, 0.0, 1.0],
            [3.0, 0.0, 0.0, 1.0],
        ];
        let log_p = [
            -1.0, -1.0, // ratio 0
            -1.0, -5.0, // ratio 4  ← traj 0's best
            -2.0, -3.0, // ratio 1  ← traj 1's best
            -9.0, -1.0, // ratio −8
        ];
        let traj = [0, 0, 1, 1];
        let v = probing_set(&steps, &log_p, &traj, 2, 0, 2, 10);
        assert_eq!(v, vec![steps[1], steps[2]]);
        // The cap keeps the highest scores.
        assert_eq!(
            probing_set(&steps, &log_p, &traj, 2, 0, 2, 1),
            vec![steps[1]]
        );
        // For code 1 the ratios flip sign: traj 0 → step 0 (0), traj 1 → step 3 (8).
        assert_eq!(
            probing_set(&steps, &log_p, &traj, 2, 1, 2, 10),
            vec![steps[3], steps[0]]
        );
    }

    #[test]
    fn eq7_gradient_by_hand_and_by_differences() {
        // φ_E = [0.5, 0.5] from 1 trajectory, φ_N = [0.25] from 1, reg 0:
        // L = −2 ln 0.5 + ln 0.25; dL/dφ_E = −1/0.5 = −2 each; dL/dφ_N = 4.
        let (l, ge, gn) = eq7_loss(&[0.5, 0.5], 1, &[0.25], 1, 0.0);
        assert!((l - (2.0 * 2f64.ln() + 0.25f64.ln())).abs() < 1e-9);
        assert_eq!(ge, vec![-2.0, -2.0]);
        assert_eq!(gn, vec![4.0]);
        let f = |e: f32, n: f32| eq7_loss(&[e, 0.6], 2, &[n], 3, 0.3).0;
        let (_, ge, gn) = eq7_loss(&[0.7, 0.6], 2, &[0.4], 3, 0.3);
        let h = 1e-3;
        let de = (f(0.7 + h, 0.4) - f(0.7 - h, 0.4)) / (2.0 * h as f64);
        let dn = (f(0.7, 0.4 + h) - f(0.7, 0.4 - h)) / (2.0 * h as f64);
        assert!((de - ge[0] as f64).abs() < 1e-3, "{de} vs {}", ge[0]);
        assert!((dn - gn[0] as f64).abs() < 1e-3, "{dn} vs {}", gn[0]);
    }

    #[test]
    fn softmax_xent_by_hand() {
        // Logits [0, ln 3]: p = [1/4, 3/4]; code 1: loss = −ln 3/4.
        let (l, g) = softmax_xent(&[0.0, 3f32.ln()], &[1], &[1.0], 2);
        assert!((l + 0.75f64.ln()).abs() < 1e-6);
        assert!((g[0] - 0.25).abs() < 1e-6 && (g[1] + 0.25).abs() < 1e-6);
    }

    #[test]
    fn votes_count_each_step_once_where_a_sum_follows_one_outlying_step() {
        // Two trajectories of three steps, two codes; scores[t*2 + k] = log p(x_t|k).
        // Trajectory 0 prefers code 0 on two steps by 1 nat and code 1 on one by 50.
        let scores = [
            0.0, -1.0, 0.0, -1.0, -50.0, 0.0, -1.0, 0.0, -1.0, 0.0, -1.0, 0.0,
        ];
        let traj = [0, 0, 0, 1, 1, 1];
        let run = |a, s| identify(Identifier::Density, a, s, &scores, &traj, 2, 2);
        // Argmax: sums (−50, −2) and (−3, 0) give both to code 1; votes (2, 1)
        // and (0, 3) give trajectory 0 to code 0.
        assert_eq!(run(Assignment::Argmax, TrajectoryScore::Sum), vec![1; 6]);
        assert_eq!(
            run(Assignment::Argmax, TrajectoryScore::Votes),
            vec![0, 0, 0, 1, 1, 1]
        );
        // Balanced (one each): Σ ℓ is −5 for (1, 0) against −50 for (0, 1);
        // by votes 5 for (0, 1) against 1.
        assert_eq!(
            run(Assignment::Balanced, TrajectoryScore::Sum),
            vec![1, 1, 1, 0, 0, 0]
        );
        assert_eq!(
            run(Assignment::Balanced, TrajectoryScore::Votes),
            vec![0, 0, 0, 1, 1, 1]
        );
        // A tied step votes for the lower code: (0, 0) three times is code 0 by 3 to 0.
        let tied = [0.0f32; 6];
        let one = [0, 0, 0];
        let got = identify(
            Identifier::Density,
            Assignment::Argmax,
            TrajectoryScore::Votes,
            &tied,
            &one,
            1,
            2,
        );
        assert_eq!(got, vec![0, 0, 0]);
    }

    #[test]
    fn alignment_renames_a_traded_split_and_keeps_ties_and_better_agreements() {
        // Four trajectories of two steps each.
        let traj = [0, 0, 1, 1, 2, 2, 3, 3];
        let prev = [0, 0, 1, 1];
        // The same split with the names traded: renamed back, every step.
        let mut codes = vec![1, 1, 1, 1, 0, 0, 0, 0];
        assert!(align_to_previous(&mut codes, &traj, &prev, 2, None).renamed);
        assert_eq!(codes, [0, 0, 0, 0, 1, 1, 1, 1]);
        // Three of four trajectories agree already: nothing changes.
        let mut codes = vec![0, 0, 1, 1, 1, 1, 1, 1];
        assert!(!align_to_previous(&mut codes, &traj, &prev, 2, None).renamed);
        assert_eq!(codes, [0, 0, 1, 1, 1, 1, 1, 1]);
        // A tie (2 of 4 either way) keeps the names.
        let mut codes = vec![0, 0, 1, 1, 0, 0, 1, 1];
        assert!(!align_to_previous(&mut codes, &traj, &prev, 2, None).renamed);
        assert_eq!(codes, [0, 0, 1, 1, 0, 0, 1, 1]);
        // Three codes: the renaming is the best one-to-one match, here a cycle.
        let traj3 = [0, 1, 2, 3, 4, 5];
        let prev3 = [0, 0, 1, 1, 2, 2];
        let mut codes = vec![1, 1, 2, 2, 0, 0];
        assert!(align_to_previous(&mut codes, &traj3, &prev3, 3, None).renamed);
        assert_eq!(codes, [0, 0, 1, 1, 2, 2]);
        // A step-level identifier's codes within a trajectory keep their
        // differences: only the names move.
        let mut codes = vec![1, 0, 1, 1, 0, 0, 0, 1];
        assert!(align_to_previous(&mut codes, &traj, &prev, 2, None).renamed);
        assert_eq!(codes, [0, 1, 0, 0, 1, 1, 1, 0]);
    }

    #[test]
    fn agreement_p_values_by_hand_and_only_significant_agreements_rename() {
        // Two codes, ten trajectories: P(X ≥ 9) = 11/1024 for X ~ Bin(10, 1/2),
        // times the two renamings.
        assert!((agreement_p_value(9, 10, 2) - 22.0 / 1024.0).abs() < 1e-12);
        // 6 of 10: (210 + 120 + 45 + 10 + 1)/1024 per renaming.
        assert!((agreement_p_value(6, 10, 2) - 772.0 / 1024.0).abs() < 1e-12);
        // 5 of 10 is any split's least best agreement: capped at 1.
        assert_eq!(agreement_p_value(5, 10, 2), 1.0);
        // Three codes, three items all agreeing: (1/3)^3 times 3! renamings.
        assert!((agreement_p_value(3, 3, 3) - 6.0 / 27.0).abs() < 1e-12);
        assert_eq!(agreement_p_value(0, 0, 2), 1.0);

        let traj: Vec<usize> = (0..10).collect();
        let prev = [0, 0, 0, 0, 0, 1, 1, 1, 1, 1];
        // Traded names with 9 of 10 agreeing once renamed: p ≈ 0.021 ≤ 0.05.
        let mut codes = vec![1, 1, 1, 1, 1, 0, 0, 0, 0, 1];
        let a = align_to_previous(&mut codes, &traj, &prev, 2, Some(0.05));
        assert!(a.renamed && (a.agreement - 0.9).abs() < 1e-12);
        assert!((a.p_value - 22.0 / 1024.0).abs() < 1e-12);
        assert_eq!(codes, [0, 0, 0, 0, 0, 1, 1, 1, 1, 0]);
        // 6 of 10 once renamed is chance: the identifier's names stay, which
        // the unconditional alignment would have traded.
        let split = vec![1, 1, 1, 0, 0, 0, 0, 0, 1, 1];
        let mut codes = split.clone();
        let a = align_to_previous(&mut codes, &traj, &prev, 2, Some(0.05));
        assert!(!a.renamed && (a.agreement - 0.6).abs() < 1e-12);
        assert_eq!(codes, split);
        let mut codes = split.clone();
        assert!(align_to_previous(&mut codes, &traj, &prev, 2, None).renamed);
        assert_eq!(codes, [0, 0, 0, 1, 1, 1, 1, 1, 0, 0]);
    }

    #[test]
    fn balanced_assignment_is_optimal_under_capacities() {
        // All four items prefer code 0; capacity 2 forces the two with the
        // smallest preference margin to code 1.
        let ll = vec![
            vec![-1.0, -9.0],
            vec![-1.0, -2.0],
            vec![-1.0, -8.0],
            vec![-1.0, -1.5],
        ];
        assert_eq!(assign_balanced(&ll, 2), vec![0, 1, 0, 1]);
        // Non-finite log-likelihoods still give a complete assignment.
        let ll_bad = vec![
            vec![f64::NEG_INFINITY, -1.0],
            vec![f64::NAN, f64::NEG_INFINITY],
            vec![-1.0, f64::INFINITY],
        ];
        let a = assign_balanced(&ll_bad, 2);
        assert_eq!(a.len(), 3);
        assert!((0..2).all(|z| a.iter().filter(|&&x| x == z).count() <= 2));
        // Brute force over all capacity-respecting assignments of 6 items, 3 codes.
        let ll: Vec<Vec<f64>> = (0..6)
            .map(|i| {
                (0..3)
                    .map(|z| (((i * 7 + z * 13) % 11) as f64) * -0.5)
                    .collect()
            })
            .collect();
        let got = assign_balanced(&ll, 3);
        let score = |a: &[usize]| a.iter().enumerate().map(|(i, &z)| ll[i][z]).sum::<f64>();
        let mut best = f64::NEG_INFINITY;
        for code in 0..3usize.pow(6) {
            let a: Vec<usize> = (0..6).map(|i| (code / 3usize.pow(i as u32)) % 3).collect();
            if (0..3).all(|z| a.iter().filter(|&&x| x == z).count() <= 2) {
                best = best.max(score(&a));
            }
        }
        assert!((score(&got) - best).abs() < 1e-12);
        assert!((0..3).all(|z| got.iter().filter(|&&x| x == z).count() <= 2));
    }

    #[test]
    fn distinct_rows_weight_by_frequency() {
        let keys = [(0, 1), (0, 1), (2, 3), (0, 1)];
        let x: Vec<f32> = (0..16).map(|v| v as f32).collect();
        let d = distinct_rows(&keys, &x, FEATURES, &[0, 0, 0, 1]);
        assert_eq!(d.codes, vec![0, 0, 1]);
        assert_eq!(d.weights, vec![0.5, 0.25, 0.25]);
        assert_eq!(&d.x[4..8], &x[8..12]);
    }

    #[test]
    fn log_posterior_by_hand_with_floor_and_underflow() {
        // log p(x|z) = [ln 1, ln 3] → posterior [1/4, 3/4].
        let lp = log_softmax_rows(&[0.0, 3f32.ln()], 2);
        assert!((lp[0] - 0.25f64.ln()).abs() < 1e-6 && (lp[1] - 0.75f64.ln()).abs() < 1e-6);
        // A code 200 nats less likely is floored at −50, not −200.
        let lp = log_softmax_rows(&[0.0, -200.0], 2);
        assert_eq!(lp[1], LOG_POSTERIOR_FLOOR);
        // Every code underflowed (or NaN): uniform.
        let lp = log_softmax_rows(&[f32::NEG_INFINITY, f32::NAN], 2);
        assert!(lp.iter().all(|&v| (v - 0.5f64.ln()).abs() < 1e-12));
    }

    #[test]
    fn mislabelling_flips_exactly_the_fraction() {
        let labels: Vec<usize> = (0..20).map(|i| i % 2).collect();
        let mut rng = Rng::seed_from_u64(7);
        let l = mislabelled(&labels, 2, 0.2, &mut rng);
        let wrong = l.iter().zip(&labels).filter(|(a, b)| a != b).count();
        assert_eq!(wrong, 4);
        // Three types: a wrong label is never the true one.
        let labels: Vec<usize> = (0..30).map(|i| i % 3).collect();
        let l = mislabelled(&labels, 3, 0.5, &mut rng);
        assert_eq!(l.iter().zip(&labels).filter(|(a, b)| a != b).count(), 15);
        assert!(l.iter().all(|&x| x < 3));
        // Same seed, same labels.
        let a = mislabelled(&labels, 3, 0.2, &mut Rng::seed_from_u64(1));
        let b = mislabelled(&labels, 3, 0.2, &mut Rng::seed_from_u64(1));
        assert_eq!(a, b);
    }
}
