//! MEICRL (Malik et al. 2021; paper §5, comparison method 3): maximum-entropy
//! constraint inference with one constraint for the whole mixture.
//!
//! Gradient of the ME log-likelihood (paper eq. 7 with one agent type):
//! ∇ [ (1/N_E) Σ_τE Σ_t log φ − Σ_τN w(τ) Σ_t log φ ], where w are self-normalised
//! importance weights w(τ) ∝ Π_t φ_new/φ_old that correct for the nominal
//! trajectories having been sampled under the previous φ; the backward epochs
//! stop early when w drifts too far from uniform (KL bounds). A regulariser
//! reg·(mean(1−φ_E) + mean(1−φ_N)) keeps the constraint minimal.

use super::keys::KeyGroup;
use super::kit::defaults::gridworld_defaults;
use super::kit::loss::{ConstraintLoss, LossGrad, StepBatch, EPS};
use super::kit::mujoco_defaults::{meicrl_importance, mujoco_defaults, Task};
use super::params::{ImportanceParams, MethodParams, ParamError};
use super::single::run_single;
use super::{Method, MethodError, Metric, RunContext, RunOutput};
use crate::envs::EnvConfig;
use crate::profile::Profile;

/// MEICRL, the method.
pub struct Meicrl;

/// The maximum-entropy loss with its importance-sampling early stop.
pub struct MeLoss {
    /// Stop the epochs once KL(w ‖ uniform) exceeds this.
    pub kl_forward: f64,
    /// Stop the epochs once KL(uniform ‖ w) exceeds this.
    pub kl_backward: f64,
}

/// Per nominal trajectory: Σ_t log φ_old.
pub struct Old {
    log_phi_old: Vec<f64>,
}

fn traj_log_phi(phi: &[f32], b: &StepBatch) -> Vec<f64> {
    let mut s = vec![0.0; b.n_traj];
    for (i, &p) in phi.iter().enumerate() {
        s[b.traj[i]] += (p.max(EPS) as f64).ln();
    }
    s
}

/// Self-normalised weights from log-weights (max-subtracted for stability).
pub fn normalised_weights(logw: &[f64]) -> Vec<f64> {
    let m = logw.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = logw.iter().map(|l| (l - m).exp()).collect();
    let z: f64 = e.iter().sum();
    e.into_iter().map(|x| x / z).collect()
}

/// (KL(w ‖ uniform), KL(uniform ‖ w)).
pub fn kl_to_uniform(w: &[f64]) -> (f64, f64) {
    let n = w.len() as f64;
    let fwd = w
        .iter()
        .filter(|&&x| x > 0.0)
        .map(|&x| x * (x * n).ln())
        .sum();
    let bwd = w
        .iter()
        .map(|&x| (1.0 / n) * ((1.0 / n) / x.max(1e-300)).ln())
        .sum();
    (fwd, bwd)
}

impl ConstraintLoss for MeLoss {
    type State = Old;
    fn begin(&self, phi_nominal: &[f32], nominal: &StepBatch) -> Old {
        Old {
            log_phi_old: traj_log_phi(phi_nominal, nominal),
        }
    }
    fn grad(
        &self,
        st: &Old,
        phi_e: &[f32],
        e: &StepBatch,
        phi_n: &[f32],
        n: &StepBatch,
        reg: f64,
    ) -> Option<LossGrad> {
        let new = traj_log_phi(phi_n, n);
        let logw: Vec<f64> = new
            .iter()
            .zip(&st.log_phi_old)
            .map(|(a, b)| a - b)
            .collect();
        let w = normalised_weights(&logw);
        let (kf, kb) = kl_to_uniform(&w);
        if kf > self.kl_forward || kb > self.kl_backward {
            return None;
        }
        let n_e = e.n_traj.max(1) as f64;
        let (se, sn) = (phi_e.len().max(1) as f64, phi_n.len().max(1) as f64);
        let mut loss = 0.0;
        let ge = phi_e
            .iter()
            .map(|&p| {
                let p = p.max(EPS) as f64;
                loss += -p.ln() / n_e + reg * (1.0 - p) / se;
                (-1.0 / (p * n_e) - reg / se) as f32
            })
            .collect();
        let gn = phi_n
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let p = p.max(EPS) as f64;
                let wi = w[n.traj[i]];
                loss += wi * p.ln() + reg * (1.0 - p) / sn;
                (wi / p - reg / sn) as f32
            })
            .collect();
        let m = vec![
            Metric {
                iteration: 0,
                name: "train/is_kl_forward".into(),
                value: kf,
            },
            Metric {
                iteration: 0,
                name: "train/is_kl_backward".into(),
                value: kb,
            },
        ];
        Some((loss, ge, gn, m))
    }
}

