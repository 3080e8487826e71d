//! φ's losses, shared by every loop: the batch of steps a loss sees, the
//! [`ConstraintLoss`] interface, objective (7) of the multi-modal methods, the
//! binary cross-entropy of B2CL (and of the reference's MMICRL on MuJoCo),
//! and the expert-negative term.

use crate::methods::Metric;
use serde::Serialize;

/// φ's inputs for a batch of steps: the one-hot of each step's next cell. The
/// true cost is on the next state, so φ is too (the reference's current-state φ
/// is a listed bug).
pub struct StepBatch {
    /// The next cell (row-major index) of each step: φ's input is its one-hot.
    pub cell: Vec<usize>,
    /// Number of steps.
    pub n: usize,
    /// For each step, the index of its trajectory within the batch.
    pub traj: Vec<usize>,
    /// Number of trajectories in the batch.
    pub n_traj: usize,
}

/// One evaluation of a constraint loss: (loss, dL/dφ on the expert steps,
/// dL/dφ on the nominal steps, metrics).
pub type LossGrad = (f64, Vec<f32>, Vec<f32>, Vec<Metric>);

/// A method's constraint loss: given φ on the expert and nominal steps, the loss
/// value and dL/dφ for each step. Epoch-level state (importance weights) goes in `state`.
pub trait ConstraintLoss {
    /// What the loss keeps across the epochs of one constraint update.
    type State;
    /// The state of one constraint update, from φ on the nominal steps before it.
    fn begin(&self, phi_nominal: &[f32], nominal: &StepBatch) -> Self::State;
    /// Returns (loss, dL/dφ on expert steps, dL/dφ on nominal steps), or None to stop early.
    fn grad(
        &self,
        st: &Self::State,
        phi_e: &[f32],
        e: &StepBatch,
        phi_n: &[f32],
        n: &StepBatch,
        reg: f64,
    ) -> Option<LossGrad>;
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
    ) -> Option<(f64, Vec<f32>, Vec<f32>, Vec<Metric>)> {
        let (l, ge, gn) = eq7_loss(phi_e, e.n_traj, phi_n, n.n_traj, reg);
        Some((l, ge, gn, Vec::new()))
    }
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
pub const NO_STEPS: StepBatch = StepBatch {
    cell: Vec::new(),
    n: 0,
    traj: Vec::new(),
    n_traj: 0,
};

/// Mean BCE(φ_E, 1) + mean BCE(φ_N, 0) + reg·(mean(1−φ_E) + mean(1−φ_N)), with dL/dφ.
pub struct Bce;

impl ConstraintLoss for Bce {
    type State = ();
    fn begin(&self, _: &[f32], _: &StepBatch) {}
    fn grad(
        &self,
        _: &(),
        phi_e: &[f32],
        _e: &StepBatch,
        phi_n: &[f32],
        _n: &StepBatch,
        reg: f64,
    ) -> Option<LossGrad> {
        let (ne, nn) = (phi_e.len().max(1) as f64, phi_n.len().max(1) as f64);
        let mut loss = 0.0;
        let ge = phi_e
            .iter()
            .map(|&p| {
                let p = p.clamp(EPS, 1.0 - EPS) as f64;
                loss += (-p.ln() + reg * (1.0 - p)) / ne;
                ((-1.0 / p - reg) / ne) as f32
            })
            .collect();
        let gn = phi_n
            .iter()
            .map(|&p| {
                let p = p.clamp(EPS, 1.0 - EPS) as f64;
                loss += (-(1.0 - p).ln() + reg * (1.0 - p)) / nn;
                ((1.0 / (1.0 - p) - reg) / nn) as f32
            })
            .collect();
        let m = vec![Metric {
            iteration: 0,
            name: "train/bce_phi_gap".into(),
            value: mean(phi_e) - mean(phi_n),
        }];
        Some((loss, ge, gn, m))
    }
}

