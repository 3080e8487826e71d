//! Identification of agent types (Algorithm 2, lines 3-6): how the
//! identifier's per-step scores become a code per expert step and trajectory
//! (balanced or argmax assignment, votes, step-level argmax), the robustness
//! test's mislabelled round 1, the alignment of codes across rounds, and the
//! round itself as both loops run it.

use crate::eval;
use crate::methods::params::MultiParams;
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
    /// The reference fits it only to generated data, a known flaw of its code.
    WithExperts,
}

impl IdentifierData {}

/// A random balanced assignment of `n` trajectories to `n_codes` codes.
pub fn random_balanced(n: usize, n_codes: usize, rng: &mut Rng) -> Vec<usize> {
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

impl TrajectoryScore {}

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
pub fn hungarian(n: usize, m: usize, cost: impl Fn(usize, usize) -> f64) -> Vec<usize> {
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

/// ln Σ exp(v_i), computed stably about the maximum; the maximum itself where it is
/// infinite (−∞ for an empty slice). NaN entries are skipped by the maximum.
pub fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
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
    /// The distinct rows' features, row-major, `width` values each.
    pub x: Vec<f32>,
    /// The code of each distinct row.
    pub codes: Vec<usize>,
    /// Each distinct row's count divided by the batch size N.
    pub weights: Vec<f64>,
}

/// The distinct (key, code) rows of a batch: `keys[t]` is step t's (cell, action), its
/// features `x[t * width..(t + 1) * width]`, its code `codes[t]`. Rows keep their first
/// appearance's order.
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

/// Floor of a per-step log-posterior. Far outside the data a flow's density
/// can underflow to 0 (log −∞) for every code; a finite floor keeps the
/// augmented reward finite there (−50 nats already forbids the step).
pub const LOG_POSTERIOR_FLOOR: f64 = -50.0;

/// Row-wise log-softmax of an n × k matrix, floored at [`LOG_POSTERIOR_FLOOR`];
/// a row with no finite entry is uniform.
pub fn log_softmax_rows(v: &[f32], k: usize) -> Vec<f64> {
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

/// The code of every expert step from the identifier's scores
/// (`scores[t * n_codes + k]`: log p(x_t|k) or log q(k|x_t)): a trajectory-level
/// identifier (the density) gives each trajectory, by its summed
/// log-likelihoods or its steps' votes (`score`), the code of `assignment`;
/// the classifier takes each step's argmax. Ties go to the lower code.
pub fn identify(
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
pub fn traj_codes(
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
pub struct Alignment {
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
pub fn align_to_previous(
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
pub fn align_round(
    mp: &MultiParams,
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
pub fn agreement_p_value(m: usize, n: usize, k: usize) -> f64 {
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

/// What an identification round knows of the experts: the trajectory of each
/// step and, where the demonstrations carry them, the hidden labels (read only
/// for evaluation, the robustness test's round 1 and `known_types`).
pub struct ExpertSteps<'a> {
    /// The trajectory of each expert step.
    pub traj_of_step: &'a [usize],
    /// Number of expert trajectories.
    pub n_traj: usize,
    /// The hidden true label of each trajectory.
    pub labels: Option<&'a [usize]>,
    /// The label of each step.
    pub step_labels: Option<&'a [usize]>,
}

/// The identification carried from round to round: the last round's code per
/// trajectory and every round's codes.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rounds {
    /// The last round's code of each trajectory (empty before round 1).
    pub prev_codes: Vec<usize>,
    /// Every round's codes per trajectory, in order.
    pub history: Vec<Vec<usize>>,
}

/// One round's identification.
pub struct Round {
    /// The code of every expert step (a step-level identifier's own).
    pub step_codes: Vec<usize>,
    /// The code of every expert trajectory (majority of its steps).
    pub tcodes: Vec<usize>,
    /// The best one-to-one matching of codes to the true types, where the
    /// demonstrations are labelled.
    pub agent_for_type: Option<Vec<usize>>,
}

/// One round of identification from the identifier's scores of the expert
/// steps: the true labels under `known_types`, the mislabelled ones in the
/// robustness test's round 1, else [`identify`]; then the `align_codes`
/// renaming, the accuracy against the hidden labels, and the round's codes
/// recorded in `rounds`.
#[allow(clippy::too_many_arguments)]
pub fn identification_round(
    mp: &MultiParams,
    identifier: Identifier,
    it: u32,
    scores: &[f32],
    ex: &ExpertSteps,
    n_codes: usize,
    n_types: usize,
    rounds: &mut Rounds,
    label_rng: &mut Rng,
    metrics: &mut Vec<(String, f64)>,
) -> Round {
    let mut step_codes: Vec<usize> = match ex.labels {
        Some(labels) if mp.known_types => ex.traj_of_step.iter().map(|&i| labels[i]).collect(),
        Some(labels) if it == 0 && mp.mislabel > 0.0 => {
            let l = mislabelled(labels, n_types, mp.mislabel, label_rng);
            ex.traj_of_step.iter().map(|&i| l[i]).collect()
        }
        _ => identify(
            identifier,
            mp.assignment,
            mp.trajectory_score,
            scores,
            ex.traj_of_step,
            ex.n_traj,
            n_codes,
        ),
    };
    align_round(
        mp,
        it,
        &mut step_codes,
        ex.traj_of_step,
        &rounds.prev_codes,
        n_codes,
        metrics,
    );
    let tcodes = traj_codes(&step_codes, ex.traj_of_step, ex.n_traj, n_codes);
    let mut agent_for_type = None;
    if let (Some(labels), Some(step_labels)) = (ex.labels, ex.step_labels) {
        let (perm, acc) = eval::best_matching(&tcodes, labels, n_types);
        let (_, step_acc) = eval::best_matching(&step_codes, step_labels, n_types);
        agent_for_type = Some(perm);
        metrics.push(("recovery/ident_accuracy".into(), acc));
        metrics.push(("recovery/ident_step_accuracy".into(), step_acc));
    }
    rounds.history.push(tcodes.clone());
    rounds.prev_codes.clone_from(&tcodes);
    Round {
        step_codes,
        tcodes,
        agent_for_type,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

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
        let d = distinct_rows(&keys, &x, 4, &[0, 0, 0, 1]);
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
