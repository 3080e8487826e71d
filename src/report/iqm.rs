//! The interquartile mean and its stratified-bootstrap confidence interval, as
//! rliable computes them (Agarwal et al., NeurIPS 2021): the IQM is
//! `scipy.stats.trim_mean(scores, 0.25)` over every score pooled; the bootstrap
//! resamples runs with replacement within each task (stratum) and takes the
//! percentile interval of the resampled IQMs.

use rand::Rng as _;

use super::model::Interval;
use crate::seed::{Rng, SeedTree};

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 2000;

/// Root of the bootstrap generators: fixed, so that a report is deterministic.
const BOOTSTRAP_ROOT: u64 = 0x1a2b_3c4d_5e6f_7081;

/// The generator of the interval named `key` (e.g. "mmicrl/blocked-ant/0/violation").
/// Derived per key so that one interval does not depend on which others are drawn.
pub fn bootstrap_rng(key: &str) -> Rng {
    SeedTree::new(BOOTSTRAP_ROOT).rng(key)
}

/// `scipy.stats.trim_mean(values, 0.25)`: sorted, ⌊n/4⌋ values cut from each end,
/// the mean of the rest. NaN for an empty slice.
pub fn iqm(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    let kept = &v[cut..v.len() - cut];
    if kept.is_empty() {
        return f64::NAN;
    }
    kept.iter().sum::<f64>() / kept.len() as f64
}

/// numpy's default (linear) percentile of ascending `sorted`, q in [0, 1].
fn percentile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * q;
            let lo = (h.floor() as usize).min(n - 2);
            let frac = h - lo as f64;
            sorted[lo] + frac * (sorted[lo + 1] - sorted[lo])
        }
    }
}

/// The IQM of every score of every stratum pooled, with the 95% percentile interval
/// of `resamples` stratified-bootstrap IQMs. Non-finite scores and empty strata are
/// left out; None when nothing is left.
pub fn iqm_interval(strata: &[Vec<f64>], resamples: usize, rng: &mut Rng) -> Option<Interval> {
    let strata: Vec<Vec<f64>> = strata
        .iter()
        .map(|s| {
            s.iter()
                .copied()
                .filter(|v| v.is_finite())
                .collect::<Vec<_>>()
        })
        .filter(|s| !s.is_empty())
        .collect();
    if strata.is_empty() {
        return None;
    }
    let pooled: Vec<f64> = strata.iter().flatten().copied().collect();
    let point = iqm(&pooled);
    let mut draws = Vec::with_capacity(resamples);
    let mut sample = Vec::with_capacity(pooled.len());
    for _ in 0..resamples {
        sample.clear();
        for s in &strata {
            sample.extend((0..s.len()).map(|_| s[rng.gen_range(0..s.len())]));
        }
        draws.push(iqm(&sample));
    }
    draws.sort_by(f64::total_cmp);
    let (low, high) = if draws.is_empty() {
        (point, point)
    } else {
        (percentile(&draws, 0.025), percentile(&draws, 0.975))
    };
    Some(Interval {
        iqm: point,
        low,
        high,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_is_the_mean_of_the_middle_half() {
        // Sorted: 1 2 3 4 5 6 7 100; ⌊8/4⌋ = 2 cut from each end → mean(3, 4, 5, 6) = 4.5.
        assert_eq!(iqm(&[7.0, 1.0, 100.0, 3.0, 5.0, 2.0, 6.0, 4.0]), 4.5);
        // n = 5: one cut from each end → mean(2, 3, 4) = 3 (scipy's trim_mean).
        assert_eq!(iqm(&[5.0, 4.0, 3.0, 2.0, -50.0]), 3.0);
        // Fewer than 4 values: nothing is cut.
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), 3.0);
        assert_eq!(iqm(&[0.25]), 0.25);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn percentile_interpolates_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 1.0), 5.0);
        // np.percentile([1..5], 2.5) = 1.1; 97.5 → 4.9.
        assert!((percentile(&v, 0.025) - 1.1).abs() < 1e-12);
        assert!((percentile(&v, 0.975) - 4.9).abs() < 1e-12);
    }

    #[test]
    fn bootstrap_is_deterministic_and_contains_the_iqm() {
        let seeds = vec![vec![0.9, 0.1, 0.5, 0.6, 0.4, 0.55, 0.45, 0.7]];
        let a = iqm_interval(&seeds, RESAMPLES, &mut bootstrap_rng("k")).expect("interval");
        let b = iqm_interval(&seeds, RESAMPLES, &mut bootstrap_rng("k")).expect("interval");
        assert_eq!(a, b);
        assert_eq!(a.iqm, iqm(&seeds[0]));
        assert!(a.low <= a.iqm && a.iqm <= a.high, "{a:?}");
        // A real interval, inside the data's range.
        assert!(a.low < a.high && a.low >= 0.1 && a.high <= 0.9, "{a:?}");
        // Another key draws other resamples.
        let c = iqm_interval(&seeds, RESAMPLES, &mut bootstrap_rng("other")).expect("interval");
        assert_ne!((a.low, a.high), (c.low, c.high));
    }

    #[test]
    fn the_interval_is_the_bootstraps_2_5_and_97_5_percentiles() {
        // For these 8 scores, the bootstrap distribution of the IQM has its
        // 2.5th and 97.5th percentiles at 2.0 and 19.0, and its 5th and 95th
        // at 2.75 and 17.25 (an independent Python run of 400 000 resamples).
        // 2000 resamples land near the former and away from the latter.
        let scores = vec![vec![0.0, 1.0, 3.0, 6.0, 10.0, 15.0, 21.0, 28.0]];
        let i = iqm_interval(&scores, RESAMPLES, &mut bootstrap_rng("k")).expect("interval");
        assert_eq!(i.iqm, 8.5);
        assert!((1.5..2.5).contains(&i.low), "{i:?}");
        assert!((18.0..=20.0).contains(&i.high), "{i:?}");
    }

    #[test]
    fn strata_are_resampled_apart() {
        // Two tasks on separate scales: every resample keeps 4 scores of each, so its
        // middle half is the top 2 of the first and the bottom 2 of the second: an IQM
        // in [5, 6]. Pooled resampling would often draw 6 of one task and fall outside.
        let strata = vec![vec![0.0, 0.0, 1.0, 1.0], vec![10.0, 10.0, 11.0, 11.0]];
        let i = iqm_interval(&strata, 500, &mut bootstrap_rng("s")).expect("interval");
        assert_eq!(i.iqm, 5.5);
        assert!(i.low >= 5.0 && i.high <= 6.0 && i.low < i.high, "{i:?}");
        assert!(i.low <= i.iqm && i.iqm <= i.high, "{i:?}");
    }

    #[test]
    fn degenerate_inputs() {
        let one = iqm_interval(&[vec![3.0]], 100, &mut bootstrap_rng("x")).expect("one");
        assert_eq!((one.iqm, one.low, one.high), (3.0, 3.0, 3.0));
        let nan = iqm_interval(&[vec![f64::NAN, 2.0], vec![]], 100, &mut bootstrap_rng("x"))
            .expect("finite part");
        assert_eq!(nan.iqm, 2.0);
        assert!(iqm_interval(&[vec![f64::NAN]], 100, &mut bootstrap_rng("x")).is_none());
        assert!(iqm_interval(&[], 100, &mut bootstrap_rng("x")).is_none());
    }
}
