//! The augmentation of each code's reward (Algorithm 2, objectives 9-10):
//! eq. (11)'s contrastive score over probing sets, the probing sets of
//! Algorithm 1, and the forms and units the contrastive term takes.

use super::identify::log_sum_exp;
use crate::experts::Trajectory;
use serde::Serialize;

/// What is added to each code's reward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Augment {
    /// α₁·L_ce with probing sets (objective 10).
    Contrastive,
    /// α₁·log p(z|s,a) from the identifier (objective 9, per step).
    LogPosterior,
}

/// Cosine similarity of `a` and `b`, in [−1, 1]; 0 where either is the zero vector.
pub fn cosine(a: &[f32], b: &[f32]) -> f64 {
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

impl ContrastiveForm {}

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

impl ContrastiveScale {}

/// The standard deviation of the trajectories' discounted returns.
pub fn return_std(trajs: &[&Trajectory], gamma: f64) -> f64 {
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

/// Algorithm 1 for every code over one iteration's nominal steps: step t of
/// trajectory `nom_traj[t]` was generated by code `nom_code[t]` and has the
/// identifier's scores `scores[t * n_codes..]`; only code z's own steps (D̂_z)
/// are searched for V_z. `step(t)` is what the probing set keeps of step t.
pub fn probing_sets<P: Clone>(
    nom_code: &[usize],
    nom_traj: &[usize],
    scores: &[f32],
    n_traj: usize,
    n_codes: usize,
    cap: usize,
    step: impl Fn(usize) -> P,
) -> Vec<Vec<P>> {
    let n_nom = nom_code.len();
    (0..n_codes)
        .map(|z| {
            let idx: Vec<usize> = (0..n_nom).filter(|&t| nom_code[t] == z).collect();
            let st: Vec<P> = idx.iter().map(|&t| step(t)).collect();
            let lp: Vec<f32> = idx
                .iter()
                .flat_map(|&t| scores[t * n_codes..(t + 1) * n_codes].to_vec())
                .collect();
            let tr: Vec<usize> = idx.iter().map(|&t| nom_traj[t]).collect();
            probing_set(&st, &lp, &tr, n_traj, z, n_codes, cap)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
