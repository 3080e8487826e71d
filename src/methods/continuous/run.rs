//! The phases of one outer iteration of the continuous loop, each a method
//! of [`Run`]: forward (PPO-Lagrangian per code), nominal episodes,
//! identification, φ, augmentation, evaluation and the checkpoint.

use super::episode::{record_episode, EpisodeRecord, PhiCost};
use super::model::{Shaping, ShapingKind};
use super::phi::{expert_budgets, train_phis};
use super::setup::{other, Envs, Setup};
use super::state::{adam, LoopState};
use super::Model;
use crate::eval;
use crate::methods::engine::{Identify, Metrics};
use crate::methods::kit::augment::{probing_sets, Augment};
use crate::methods::kit::identify::{
    identify, traj_codes, ExpertSteps, Identifier, IdentifierData, TrajectoryScore,
};
use crate::methods::kit::loss::ConstraintLoss;
use crate::methods::params::MultiParams;
use crate::methods::{MethodError, RunOutput};
use crate::nn::Cfde;
use crate::rl::ppo::RewardShaper;

/// One iteration's nominal episodes: every step's standardised row, code
/// and trajectory.
pub struct Nominal {
    pub x: Vec<f32>,
    /// The rows as the identifier sees them (multi-modal methods only).
    pub ident_x: Vec<f32>,
    pub code: Vec<usize>,
    pub traj: Vec<usize>,
}

/// A continuous run: its set-up, its environments, φ's loss and the state
/// carried across iterations; the last evaluation is kept for the artifacts.
pub struct Run<'a, L> {
    pub s: &'a Setup<'a>,
    pub envs: Envs,
    pub loss: &'a L,
    pub st: LoopState,
    pub last_eval: Vec<(usize, EpisodeRecord)>,
    pub out: RunOutput,
}

