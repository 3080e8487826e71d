//! Running mean / variance (as SB3's `RunningMeanStd` and `VecNormalize`), in f64.

/// Per-dimension running mean and (population) variance of a stream of
/// `dim`-vectors, merged batch by batch with Chan et al.'s parallel form of
/// Welford's update (for a batch of one row it is Welford's update itself).
///
/// As SB3 the statistics start at mean 0, variance 1 and a pseudo-count
/// `initial_count` (SB3: 1e-4), so normalising before any data is the identity
/// and the first batch dominates immediately; with `initial_count = 0` they are
/// exactly the statistics of the data seen.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunningMeanStd {
    /// Running mean of each dimension.
    pub mean: Vec<f64>,
    /// Running population variance of each dimension.
    pub var: Vec<f64>,
    /// Rows merged so far, plus the initial pseudo-count.
    pub count: f64,
}

/// SB3's pseudo-count of the prior (mean 0, var 1).
pub const SB3_INITIAL_COUNT: f64 = 1e-4;
/// Added to the variance before the square root when normalising.
pub const NORM_EPS: f64 = 1e-8;

impl RunningMeanStd {
    /// Statistics of `dim`-vectors at the prior: mean 0, variance 1, pseudo-count `initial_count`.
    pub fn new(dim: usize, initial_count: f64) -> RunningMeanStd {
        RunningMeanStd {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: initial_count,
        }
    }

    /// Length of the vectors tracked.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Merges a row-major batch of `data.len() / dim` rows. A batch whose length
    /// is not a multiple of `dim` has its trailing partial row ignored; an empty
    /// batch changes nothing.
    pub fn update(&mut self, data: &[f64]) {
        let dim = self.dim();
        if dim == 0 {
            return;
        }
        let rows = data.len() / dim;
        if rows == 0 {
            return;
        }
        let n_b = rows as f64;
        let total = self.count + n_b;
        for j in 0..dim {
            // Two-pass batch moments (exact enough in f64 for any rollout batch).
            let mut s = 0.0;
            for r in 0..rows {
                s += data[r * dim + j];
            }
            let mean_b = s / n_b;
            let mut ss = 0.0;
            for r in 0..rows {
                let d = data[r * dim + j] - mean_b;
                ss += d * d;
            }
            let var_b = ss / n_b;
            let delta = mean_b - self.mean[j];
            let m2 =
                self.var[j] * self.count + var_b * n_b + delta * delta * self.count * n_b / total;
            self.mean[j] += delta * n_b / total;
            self.var[j] = m2 / total;
        }
        self.count = total;
    }

    /// `clip((x - mean) / sqrt(var + eps), -clip, clip)` into `out` (same length as `x`).
    pub fn normalise_into(&self, x: &[f64], clip: f64, out: &mut [f32]) {
        for (j, (o, &v)) in out.iter_mut().zip(x).enumerate() {
            let z = (v - self.mean[j]) / (self.var[j] + NORM_EPS).sqrt();
            *o = z.clamp(-clip, clip) as f32;
        }
    }

    /// Divides by the running standard deviation only (SB3's reward scaling),
    /// for a 1-dimensional statistic: `clip(x / sqrt(var + eps), -clip, clip)`.
    pub fn scale(&self, x: f64, clip: f64) -> f64 {
        (x / (self.var[0] + NORM_EPS).sqrt()).clamp(-clip, clip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::Rng;
    use rand::{Rng as _, SeedableRng};

    #[test]
    fn running_stats_match_the_batch_computation() {
        let dim = 3;
        let mut rng = Rng::seed_from_u64(5);
        // Three batches of different sizes (one a single row: the Welford case),
        // columns with different offsets and scales.
        let batches: Vec<Vec<f64>> = [7usize, 1, 12]
            .iter()
            .map(|&rows| {
                (0..rows * dim)
                    .map(|k| {
                        let j = (k % dim) as f64;
                        100.0 * j + (1.0 + j) * (rng.gen::<f64>() - 0.3)
                    })
                    .collect()
            })
            .collect();
        let mut rms = RunningMeanStd::new(dim, 0.0);
        for b in &batches {
            rms.update(b);
        }
        let all: Vec<f64> = batches.concat();
        let n = (all.len() / dim) as f64;
        assert_eq!(rms.count, n);
        for j in 0..dim {
            let col: Vec<f64> = all.iter().skip(j).step_by(dim).copied().collect();
            let mean = col.iter().sum::<f64>() / n;
            let var = col.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
            assert!((rms.mean[j] - mean).abs() < 1e-10, "mean {j}");
            assert!((rms.var[j] - var).abs() < 1e-10, "var {j}");
        }

        // SB3's prior (count 1e-4, mean 0, var 1) merged with the same data, by formula.
        let mut sb3 = RunningMeanStd::new(dim, SB3_INITIAL_COUNT);
        sb3.update(&all);
        let c0 = SB3_INITIAL_COUNT;
        for j in 0..dim {
            let col: Vec<f64> = all.iter().skip(j).step_by(dim).copied().collect();
            let mean = col.iter().sum::<f64>() / n;
            let var = col.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
            let tot = c0 + n;
            let want_mean = mean * n / tot;
            let want_var = (c0 + var * n + mean * mean * c0 * n / tot) / tot;
            assert!((sb3.mean[j] - want_mean).abs() < 1e-9);
            assert!((sb3.var[j] - want_var).abs() < 1e-9);
        }
    }

    #[test]
    fn normalise_standardises_and_clips_without_updating() {
        let mut rms = RunningMeanStd::new(2, 0.0);
        rms.update(&[1.0, 10.0, 3.0, 30.0]); // mean (2, 20), var (1, 100)
        let before = rms.clone();
        let mut out = [0.0f32; 2];
        rms.normalise_into(&[4.0, 15.0], 10.0, &mut out);
        assert!((out[0] - 2.0).abs() < 1e-6, "{out:?}");
        assert!((out[1] + 0.5).abs() < 1e-6, "{out:?}");
        rms.normalise_into(&[1e6, -1e6], 10.0, &mut out);
        assert_eq!(out, [10.0, -10.0]);
        rms.normalise_into(&[2.0 + 5.0, 20.0], 3.0, &mut out);
        assert_eq!(out[0], 3.0);
        assert_eq!(rms, before, "normalising must not change the statistics");
        // Reward scaling: divide by the std only, clip.
        let mut ret = RunningMeanStd::new(1, 0.0);
        ret.update(&[2.0, 6.0]); // var 4
        assert!((ret.scale(3.0, 10.0) - 1.5).abs() < 1e-8);
        assert_eq!(ret.scale(1e3, 10.0), 10.0);
        // Empty and partial batches are ignored.
        let mut r = RunningMeanStd::new(2, 0.0);
        r.update(&[1.0]);
        assert_eq!(r, RunningMeanStd::new(2, 0.0));
    }
}