impl Method for Meicrl {
    fn name(&self) -> &'static str {
        "meicrl"
    }
    fn describe(&self) -> &'static str {
        "Maximum-entropy ICRL (Malik et al. 2021): one constraint for the whole mixture"
    }
    fn key_groups(&self) -> &'static [KeyGroup] {
        &[KeyGroup::Common, KeyGroup::PerType, KeyGroup::Importance]
    }
    fn defaults(&self, profile: Profile, env: &EnvConfig) -> Result<MethodParams, ParamError> {
        // Malik et al.'s early-stop bounds (BM's HC config: new→old 2.5, old→new 10).
        let importance = Some(meicrl_importance());
        Ok(match env {
            EnvConfig::Gridworld(_) => MethodParams {
                importance,
                ..gridworld_defaults(profile)
            },
            EnvConfig::Mujoco(_) | EnvConfig::Driving(_) => MethodParams {
                importance,
                ..mujoco_defaults(profile, Task::of(env)?)
            },
        })
    }
    fn run(&self, ctx: &RunContext) -> Result<RunOutput, MethodError> {
        let imp = ctx
            .method
            .params
            .importance
            .clone()
            .unwrap_or(ImportanceParams {
                kl_forward: 2.5,
                kl_backward: 10.0,
            });
        run_single(
            self,
            ctx,
            &MeLoss {
                kl_forward: imp.kl_forward,
                kl_backward: imp.kl_backward,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(traj: Vec<usize>, n_traj: usize) -> StepBatch {
        StepBatch {
            cell: vec![],
            n: traj.len(),
            traj,
            n_traj,
        }
    }

    #[test]
    fn weights_are_uniform_before_any_update() {
        let l = MeLoss {
            kl_forward: 2.5,
            kl_backward: 10.0,
        };
        let nb = batch(vec![0, 0, 1], 2);
        let st = l.begin(&[0.5, 0.5, 0.8], &nb);
        let eb = batch(vec![0], 1);
        let (_, ge, gn, _) = l
            .grad(&st, &[0.5], &eb, &[0.5, 0.5, 0.8], &nb, 0.0)
            .unwrap();
        // Expert: −1/(φ·N_E) = −2. Nominal: w/φ with w = 1/2 each.
        assert!((ge[0] + 2.0).abs() < 1e-6);
        assert!((gn[0] - 1.0).abs() < 1e-6 && (gn[2] - 0.625).abs() < 1e-6);
    }

    #[test]
    fn importance_weights_follow_the_phi_ratio() {
        // Trajectory 0's φ doubled, trajectory 1's unchanged: w ∝ (2, 1).
        let w = normalised_weights(&[2f64.ln(), 0.0]);
        assert!((w[0] - 2.0 / 3.0).abs() < 1e-12);
        let (f, b) = kl_to_uniform(&[0.5, 0.5]);
        assert!(f.abs() < 1e-12 && b.abs() < 1e-12);
        let (f, _) = kl_to_uniform(&w);
        let expect = (2.0 / 3.0) * (4.0f64 / 3.0).ln() + (1.0 / 3.0) * (2.0f64 / 3.0).ln();
        assert!((f - expect).abs() < 1e-12);
    }

    #[test]
    fn early_stop_when_weights_degenerate() {
        let l = MeLoss {
            kl_forward: 0.01,
            kl_backward: 10.0,
        };
        let nb = batch(vec![0, 1], 2);
        let st = l.begin(&[0.5, 0.5], &nb);
        assert!(l
            .grad(&st, &[0.5], &batch(vec![0], 1), &[0.99, 0.01], &nb, 0.0)
            .is_none());
    }

    #[test]
    fn loss_gradient_matches_finite_differences_at_fixed_weights() {
        let l = MeLoss {
            kl_forward: 1e9,
            kl_backward: 1e9,
        };
        let nb = batch(vec![0], 1);
        let st = l.begin(&[0.6], &nb);
        let eb = batch(vec![0], 1);
        let f = |pe: f32| l.grad(&st, &[pe], &eb, &[0.6], &nb, 0.2).unwrap().0;
        let (_, ge, _, _) = l.grad(&st, &[0.7], &eb, &[0.6], &nb, 0.2).unwrap();
        let h = 1e-3f32;
        assert!(((f(0.7 + h) - f(0.7 - h)) / (2.0 * h as f64) - ge[0] as f64).abs() < 1e-3);
    }
}
