//! The PPO update: advantages, then clipped-surrogate epochs over shuffled minibatches.

use super::*;
use crate::seed::Rng;
use rand::RngCore;

/// Accumulated diagnostics of one update.
#[derive(Debug, Default)]
pub(super) struct UpdateAcc {
    pub(super) kl: f64,
    pub(super) clip: f64,
    pub(super) pl: f64,
    pub(super) vl: f64,
    pub(super) cvl: f64,
    pub(super) ent: f64,
    /// Minibatches whose policy loss was evaluated (including an early-stopped one).
    pub(super) evaluated: u64,
    pub(super) steps: u64,
    pub(super) epochs: u64,
    pub(super) early_stop: bool,
}

impl PpoLagrangian {
    /// Values of every stored input (one batched forward per net), then GAE.
    pub(super) fn compute_advantages(&self, buf: &mut Buffer) {
        let n = buf.len();
        let n_envs = buf.n_envs;
        let to64 = |v: Vec<f32>| -> Vec<f64> { v.into_iter().map(f64::from).collect() };
        let values = to64(self.vf.forward(&buf.inputs, n));
        let cvalues = to64(self.cvf.forward(&buf.inputs, n));
        let last_v = to64(self.vf.forward(&buf.last_inputs, n_envs));
        let last_cv = to64(self.cvf.forward(&buf.last_inputs, n_envs));
        let k = buf.terminal_rows.len();
        let mut term_v = vec![0.0; n];
        let mut term_cv = vec![0.0; n];
        if k > 0 {
            let tv = self.vf.forward(&buf.terminal_inputs, k);
            let tcv = self.cvf.forward(&buf.terminal_inputs, k);
            for (j, &row) in buf.terminal_rows.iter().enumerate() {
                term_v[row] = tv[j] as f64;
                term_cv[row] = tcv[j] as f64;
            }
        }
        let (g, l) = (self.cfg.gamma, self.cfg.gae_lambda);
        buf.adv = gae(
            &buf.rewards,
            &values,
            &buf.ends,
            &term_v,
            &last_v,
            n_envs,
            g,
            l,
        );
        let (g, l) = (self.cfg.cost_gamma, self.cfg.cost_gae_lambda);
        buf.cost_adv = gae(
            &buf.critic_costs,
            &cvalues,
            &buf.ends,
            &term_cv,
            &last_cv,
            n_envs,
            g,
            l,
        );
        buf.returns = buf.adv.iter().zip(&values).map(|(a, v)| a + v).collect();
        buf.cost_returns = buf
            .cost_adv
            .iter()
            .zip(&cvalues)
            .map(|(a, v)| a + v)
            .collect();
    }