impl<L: ConstraintLoss> Run<'_, L> {
    /// Forward: PPO-Lagrangian per code under its learned cost, shaped by
    /// the augmentation of the previous iteration.
    pub fn train_policies(&mut self, metrics: &mut Metrics) -> Result<(), MethodError> {
        let s = self.s;
        let st = &mut self.st;
        for z in 0..s.n_codes {
            s.ctx.check_cancel()?;
            let cost = PhiCost {
                phi: &st.phis[z],
                norm: &s.phi_norm,
                form: s.cp.cost,
            };
            let shaping = match (s.design.augment, s.multi, &st.model) {
                (Some(Augment::Contrastive), Some(mp), _) if st.have_augment => Some(Shaping {
                    norm: &s.norm,
                    weight: mp.weight,
                    kind: ShapingKind::Contrastive(&st.probing, mp.contrastive_form),
                }),
                (Some(Augment::LogPosterior), Some(mp), Some(m)) if st.have_augment => {
                    Some(Shaping {
                        norm: &s.ident_norm,
                        weight: mp.weight,
                        kind: ShapingKind::LogPosterior(m),
                    })
                }
                _ => None,
            };
            let stats = st.agents[z]
                .learn(
                    &mut self.envs.train,
                    z,
                    s.cp.forward_steps as usize,
                    &cost,
                    shaping.as_ref().map(|s| s as &dyn RewardShaper),
                    &mut st.forward_rngs[z],
                    &mut |_| {},
                )
                .map_err(|e| match e {
                    crate::rl::ppo::RlError::NonFinite { .. } => {
                        MethodError::Numerical(e.to_string())
                    }
                    e => other(&e),
                })?;
            st.env_steps_total += stats.env_steps;
            metrics.push((format!("solver/nu/code{z}"), stats.nu));
            metrics.push((format!("solver/mean_cost/code{z}"), stats.mean_rollout_cost));
        }
        metrics.push(("train/env_steps".into(), st.env_steps_total as f64));
        Ok(())
    }

    /// Nominal episodes, codes alternating (i mod L), stochastic actions.
    pub fn sample(&mut self, metrics: &mut Metrics) -> Result<Nominal, MethodError> {
        let s = self.s;
        let mut episodes: Vec<(usize, EpisodeRecord)> = Vec::with_capacity(s.p.sample_rollouts);
        for i in 0..s.p.sample_rollouts {
            let z = i % s.n_codes;
            let r = record_episode(
                &self.st.agents[z],
                self.envs.eval.as_mut(),
                z,
                false,
                &mut self.st.sample_rng,
            )?;
            episodes.push((z, r));
        }
        let mut x: Vec<f32> = Vec::new();
        let mut code: Vec<usize> = Vec::new();
        let mut traj: Vec<usize> = Vec::new();
        for (i, (z, r)) in episodes.iter().enumerate() {
            x.extend_from_slice(&r.x);
            code.extend(std::iter::repeat_n(*z, r.len()));
            traj.extend(std::iter::repeat_n(i, r.len()));
        }
        s.norm.apply(&mut x);
        metrics.push(("train/nominal_steps".into(), code.len() as f64));
        // Where each code's nominal episodes end along the root x: which way
        // its policy runs when the identifier fits it (a diagnostic).
        for z in 0..s.n_codes {
            let ends: Vec<f64> = episodes
                .iter()
                .filter(|(c, _)| *c == z)
                .filter_map(|(_, r)| r.positions.last().map(|&v| v as f64))
                .collect();
            if !ends.is_empty() {
                let mean = ends.iter().sum::<f64>() / ends.len() as f64;
                metrics.push((format!("train/nominal_final_x/code{z}"), mean));
            }
        }
        let ident_x = if self.st.model.is_some() {
            s.ident_norm.view(&x).into_owned()
        } else {
            Vec::new()
        };
        Ok(Nominal {
            x,
            ident_x,
            code,
            traj,
        })
    }

    /// The identifier trains on the nominal pairs and their codes (and,
    /// with `identifier_data: with_experts`, the experts under the last
    /// round's codes).
    pub fn train_model(
        &mut self,
        mp: &MultiParams,
        it: u32,
        nom: &Nominal,
        prev_codes: &[usize],
        metrics: &mut Metrics,
    ) -> Result<(), MethodError> {
        let s = self.s;
        let st = &mut self.st;
        let ident_nom_x = &nom.ident_x;
        let (x, codes) = match mp.identifier_data {
            IdentifierData::Nominal => (ident_nom_x.to_vec(), nom.code.clone()),
            IdentifierData::WithExperts => (
                ident_nom_x
                    .iter()
                    .chain(s.ident_expert_x.iter())
                    .copied()
                    .collect(),
                nom.code
                    .iter()
                    .copied()
                    .chain(s.expert_traj.iter().map(|&i| prev_codes[i]))
                    .collect(),
            ),
        };
        let m = st.model.as_mut().ok_or_else(no_model)?;
        if let (Model::Density(f, opt, _), Some(dp)) = (&mut *m, mp.density.as_ref()) {
            if dp.reinit && it > 0 {
                // A fresh model per round: it fits this round's nominal
                // data alone, with no inertia from earlier policies.
                let spec = f.spec().clone();
                *f = Cfde::new(&spec, s.ctx.seeds.seed(&format!("density/init/{}", it + 1)))
                    .map_err(|e| other(&e))?;
                *opt = adam(dp.lr);
            }
            opt.set_lr(dp.lr * dp.lr_decay.powi(it as i32));
        }
        let l = m.train(&x, &codes, s.cp.identifier_batch, &mut st.ident_rng)?;
        if let Some(dims) = &s.ident_norm.zeroed_dims {
            metrics.push(("ident/inputs_kept".into(), (s.d - dims.len()) as f64));
        }
        metrics.push((m.loss_metric().into(), l));
        Ok(())
    }

    /// What identification reads: the identifier's scores of the expert
    /// steps; with labels, what each way of scoring a trajectory would
    /// identify from the same density (a diagnostic, to `metrics`).
    pub fn expert_scores(&self, metrics: &mut Metrics) -> Result<Identify<'_>, MethodError> {
        let s = self.s;
        let mp = s.multi.ok_or_else(no_model)?;
        let m = self.st.model.as_ref().ok_or_else(no_model)?;
        let scores = m.scores(&s.ident_expert_x, s.expert_traj.len());
        if let (Some(labels), Model::Density(..)) = (&s.labels, m) {
            for (name, score) in [
                ("sum", TrajectoryScore::Sum),
                ("votes", TrajectoryScore::Votes),
            ] {
                let sc = identify(
                    Identifier::Density,
                    mp.assignment,
                    score,
                    &scores,
                    &s.expert_traj,
                    s.n_demos,
                    s.n_codes,
                );
                let tc = traj_codes(&sc, &s.expert_traj, s.n_demos, s.n_codes);
                let (_, acc) = eval::best_matching(&tc, labels, s.n_types);
                metrics.push((format!("ident/accuracy_if/{name}"), acc));
            }
        }
        // Both diagnostics were refused at set-up for a set without labels.
        Ok(Identify {
            mp,
            identifier: s.identifier(),
            scores,
            experts: ExpertSteps {
                traj_of_step: &s.expert_traj,
                n_traj: s.n_demos,
                labels: s.labels.as_deref(),
                step_labels: s.step_labels.as_deref(),
            },
        })
    }

    /// φ per code on the per-step codes (a step-level identifier's own),
    /// then the experts' budgets.
    pub fn fit_codes(
        &mut self,
        mp: &MultiParams,
        it: u32,
        nom: &Nominal,
        step_codes: &[usize],
        metrics: &mut Metrics,
    ) -> Result<(), MethodError> {
        let s = self.s;
        let st = &mut self.st;
        let phi_nom_x = s.phi_norm.view(&nom.x);
        train_phis(
            &mut st.phis,
            &mut st.phi_opts,
            &s.p.constraint,
            self.loss,
            it,
            &s.phi_expert_x,
            &s.expert_traj,
            step_codes,
            &phi_nom_x,
            &nom.code,
            &nom.traj,
            &mut st.replay,
            mp.nominal_replay,
            mp.expert_negatives,
            s.d,
            metrics,
        )?;
        if s.cp.expert_budget {
            let budgets = expert_budgets(&st.phis, &s.phi_expert_x, step_codes, s.d, s.cp.cost);
            for (z, b) in budgets.into_iter().enumerate() {
                // A code with no identified experts keeps its last budget.
                if let Some(b) = b {
                    st.agents[z]
                        .set_budget(b)
                        .map_err(|e| MethodError::Numerical(e.to_string()))?;
                }
                metrics.push((
                    format!("solver/budget/code{z}"),
                    st.agents[z].config().budget,
                ));
            }
        }
        Ok(())
    }

    /// The augmentation for the next forward phase: the probing sets of
    /// the contrastive methods (the log-posterior needs nothing stored).
    pub fn probe(&mut self, nom: &Nominal, metrics: &mut Metrics) -> Result<(), MethodError> {
        let s = self.s;
        let st = &mut self.st;
        let ident_nom_x = &nom.ident_x;
        if let (Some(Augment::Contrastive), Some(mp)) = (s.design.augment, s.multi) {
            let m = st.model.as_ref().ok_or_else(no_model)?;
            let nom_scores = m.scores(ident_nom_x, nom.code.len());
            let cap = mp.n_probings.unwrap_or(usize::MAX);
            let d = s.d;
            st.probing = probing_sets(
                &nom.code,
                &nom.traj,
                &nom_scores,
                s.p.sample_rollouts,
                s.n_codes,
                cap,
                |t| nom.x[t * d..(t + 1) * d].to_vec(),
            );
            for (z, set) in st.probing.iter().enumerate() {
                metrics.push((format!("ident/probing/code{z}"), set.len() as f64));
            }
        }
        st.have_augment = true;
        Ok(())
    }

    /// φ of a single-constraint baseline: one for the whole mixture.
    pub fn fit_one(
        &mut self,
        it: u32,
        nom: &Nominal,
        metrics: &mut Metrics,
    ) -> Result<(), MethodError> {
        let s = self.s;
        let st = &mut self.st;
        let all = vec![0usize; s.expert_traj.len()];
        let phi_nom_x = s.phi_norm.view(&nom.x);
        train_phis(
            &mut st.phis,
            &mut st.phi_opts,
            &s.p.constraint,
            self.loss,
            it,
            &s.phi_expert_x,
            &s.expert_traj,
            &all,
            &phi_nom_x,
            &nom.code,
            &nom.traj,
            &mut st.replay,
            0,
            0.0,
            s.d,
            metrics,
        )
    }
}

/// An identifying design's loop state without its identifier model (a
/// checkpoint that does not fit the run).
pub fn no_model() -> MethodError {
    MethodError::Other("checkpoint: an identifying design has no identifier model".into())
}