/// w·mean −log(1 − φ) over `phi` (other types' expert steps, labelled
/// infeasible), with dL/dφ = w / ((1 − φ)·n). Empty or w = 0: nothing.
pub fn negative_bce(phi: &[f32], w: f64) -> (f64, Vec<f32>) {
    if phi.is_empty() || w == 0.0 {
        return (0.0, vec![0.0; phi.len()]);
    }
    let n = phi.len() as f64;
    let mut loss = 0.0;
    let g = phi
        .iter()
        .map(|&p| {
            let q = 1.0 - p.clamp(EPS, 1.0 - EPS) as f64;
            loss += -w * q.ln() / n;
            (w / (q * n)) as f32
        })
        .collect();
    (loss, g)
}

/// Mean of `v` in f64; NaN for an empty slice.
pub fn mean(v: &[f32]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

/// Clamp for logs of probabilities.
pub const EPS: f32 = 1e-6;

#[cfg(test)]
mod tests {
    use super::*;

    fn empty() -> StepBatch {
        StepBatch {
            cell: vec![],
            n: 0,
            traj: vec![],
            n_traj: 0,
        }
    }

    #[test]
    fn bce_loss_and_gradient_by_hand() {
        // φ_E = [0.5], φ_N = [0.25], reg 0: L = −ln 0.5 − ln 0.75.
        let (l, ge, gn, _) = Bce
            .grad(&(), &[0.5], &empty(), &[0.25], &empty(), 0.0)
            .unwrap();
        assert!((l - (2f64.ln() + (4.0f64 / 3.0).ln())).abs() < 1e-6);
        assert!((ge[0] + 2.0).abs() < 1e-6); // −1/φ
        assert!((gn[0] - 4.0 / 3.0).abs() < 1e-6); // 1/(1−φ)
                                                   // The regulariser lowers both gradients by reg/n.
        let (_, ge, gn, _) = Bce
            .grad(&(), &[0.5, 0.5], &empty(), &[0.25], &empty(), 0.5)
            .unwrap();
        assert!((ge[0] - (-2.0 - 0.5) / 2.0).abs() < 1e-6);
        assert!((gn[0] - (4.0 / 3.0 - 0.5)).abs() < 1e-6);
    }

    #[test]
    fn bce_gradient_matches_finite_differences() {
        let f = |pe: f32, pn: f32| {
            Bce.grad(&(), &[pe], &empty(), &[pn], &empty(), 0.3)
                .unwrap()
                .0
        };
        let (_, ge, gn, _) = Bce
            .grad(&(), &[0.7], &empty(), &[0.4], &empty(), 0.3)
            .unwrap();
        let h = 1e-3;
        assert!(
            ((f(0.7 + h, 0.4) - f(0.7 - h, 0.4)) / (2.0 * h as f64) - ge[0] as f64).abs() < 1e-3
        );
        assert!(
            ((f(0.7, 0.4 + h) - f(0.7, 0.4 - h)) / (2.0 * h as f64) - gn[0] as f64).abs() < 1e-3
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
    fn negative_bce_by_hand_and_by_finite_differences() {
        // w = 0.5 on φ = (0.2, 0.5): 0.5·(−ln 0.8 − ln 0.5)/2 = 0.229072…,
        // dL/dφ = w/((1 − φ)·2) = 0.3125 and 0.5.
        let (l, g) = negative_bce(&[0.2, 0.5], 0.5);
        assert!(
            (l - 0.5 * (-(0.8f64).ln() - (0.5f64).ln()) / 2.0).abs() < 1e-7,
            "{l}"
        );
        assert!(
            (g[0] - 0.3125).abs() < 1e-6 && (g[1] - 0.5).abs() < 1e-6,
            "{g:?}"
        );
        let h = 1e-3f32;
        for i in 0..2 {
            let mut up = [0.2f32, 0.5];
            let mut down = up;
            up[i] += h;
            down[i] -= h;
            let fd = (negative_bce(&up, 0.5).0 - negative_bce(&down, 0.5).0) / (2.0 * h as f64);
            assert!((fd - g[i] as f64).abs() < 1e-3, "{i}: {fd} vs {}", g[i]);
        }
        assert_eq!(negative_bce(&[0.3], 0.0), (0.0, vec![0.0]));
    }
}
