//! φ per code on the continuous environments: its full-batch training on the
//! experts identified as the code against the code's nominal steps (with
//! replay and expert negatives), the experts' budgets, and its artifact.

use super::Standardiser;
use crate::methods::kit::loss::{mean, negative_bce, ConstraintLoss, StepBatch};
use crate::methods::params::{ConstraintParams, CostForm};
use crate::methods::MethodError;
use crate::nn::{Adam, MlpSpec, NativeMlp};
use serde::{Deserialize, Serialize};

/// One iteration's nominal steps of one code, kept for φ's loss
/// (`nominal_replay`): standardised rows and the trajectory of each row.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NominalSet {
    pub rows: Vec<f32>,
    pub traj: Vec<usize>,
    pub n_traj: usize,
}

#[derive(Debug, Serialize)]
pub struct PhiArtifact<'a> {
    pub spec: MlpSpec,
    pub params: Vec<f32>,
    pub standardiser: &'a Standardiser,
}

/// Per code z, the mean per-step learned cost form(φ_z(x)) over the expert
/// steps coded z (`None` if there are none): the cost level that the
/// experts, feasible by assumption, incur, as the dual's budget.
pub fn expert_budgets(
    phis: &[NativeMlp],
    expert_x: &[f32],
    codes: &[usize],
    d: usize,
    form: CostForm,
) -> Vec<Option<f64>> {
    phis.iter()
        .enumerate()
        .map(|(z, phi)| {
            let rows: Vec<f32> = codes
                .iter()
                .enumerate()
                .filter(|&(_, &c)| c == z)
                .flat_map(|(t, _)| expert_x[t * d..(t + 1) * d].iter().copied())
                .collect();
            let n = rows.len() / d;
            (n > 0).then(|| {
                let out = phi.forward(&rows, n);
                out.iter().map(|&p| form.cost(p as f64)).sum::<f64>() / n as f64
            })
        })
        .collect()
}

/// Trains each code's φ for `c.epochs` full-batch epochs: the expert steps
/// coded z against the nominal steps of code z (plus `replay` past
/// iterations' nominal steps), and, with `negatives` w > 0, the expert steps
/// coded otherwise as w·mean BCE(φ_z, 0): what another type's experts do is
/// taken as infeasible for z (the reference's `use_expert_negative`).
#[allow(clippy::too_many_arguments)]
pub fn train_phis<L: ConstraintLoss>(
    phis: &mut [NativeMlp],
    opts: &mut [Adam],
    c: &ConstraintParams,
    loss: &L,
    it: u32,
    expert_x: &[f32],
    expert_traj: &[usize],
    expert_codes: &[usize],
    nom_x: &[f32],
    nom_code: &[usize],
    nom_traj: &[usize],
    replay: &mut [Vec<NominalSet>],
    keep_past: usize,
    negatives: f64,
    d: usize,
    metrics: &mut Vec<(String, f64)>,
) -> Result<(), MethodError> {
    let lr = c.lr * c.lr_decay.powi(it as i32);
    for (z, (phi, opt)) in phis.iter_mut().zip(opts.iter_mut()).enumerate() {
        // Expert rows of z, with trajectory indices renumbered from 0.
        let mut ex = Vec::new();
        let mut eb = StepBatch {
            cell: vec![],
            n: 0,
            traj: vec![],
            n_traj: 0,
        };
        let mut last_traj = usize::MAX;
        for t in 0..expert_codes.len() {
            if expert_codes[t] != z {
                continue;
            }
            if expert_traj[t] != last_traj {
                last_traj = expert_traj[t];
                eb.n_traj += 1;
            }
            ex.extend_from_slice(&expert_x[t * d..(t + 1) * d]);
            eb.traj.push(eb.n_traj - 1);
            eb.n += 1;
        }
        // This iteration's nominal rows of z (with each row's trajectory,
        // numbered from 0), then the kept past ones.
        let mut now = NominalSet::default();
        let mut last = usize::MAX;
        for t in 0..nom_code.len() {
            if nom_code[t] != z {
                continue;
            }
            if nom_traj[t] != last {
                last = nom_traj[t];
                now.n_traj += 1;
            }
            now.rows.extend_from_slice(&nom_x[t * d..(t + 1) * d]);
            now.traj.push(now.n_traj - 1);
        }
        replay[z].push(now);
        if replay[z].len() > keep_past + 1 {
            replay[z].remove(0);
        }
        let mut nx = Vec::new();
        let mut nb = StepBatch {
            cell: vec![],
            n: 0,
            traj: vec![],
            n_traj: 0,
        };
        for set in &replay[z] {
            nb.traj.extend(set.traj.iter().map(|&i| nb.n_traj + i));
            nb.n_traj += set.n_traj;
            nb.n += set.traj.len();
            nx.extend_from_slice(&set.rows);
        }
        metrics.push((format!("ident/assigned_steps/code{z}"), eb.n as f64));
        if eb.n == 0 || nb.n == 0 {
            continue;
        }
        // The other codes' expert rows, only when they carry weight (so a run
        // without negatives computes exactly what it did before they existed).
        let mut ox = Vec::new();
        if negatives > 0.0 {
            for t in 0..expert_codes.len() {
                if expert_codes[t] != z {
                    ox.extend_from_slice(&expert_x[t * d..(t + 1) * d]);
                }
            }
        }
        let n_other = ox.len() / d.max(1);
        opt.set_lr(lr);
        let mut all = ex.clone();
        all.extend_from_slice(&nx);
        all.extend_from_slice(&ox);
        let n_all = eb.n + nb.n + n_other;
        let phi0 = phi.forward(&nx, nb.n);
        let state = loss.begin(&phi0, &nb);
        let mut last_loss = f64::NAN;
        let mut epochs = 0usize;
        for _ in 0..c.epochs {
            let mut res: Option<f64> = None;
            let (_, g) = phi.forward_then_grad(&all, n_all, |out| {
                let (pe, rest) = out.split_at(eb.n);
                let (pn, po) = rest.split_at(nb.n);
                match loss.grad(&state, pe, &eb, pn, &nb, c.reg) {
                    Some((l, ge, gn, _)) => {
                        let (ln, go) = negative_bce(po, negatives);
                        res = Some(l + ln);
                        [ge, gn, go].concat()
                    }
                    None => vec![0.0; n_all],
                }
            });
            let Some(l) = res else { break };
            if !l.is_finite() {
                return Err(MethodError::Numerical(format!(
                    "constraint loss of code {z} is {l} at iteration {}",
                    it + 1
                )));
            }
            phi.apply_grad(&g, opt)
                .map_err(|e| MethodError::Other(e.to_string()))?;
            last_loss = l;
            epochs += 1;
        }
        metrics.push((format!("train/loss/code{z}"), last_loss));
        metrics.push((format!("train/epochs/code{z}"), epochs as f64));
        let pe = phi.forward(&ex, eb.n);
        let pn = phi.forward(&nx, nb.n);
        metrics.push((format!("train/phi_expert/code{z}"), mean(&pe)));
        metrics.push((format!("train/phi_nominal/code{z}"), mean(&pn)));
        if n_other > 0 {
            let po = phi.forward(&ox, n_other);
            metrics.push((format!("train/phi_other_experts/code{z}"), mean(&po)));
        }
    }
    Ok(())
}
