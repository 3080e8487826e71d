//! The standardisation of (observation, action) rows that every learned
//! model of a continuous run sees, fitted on the expert mixture, and the
//! between-trajectory share of each dim that `identifier_inputs:
//! between_trajectories` keeps.

use serde::Serialize;

/// Per-dimension standardisation of (observation, action) vectors, fitted on
/// the expert mixture. A dimension without spread (e.g. a contact force that is
/// always 0) keeps scale 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Standardiser {
    /// Mean of each dimension.
    pub mean: Vec<f32>,
    /// Population standard deviation of each dimension (1 where it is below 1e-6).
    pub std: Vec<f32>,
    /// Dims from this index on enter as 0 (`phi_inputs: state`: φ's view
    /// without the action; `axis`: dim 0 alone). Absent when every dim is kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeroed_from: Option<usize>,
    /// Dims `[a, b)` enter as 0 too (`identifier_inputs:
    /// without_contact_forces`: the identifier's view without Ant's contact
    /// forces). Absent when none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeroed_span: Option<(usize, usize)>,
    /// Any further dims that enter as 0 (`identifier_inputs:
    /// between_trajectories`: those it does not keep). Absent when none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeroed_dims: Option<Vec<usize>>,
    /// The rows a model sees are the raw vectors, not standardised
    /// (`phi_scale: raw`: the reference's φ); `mean` and `std` are still the
    /// experts' and undo the shared standardisation in [`Standardiser::view`].
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub raw: bool,
}

impl Standardiser {
    /// Fits the mean and standard deviation of `d`-wide rows (row-major), keeping every dimension.
    pub fn fit(rows: &[f32], d: usize) -> Standardiser {
        let n = (rows.len() / d.max(1)).max(1) as f64;
        let mut mean = vec![0.0f64; d];
        for r in rows.chunks(d) {
            for (m, &v) in mean.iter_mut().zip(r) {
                *m += v as f64 / n;
            }
        }
        let mut var = vec![0.0f64; d];
        for r in rows.chunks(d) {
            for ((s, &v), m) in var.iter_mut().zip(r).zip(&mean) {
                *s += (v as f64 - m).powi(2) / n;
            }
        }
        Standardiser {
            mean: mean.iter().map(|&m| m as f32).collect(),
            std: var
                .iter()
                .map(|&v| if v > 1e-12 { v.sqrt() as f32 } else { 1.0 })
                .collect(),
            zeroed_from: None,
            zeroed_span: None,
            zeroed_dims: None,
            raw: false,
        }
    }

    /// The same standardisation with every dim but `keep` set to 0.
    pub fn keeping(&self, keep: &[usize]) -> Standardiser {
        let dims: Vec<usize> = (0..self.dim()).filter(|j| !keep.contains(j)).collect();
        Standardiser {
            zeroed_dims: (!dims.is_empty()).then_some(dims),
            ..self.clone()
        }
    }

    /// The same standardisation with the dims from `k` on set to 0.
    pub fn zeroing_from(&self, k: usize) -> Standardiser {
        Standardiser {
            zeroed_from: Some(k),
            ..self.clone()
        }
    }

    /// The same view on the raw vectors: [`Standardiser::apply`] leaves rows
    /// unscaled and [`Standardiser::view`] undoes the standardisation.
    pub fn unscaled(&self) -> Standardiser {
        Standardiser {
            raw: true,
            ..self.clone()
        }
    }

    /// The same standardisation with the dims `[a, b)` set to 0.
    pub fn zeroing_span(&self, a: usize, b: usize) -> Standardiser {
        Standardiser {
            zeroed_span: Some((a, b)),
            ..self.clone()
        }
    }

