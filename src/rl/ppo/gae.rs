//! Generalised advantage estimation (Schulman et al. 2016) with correct
//! bootstrapping at truncations.

/// How the episode went on after one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StepEnd {
    /// The episode continues (or the rollout stopped mid-episode).
    Continue,
    /// A true termination: the next state is terminal, its value is 0.
    Terminated,
    /// Stopped by the horizon: bootstrap from the value of the final observation.
    Truncated,
}

/// GAE(γ, λ) over a rollout of `n_envs` interleaved streams: step `t` of env `e`
/// is at index `t * n_envs + e`. Returns the advantages; the value targets are
/// `advantages + values`.
///
/// * `terminal_values[i]` is V(final obs) of step `i` and is used only where
///   `ends[i] == Truncated` (SB3 adds γ·V(final obs) to that reward);
/// * `last_values[e]` is V of env `e`'s observation after the last step,
///   used when its last step is `Continue`.
///
/// δ_t = r_t + γ·V_next − V(s_t), A_t = δ_t + γλ·A_{t+1}, where the recursion
/// is cut after a termination or truncation (A_{t+1} belongs to another episode).
///
/// Lengths are the caller's invariant (`rewards`, `values`, `ends` and
/// `terminal_values` have the same length, a multiple of `n_envs`, and
/// `last_values` has `n_envs` entries); a shorter slice only shortens the result.
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    ends: &[StepEnd],
    terminal_values: &[f64],
    last_values: &[f64],
    n_envs: usize,
    gamma: f64,
    lambda: f64,
) -> Vec<f64> {
    let n = rewards
        .len()
        .min(values.len())
        .min(ends.len())
        .min(terminal_values.len());
    let mut adv = vec![0.0; n];
    if n_envs == 0 {
        return adv;
    }
    let steps = n / n_envs;
    for (e, &last_value) in last_values.iter().enumerate().take(n_envs) {
        let mut next_adv = 0.0;
        for t in (0..steps).rev() {
            let i = t * n_envs + e;
            let (next_value, cut) = match ends[i] {
                StepEnd::Terminated => (0.0, true),
                StepEnd::Truncated => (terminal_values[i], true),
                StepEnd::Continue if t + 1 == steps => (last_value, true),
                StepEnd::Continue => (values[i + n_envs], false),
            };
            let delta = rewards[i] + gamma * next_value - values[i];
            let a = if cut {
                delta
            } else {
                delta + gamma * lambda * next_adv
            };
            adv[i] = a;
            next_adv = a;
        }
    }
    adv
}

#[cfg(test)]
mod tests {
    use super::*;

    /// γ = λ = 0.5 (γλ = 0.25), one env, four steps:
    ///
    /// | t | r | V | end                      |
    /// |---|---|---|--------------------------|
    /// | 0 | 1 | 2 | continue                 |
    /// | 1 | 0 | 1 | terminated               |
    /// | 2 | 2 | 4 | truncated, V(final) = 8  |
    /// | 3 | 1 | 2 | continue, V(last obs) = 4 |
    ///
    /// δ3 = 1 + 0.5·4 − 2 = 1            A3 = 1 (rollout end: bootstrap, no further A)
    /// δ2 = 2 + 0.5·8 − 4 = 2            A2 = 2 (truncated: bootstrap from V(final) = 8)
    /// δ1 = 0 + 0     − 1 = −1           A1 = −1 (terminated: no bootstrap)
    /// δ0 = 1 + 0.5·1 − 2 = −0.5         A0 = −0.5 + 0.25·(−1) = −0.75
    /// Targets A + V = [1.25, 0, 6, 3].
    /// (Treating the truncation as a termination would give A2 = −2; bootstrapping
    /// the termination from V(s2) = 4 would give A1 = 1 and A0 = −0.25.)
    #[test]
    fn gae_hand_computed_with_termination_and_truncation() {
        let r = [1.0, 0.0, 2.0, 1.0];
        let v = [2.0, 1.0, 4.0, 2.0];
        let ends = [
            StepEnd::Continue,
            StepEnd::Terminated,
            StepEnd::Truncated,
            StepEnd::Continue,
        ];
        let tv = [0.0, 0.0, 8.0, 0.0];
        let adv = gae(&r, &v, &ends, &tv, &[4.0], 1, 0.5, 0.5);
        assert_eq!(adv, vec![-0.75, -1.0, 2.0, 1.0]);
        let targets: Vec<f64> = adv.iter().zip(&v).map(|(a, v)| a + v).collect();
        assert_eq!(targets, vec![1.25, 0.0, 6.0, 3.0]);
    }

    /// Two interleaved envs give each env's own single-env result.
    #[test]
    fn gae_interleaved_envs_are_independent() {
        let r0 = [1.0, 0.5, -1.0];
        let v0 = [0.3, 0.2, 0.1];
        let e0 = [StepEnd::Continue, StepEnd::Continue, StepEnd::Continue];
        let r1 = [0.0, 2.0, 1.0];
        let v1 = [1.0, -1.0, 0.5];
        let e1 = [StepEnd::Truncated, StepEnd::Continue, StepEnd::Terminated];
        let tv1 = [3.0, 0.0, 0.0];
        let a0 = gae(&r0, &v0, &e0, &[0.0; 3], &[0.7], 1, 0.9, 0.8);
        let a1 = gae(&r1, &v1, &e1, &tv1, &[9.0], 1, 0.9, 0.8);
        let inter = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).flat_map(|(x, y)| [*x, *y]).collect()
        };
        let ends: Vec<StepEnd> = e0.iter().zip(&e1).flat_map(|(x, y)| [*x, *y]).collect();
        let adv = gae(
            &inter(&r0, &r1),
            &inter(&v0, &v1),
            &ends,
            &inter(&[0.0; 3], &tv1),
            &[0.7, 9.0],
            2,
            0.9,
            0.8,
        );
        assert_eq!(adv, inter(&a0, &a1));
        // Env 0 chains through its three steps: A2 = -1 + 0.9·0.7 - 0.1.
        assert!((a0[2] - (-1.0 + 0.63 - 0.1)).abs() < 1e-12);
        assert!((a0[1] - (0.5 + 0.9 * 0.1 - 0.2 + 0.72 * a0[2])).abs() < 1e-12);
    }
}