    /// The PPO epochs over a filled buffer (advantages and targets computed).
    pub(super) fn update(&mut self, buf: &Buffer) -> Result<UpdateAcc, RlError> {
        let n = buf.len();
        let (in_dim, act_dim) = (buf.in_dim, buf.act_dim);
        let bs = self.cfg.batch_size.min(n).max(1);
        let (clip, nu, ent_coef) = (self.cfg.clip_range, self.nu, self.cfg.ent_coef);
        let (vf_coef, max_norm) = (self.cfg.vf_coef, self.cfg.max_grad_norm);
        let kl_limit = self.cfg.target_kl.map(|k| 1.5 * k);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut x = Vec::with_capacity(bs * in_dim);
        let mut acts = Vec::with_capacity(bs * act_dim);
        let (mut logp_old, mut adv, mut cadv) = (
            Vec::with_capacity(bs),
            Vec::with_capacity(bs),
            Vec::with_capacity(bs),
        );
        let (mut ret, mut cret) = (Vec::with_capacity(bs), Vec::with_capacity(bs));
        let mut mean64: Vec<f64> = Vec::with_capacity(bs * act_dim);
        let mut acc = UpdateAcc::default();
        let non_finite = |what: &str, update: u64| RlError::NonFinite {
            what: what.to_string(),
            update,
        };
        'epochs: for _ in 0..self.cfg.n_epochs {
            acc.epochs += 1;
            shuffle(&mut idx, &mut self.rng);
            for chunk in idx.chunks(bs) {
                let b = chunk.len();
                x.clear();
                acts.clear();
                logp_old.clear();
                adv.clear();
                cadv.clear();
                ret.clear();
                cret.clear();
                for &i in chunk {
                    x.extend_from_slice(&buf.inputs[i * in_dim..(i + 1) * in_dim]);
                    acts.extend_from_slice(&buf.actions[i * act_dim..(i + 1) * act_dim]);
                    logp_old.push(buf.logp[i]);
                    adv.push(buf.adv[i]);
                    cadv.push(buf.cost_adv[i]);
                    ret.push(buf.returns[i]);
                    cret.push(buf.cost_returns[i]);
                }
                if self.cfg.normalise_advantage && b > 1 {
                    let m = adv.iter().sum::<f64>() / b as f64;
                    let var = adv.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (b - 1) as f64;
                    let inv = 1.0 / (var.sqrt() + 1e-8);
                    for a in adv.iter_mut() {
                        *a = (*a - m) * inv;
                    }
                }
                let cm = cadv.iter().sum::<f64>() / b as f64;
                for a in cadv.iter_mut() {
                    *a -= cm;
                }

                // Policy.
                let log_std: Vec<f64> = self.log_std.iter().map(|&s| s as f64).collect();
                let mut out: Option<PolicyLoss> = None;
                let (_, mut g_pi) = self.pi.forward_then_grad(&x, b, |mean| {
                    mean64.clear();
                    mean64.extend(mean.iter().map(|&m| m as f64));
                    let mb = PolicyMinibatch {
                        actions: &acts,
                        logp_old: &logp_old,
                        adv: &adv,
                        cost_adv: &cadv,
                    };
                    let o = policy_loss(&mean64, &log_std, mb, nu, clip, ent_coef);
                    let g = o.d_mean.iter().map(|&d| d as f32).collect();
                    out = Some(o);
                    g
                });
                let Some(o) = out else {
                    return Err(non_finite("policy loss (not computed)", self.updates));
                };
                if !o.loss.is_finite() {
                    return Err(non_finite("policy loss", self.updates));
                }
                acc.evaluated += 1;
                acc.kl += o.approx_kl;
                acc.clip += o.clip_fraction;
                acc.pl += o.loss;
                acc.ent += o.entropy;
                if kl_limit.is_some_and(|lim| o.approx_kl > lim) {
                    acc.early_stop = true;
                    break 'epochs;
                }
                let mut g_ls: Vec<f32> = o.d_log_std.iter().map(|&d| d as f32).collect();
                let norm = clip_grad_norm(&mut [&mut g_pi, &mut g_ls], max_norm);
                if !norm.is_finite() {
                    return Err(non_finite("policy gradient", self.updates));
                }
                self.pi.apply_grad(&g_pi, &mut self.opt_pi)?;
                let mut ls = [std::mem::take(&mut self.log_std)];
                self.opt_log_std.step(&mut ls, &[g_ls]);
                let [ls] = ls;
                self.log_std = ls;

                // Reward and cost values.
                let mut vl = 0.0;
                let (_, mut g_vf) = self.vf.forward_then_grad(&x, b, |v| {
                    let (l, g) = value_loss(v, &ret, vf_coef);
                    vl = l;
                    g
                });
                let mut cvl = 0.0;
                let (_, mut g_cvf) = self.cvf.forward_then_grad(&x, b, |v| {
                    let (l, g) = value_loss(v, &cret, vf_coef);
                    cvl = l;
                    g
                });
                let n1 = clip_grad_norm(&mut [&mut g_vf], max_norm);
                let n2 = clip_grad_norm(&mut [&mut g_cvf], max_norm);
                if !(n1.is_finite() && n2.is_finite()) {
                    return Err(non_finite("value gradient", self.updates));
                }
                self.vf.apply_grad(&g_vf, &mut self.opt_vf)?;
                self.cvf.apply_grad(&g_cvf, &mut self.opt_cvf)?;
                acc.vl += vl;
                acc.cvl += cvl;
                acc.steps += 1;
            }
        }
        self.updates += 1;
        Ok(acc)
    }
}

/// Fisher–Yates with indices from 53-bit uniforms (pinned by this code and ChaCha8).
pub(super) fn shuffle(idx: &mut [usize], rng: &mut Rng) {
    for i in (1..idx.len()).rev() {
        let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let j = ((u * (i + 1) as f64) as usize).min(i);
        idx.swap(i, j);
    }
}