    /// A model's view of already standardised rows: the rows themselves when
    /// no dim is zeroed and the model sees standardised rows (no copy at the
    /// default), else a copy, unscaled back to the raw vectors when `raw`,
    /// then masked.
    pub fn view<'a>(&self, rows: &'a [f32]) -> std::borrow::Cow<'a, [f32]> {
        match (
            self.zeroed_from,
            self.zeroed_span,
            &self.zeroed_dims,
            self.raw,
        ) {
            (None, None, None, false) => std::borrow::Cow::Borrowed(rows),
            _ => {
                let mut v = rows.to_vec();
                if self.raw {
                    for r in v.chunks_mut(self.dim().max(1)) {
                        for ((x, m), s) in r.iter_mut().zip(&self.mean).zip(&self.std) {
                            *x = *x * s + m;
                        }
                    }
                }
                self.mask(&mut v);
                std::borrow::Cow::Owned(v)
            }
        }
    }

    /// Sets the zeroed dims of already standardised rows to 0.
    pub fn mask(&self, rows: &mut [f32]) {
        if let Some(k) = self.zeroed_from {
            for r in rows.chunks_mut(self.dim().max(1)) {
                r.iter_mut().skip(k).for_each(|v| *v = 0.0);
            }
        }
        if let Some((a, b)) = self.zeroed_span {
            for r in rows.chunks_mut(self.dim().max(1)) {
                let n = r.len();
                r[a.min(n)..b.min(n)].fill(0.0);
            }
        }
        if let Some(dims) = &self.zeroed_dims {
            for r in rows.chunks_mut(self.dim().max(1)) {
                for &j in dims {
                    if let Some(v) = r.get_mut(j) {
                        *v = 0.0;
                    }
                }
            }
        }
    }

    /// Width of the rows standardised.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Standardises rows in place (only masks them when `raw`).
    pub fn apply(&self, rows: &mut [f32]) {
        if self.raw {
            self.mask(rows);
            return;
        }
        for r in rows.chunks_mut(self.dim().max(1)) {
            for ((v, m), s) in r.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = (*v - m) / s;
            }
        }
        self.mask(rows);
    }

    /// One standardised row from an observation and an action.
    pub fn row(&self, obs: &[f64], action: &[f64]) -> Vec<f32> {
        let mut x: Vec<f32> = obs.iter().chain(action).map(|&v| v as f32).collect();
        self.apply(&mut x);
        x
    }
}

/// Each dim's share of the variance of `x` (n × d rows, step t in trajectory
/// `traj_of_step[t]`) that lies between trajectories: the variance of the
/// trajectories' means, weighted by their lengths, over the dim's total
/// (0 for a dim without spread). Within + between = total, so it is in [0, 1].
pub fn between_trajectory_share(
    x: &[f32],
    traj_of_step: &[usize],
    n_traj: usize,
    d: usize,
) -> Vec<f64> {
    let n = traj_of_step.len();
    let mut mean = vec![0.0f64; d];
    let mut sum = vec![vec![0.0f64; d]; n_traj];
    let mut len = vec![0usize; n_traj];
    for (r, &i) in x.chunks(d).zip(traj_of_step) {
        len[i] += 1;
        for j in 0..d {
            sum[i][j] += r[j] as f64;
            mean[j] += r[j] as f64 / n as f64;
        }
    }
    let mut total = vec![0.0f64; d];
    for r in x.chunks(d) {
        for j in 0..d {
            total[j] += (r[j] as f64 - mean[j]).powi(2) / n as f64;
        }
    }
    let mut between = vec![0.0f64; d];
    for (s, &l) in sum.iter().zip(&len) {
        if l > 0 {
            for j in 0..d {
                between[j] += l as f64 / n as f64 * (s[j] / l as f64 - mean[j]).powi(2);
            }
        }
    }
    (0..d)
        .map(|j| {
            if total[j] > 1e-12 {
                (between[j] / total[j]).min(1.0)
            } else {
                0.0
            }
        })
        .collect()
}

/// The dims `identifier_inputs: between_trajectories` keeps: share ≥ 1/2, or
/// else the dim with the largest share (the lowest index on a tie).
pub fn between_trajectory_dims(share: &[f64]) -> Vec<usize> {
    let keep: Vec<usize> = (0..share.len()).filter(|&j| share[j] >= 0.5).collect();
    if !keep.is_empty() || share.is_empty() {
        return keep;
    }
    let best = (0..share.len())
        .max_by(|&a, &b| share[a].total_cmp(&share[b]).then(b.cmp(&a)))
        .unwrap_or(0);
    vec![best]
}
