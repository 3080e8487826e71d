//! The state of a multi-modal Gridworld run and the phases of one outer
//! iteration, each a method of [`Run`]: nominal trajectories, the
//! identifier's training, identification, φ per code, the augmentation, the
//! exact forward solve per code, evaluation, and the artifacts at the end.

use super::setup::Setup;
use super::state::{bad, LoopState, SavedModel};
use super::MultiMapArtifact;
use crate::envs::gridworld::mdp::{rollout, Trajectory};
use crate::eval::{self, oracle};
use crate::methods::engine::{Identify, Metrics, Phases, Shared};
use crate::methods::kit::augment::{
    contrastive_score, probing_sets, return_std, Augment, ContrastiveForm, ContrastiveScale,
};
use crate::methods::kit::grid::{expert_discounted_cost, phi_map, step_features, FEATURES};
use crate::methods::kit::identify::{
    distinct_rows, softmax_xent, Distinct, ExpertSteps, IdentifierData,
};
use crate::methods::kit::loss::{eq7_loss, Bce, ConstraintLoss, ConstraintLossKind, NO_STEPS};
use crate::methods::kit::model::Model;
use crate::methods::kit::output::{
    json, IdentificationArtifact, ModelArtifact, TrajectoriesArtifact,
};
use crate::methods::{MethodError, RunOutput};
use crate::nn::{Adam, AdamConfig, Mlp};
use crate::rl::ppo::RngState;
use crate::seed::Rng;

fn adam(lr: f64) -> Adam {
    Adam::new(AdamConfig {
        lr,
        ..Default::default()
    })
}

/// One iteration's nominal trajectories and, per step, what the phases read.
pub struct Nominal {
    trajs: Vec<(usize, Trajectory)>,
    /// Every step's features (the contrastive score's) and encoding (the
    /// identifier's).
    x: Vec<f32>,
    id: Vec<f32>,
    code: Vec<usize>,
    traj: Vec<usize>,
    /// Each step's next cell (φ's input).
    next: Vec<usize>,
}

/// What a run carries from one iteration to the next.
pub struct Run<'a> {
    s: &'a Setup<'a>,
    phis: Vec<Mlp>,
    phi_opts: Vec<Adam>,
    model: Model<Mlp>,
    /// Each code's policy (action probabilities per state) and ν, carried
    /// across iterations.
    probs: Vec<Vec<f64>>,
    nu: Vec<f64>,
    sample_rng: Rng,
    noise_rng: Rng,
    eval_rng: Rng,
    /// Per code, the last iterations' nominal next cells and trajectory counts.
    replay: Vec<Vec<(Vec<usize>, usize)>>,
    /// This iteration's augmentation per code, per (state, action) of the MDP.
    aug: Vec<Vec<f64>>,
    last_trajs: Vec<Trajectory>,
    out: RunOutput,
}

impl<'a> Run<'a> {
    /// The state before the first iteration: every model from its own seed,
    /// and each code's policy for the true reward under its untrained φ.
    pub fn new(s: &'a Setup<'a>) -> Result<Run<'a>, MethodError> {
        let (ctx, n_codes) = (s.ctx, s.n_codes);
        let phis: Vec<Mlp> = (0..n_codes)
            .map(|z| Mlp::new(&s.phi_spec, ctx.seeds.seed(&format!("phi/init/{z}"))))
            .collect();
        let phi_opts: Vec<Adam> = (0..n_codes).map(|_| adam(s.p.constraint.lr)).collect();
        let model: Model<Mlp> = Model::build(
            s.design.identifier,
            s.mp,
            s.id_dim,
            n_codes,
            &ctx.seeds,
            adam,
            Mlp::try_new,
        )?;
        let (probs, nu): (Vec<Vec<f64>>, Vec<f64>) = phis
            .iter()
            .map(|phi| {
                let sol = s.solve(&phi_map(phi, s.map), &s.tables.reward, s.sp.budget, None);
                (sol.probs, sol.nu)
            })
            .unzip();
        Ok(Run {
            s,
            phis,
            phi_opts,
            model,
            probs,
            nu,
            sample_rng: ctx.seeds.rng("nominal"),
            noise_rng: ctx.seeds.rng("dequantise"),
            eval_rng: ctx.seeds.rng("eval"),
            replay: vec![Vec::new(); n_codes],
            aug: Vec::new(),
            last_trajs: Vec::new(),
            out: RunOutput::default(),
        })
    }

    /// Nominal trajectories, codes alternating (i mod L).
    fn sample(&mut self) -> Nominal {
        let (s, map) = (self.s, self.s.map);
        let trajs: Vec<(usize, Trajectory)> = (0..s.p.sample_rollouts)
            .map(|i| {
                let z = i % s.n_codes;
                (z, rollout(map, &self.probs[z], &mut self.sample_rng))
            })
            .collect();
        let refs: Vec<&Trajectory> = trajs.iter().map(|(_, t)| t).collect();
        let x = step_features(map, &refs);
        let id = s.enc.steps(map, &refs);
        let (mut code, mut traj, mut next) = (Vec::new(), Vec::new(), Vec::new());
        for (i, (z, t)) in trajs.iter().enumerate() {
            for &c in &t.cells[1..] {
                code.push(*z);
                traj.push(i);
                next.push(map.index(c));
            }
        }
        Nominal {
            trajs,
            x,
            id,
            code,
            traj,
            next,
        }
    }

    /// The identifier's training rows: the nominal pairs with their codes
    /// (and, with `identifier_data: with_experts`, the experts under the
    /// last round's codes), as distinct rows weighted by frequency.
    fn identifier_rows(&self, nom: &Nominal, shared: &Shared) -> Distinct {
        let (s, map) = (self.s, self.s.map);
        let mut key = Vec::new();
        for (_, t) in &nom.trajs {
            for s in 0..t.cells.len() - 1 {
                key.push((map.index(t.cells[s]), t.actions[s]));
            }
        }
        match s.mp.identifier_data {
            IdentifierData::Nominal => distinct_rows(&key, &nom.id, s.id_dim, &nom.code),
            IdentifierData::WithExperts => {
                let keys: Vec<(usize, usize)> = key.iter().chain(&s.expert_key).copied().collect();
                let x: Vec<f32> = nom.id.iter().chain(&s.expert_id).copied().collect();
                let codes: Vec<usize> = nom
                    .code
                    .iter()
                    .copied()
                    .chain(s.expert_traj.iter().map(|&i| shared.rounds.prev_codes[i]))
                    .collect();
                distinct_rows(&keys, &x, s.id_dim, &codes)
            }
        }
    }

    /// The identifier's training on the generated pairs and their codes.
    fn train_model(
        &mut self,
        iter: u32,
        distinct: &Distinct,
        metrics: &mut Metrics,
    ) -> Result<(), MethodError> {
        let (s, map) = (self.s, self.s.map);
        let n_distinct = distinct.codes.len();
        match &mut self.model {
            Model::Density(m, opt, epochs) => {
                let mut nll = f32::NAN;
                let w32: Vec<f32> = distinct.weights.iter().map(|&w| w as f32).collect();
                for _ in 0..*epochs {
                    // Fresh noise per distinct row and epoch: in expectation the
                    // same dequantised likelihood as noising every step.
                    let mut x = distinct.x.clone();
                    s.enc.dequantise(map, &mut x, &mut self.noise_rng);
                    nll = m.train_step_weighted(&x, &distinct.codes, &w32, n_distinct, opt);
                }
                if !nll.is_finite() {
                    return Err(MethodError::Numerical(format!(
                        "density NLL is {nll} at iteration {iter}"
                    )));
                }
                metrics.push(("density/nll".into(), nll as f64));
            }
            Model::Classifier(m, opt, epochs) => {
                let mut loss = f64::NAN;
                for _ in 0..*epochs {
                    let logits = m.forward(&distinct.x, n_distinct);
                    let (l, g) =
                        softmax_xent(&logits, &distinct.codes, &distinct.weights, s.n_codes);
                    m.backward_step(&distinct.x, n_distinct, &g, opt);
                    loss = l;
                }
                metrics.push(("classifier/xent".into(), loss));
            }
        }
        Ok(())
    }

    /// φ_z per code: expert steps identified as z against nominal steps of z.
    fn fit_codes(
        &mut self,
        it: u32,
        nom: &Nominal,
        step_codes: &[usize],
        metrics: &mut Metrics,
    ) -> Result<(), MethodError> {
        let s = self.s;
        let lr = s.p.constraint.lr * s.p.constraint.lr_decay.powi(it as i32);
        for z in 0..s.n_codes {
            let e_cells: Vec<usize> = (0..s.expert_steps)
                .filter(|&t| step_codes[t] == z)
                .map(|t| s.expert_next[t])
                .collect();
            let mut e_trajs: Vec<usize> = (0..s.expert_steps)
                .filter(|&t| step_codes[t] == z)
                .map(|t| s.expert_traj[t])
                .collect();
            e_trajs.dedup();
            let now: Vec<usize> = (0..nom.code.len())
                .filter(|&t| nom.code[t] == z)
                .map(|t| nom.next[t])
                .collect();
            let now_traj = nom.trajs.iter().filter(|(c, _)| *c == z).count();
            // Nominal replay: the last `nominal_replay` iterations' nominal steps
            // of code z stay in its loss (0 = only the current policy's, eq. 7).
            self.replay[z].push((now, now_traj));
            if self.replay[z].len() > s.mp.nominal_replay + 1 {
                self.replay[z].remove(0);
            }
            let n_cells_z: Vec<usize> =
                self.replay[z].iter().flat_map(|(c, _)| c.clone()).collect();
            let n_traj_z: usize = self.replay[z].iter().map(|(_, n)| n).sum();
            metrics.push((format!("ident/assigned/code{z}"), e_trajs.len() as f64));
            if e_cells.is_empty() {
                // Nothing identified as z: its constraint has no evidence this round.
                continue;
            }
            self.phi_opts[z].set_lr(lr);
            let last = self.fit_phi(z, it + 1, &e_cells, e_trajs.len(), &n_cells_z, n_traj_z)?;
            metrics.push((format!("train/loss/code{z}"), last));
        }
        Ok(())
    }

    /// φ_z's epochs on its expert cells against its nominal cells; the last
    /// epoch's loss.
    fn fit_phi(
        &mut self,
        z: usize,
        iter: u32,
        e_cells: &[usize],
        n_traj_e: usize,
        n_cells: &[usize],
        n_traj_n: usize,
    ) -> Result<f64, MethodError> {
        let (s, map) = (self.s, self.s.map);
        let reg = s.p.constraint.reg;
        let mut last = f64::NAN;
        for _ in 0..s.p.constraint.epochs {
            let phi_c = self.phis[z].forward_one_hot();
            let pe: Vec<f32> = e_cells.iter().map(|&c| phi_c[c]).collect();
            let pn: Vec<f32> = n_cells.iter().map(|&c| phi_c[c]).collect();
            let (l, ge, gn) = match s.mp.constraint_loss {
                ConstraintLossKind::Me => eq7_loss(&pe, n_traj_e, &pn, n_traj_n, reg),
                ConstraintLossKind::Bce => {
                    match Bce.grad(&(), &pe, &NO_STEPS, &pn, &NO_STEPS, reg) {
                        Some((l, ge, gn, _)) => (l, ge, gn),
                        // BCE has no early stop; keep φ as it is if it ever had one.
                        None => break,
                    }
                }
            };
            if !l.is_finite() {
                return Err(MethodError::Numerical(format!(
                    "constraint loss of code {z} is {l} at iteration {iter}"
                )));
            }
            // Steps share φ per cell, so the gradient sums per cell exactly.
            let mut g = vec![0.0f32; map.n_cells()];
            for (&c, &x) in e_cells.iter().zip(&ge).chain(n_cells.iter().zip(&gn)) {
                g[c] += x;
            }
            self.phis[z].backward_step_one_hot(&g, &mut self.phi_opts[z]);
            last = l;
        }
        Ok(last)
    }

    /// Each code's augmentation of the reward, per (state, action) of
    /// the MDP: the contrastive score over probing sets or the log-posterior.
    fn augmentation(&self, nom: &Nominal, metrics: &mut Metrics) -> Vec<Vec<f64>> {
        let (s, mp, n_codes) = (self.s, self.s.mp, self.s.n_codes);
        match s.design.augment {
            Augment::Contrastive => {
                let nom_scores = self.model.scores(&nom.id, nom.code.len());
                let steps: Vec<[f32; FEATURES]> = nom
                    .x
                    .chunks(FEATURES)
                    .map(|c| [c[0], c[1], c[2], c[3]])
                    .collect();
                let cap = mp.n_probings.unwrap_or(usize::MAX);
                // Only code z's generated trajectories (D̂_z) are searched.
                let probing: Vec<Vec<[f32; FEATURES]>> = probing_sets(
                    &nom.code,
                    &nom.traj,
                    &nom_scores,
                    s.p.sample_rollouts,
                    n_codes,
                    cap,
                    |t| steps[t],
                );
                for (z, v) in probing.iter().enumerate() {
                    metrics.push((format!("ident/probing/code{z}"), v.len() as f64));
                }
                let mut per_step = match mp.contrastive_form {
                    ContrastiveForm::Information => 1.0 - s.sp.gamma,
                    _ => 1.0,
                };
                if mp.contrastive_scale == ContrastiveScale::ReturnStd {
                    let refs: Vec<&Trajectory> = nom.trajs.iter().map(|(_, t)| t).collect();
                    let sd = return_std(&refs, s.sp.gamma);
                    metrics.push(("ident/return_std".into(), sd));
                    per_step *= sd;
                }
                (0..n_codes)
                    .map(|z| {
                        s.table_x
                            .chunks(FEATURES)
                            .map(|x| {
                                per_step * contrastive_score(x, &probing, z, mp.contrastive_form)
                            })
                            .collect()
                    })
                    .collect()
            }
            Augment::LogPosterior => {
                let post = self.model.log_posterior(&s.table_id, s.n_table);
                (0..n_codes)
                    .map(|z| (0..s.n_table).map(|i| post[i * n_codes + z]).collect())
                    .collect()
            }
        }
    }
}

impl Run<'_> {
    /// Forward solve per code (ν_z and π_z carried across iterations)
    /// under r + α₁·augmentation and the learned cost 1 − φ_z.
    fn solve(
        &mut self,
        iter: u32,
        aug: &[Vec<f64>],
        tcodes: &[usize],
        metrics: &mut Metrics,
    ) -> Result<(), MethodError> {
        let (s, map, sp) = (self.s, self.s.map, self.s.sp);
        let w = s.mp.weight;
        for (z, aug_z) in aug.iter().enumerate() {
            let reward: Vec<f64> = s
                .tables
                .reward
                .iter()
                .zip(aug_z)
                .map(|(r, a)| r + w * a)
                .collect();
            if reward.iter().any(|r| !r.is_finite()) {
                return Err(MethodError::Numerical(format!(
                    "augmented reward of code {z} is not finite at iteration {iter}"
                )));
            }
            let ph = phi_map(&self.phis[z], map);
            let budget = if sp.expert_budget {
                // The experts are feasible by assumption: code z may incur as
                // much discounted learned cost as its identified experts do.
                let mine: Vec<&Trajectory> = s
                    .experts
                    .iter()
                    .zip(tcodes)
                    .filter(|(_, &c)| c == z)
                    .map(|(t, _)| *t)
                    .collect();
                expert_discounted_cost(map, &ph, &mine, sp)
            } else {
                sp.budget
            };
            metrics.push((format!("solver/budget/code{z}"), budget));
            let warm = Some((self.probs[z].clone(), self.nu[z]));
            let sol = s.solve(&ph, &reward, budget, warm);
            metrics.extend(sol.metrics(&format!("/code{z}")));
            self.probs[z] = sol.probs;
            self.nu[z] = sol.nu;
        }
        Ok(())
    }

    /// Evaluation: each true type with its matched code.
    fn judge(&mut self, iter: u32, agent_for_type: &[usize], metrics: &mut Metrics) {
        let (s, map, ctx) = (self.s, self.s.map, self.s.ctx);
        let policies: Vec<Vec<f64>> = self.probs.clone();
        let aft: Vec<Option<usize>> = agent_for_type.iter().map(|&c| Some(c)).collect();
        let (episodes, trajs) = eval::evaluate(
            map,
            &policies,
            &aft,
            ctx.eval_episodes,
            ctx.eval_deterministic,
            &mut self.eval_rng,
        );
        let sums = eval::summarize(&episodes, s.n_types);
        for (k, sm) in sums.iter().enumerate() {
            metrics.push((format!("eval/violation_rate/type{k}"), sm.violation_rate));
            metrics.push((format!("eval/feasible_reward/type{k}"), sm.feasible_reward));
            metrics.push((format!("eval/reach_rate/type{k}"), sm.reach_rate));
            let ph = phi_map(&self.phis[agent_for_type[k]], map);
            metrics.push((
                format!("recovery/iou/type{k}"),
                eval::constraint_iou(&ph, &map.unsafe_mask(k)),
            ));
            let last = iter == s.p.iterations;
            metrics.extend(oracle::metrics(
                &ph,
                &s.recoverable[k],
                &map.unsafe_mask(k),
                k,
                last,
            ));
        }
        if iter == s.p.iterations {
            self.out.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            self.last_trajs = trajs;
        }
    }

    /// The run's output, with its artifacts ordered by true type (code
    /// `agent_for_type[k]` for type k).
    fn output(self, shared: Shared) -> Result<RunOutput, MethodError> {
        let (s, map) = (self.s, self.s.map);
        let mut out = self.out;
        out.metrics = shared.metrics;
        let aft = &shared.agent_for_type;
        let cost: Vec<Vec<f64>> = aft
            .iter()
            .map(|&c| {
                phi_map(&self.phis[c], map)
                    .iter()
                    .map(|f| 1.0 - f)
                    .collect()
            })
            .collect();
        out.artifacts.push(json(
            "constraint_map",
            "constraint_map",
            &MultiMapArtifact {
                rows: map.rows,
                cols: map.cols,
                cost,
                nu: aft.iter().map(|&c| self.nu[c]).collect(),
                agent_for_type: aft.iter().map(|&c| Some(c)).collect(),
                map,
                oracle: &s.recoverable,
            },
        )?);
        // evaluate() emits `eval_episodes` trajectories per type, in type order.
        let per_type: Vec<Vec<Vec<(usize, usize)>>> = self
            .last_trajs
            .chunks(s.ctx.eval_episodes.max(1))
            .map(|c| c.iter().map(|t| t.cells.clone()).collect())
            .collect();
        out.artifacts.push(json(
            "trajectories",
            "trajectories",
            &TrajectoriesArtifact { agents: per_type },
        )?);
        out.artifacts.push(json(
            "identification",
            "identification",
            &IdentificationArtifact {
                codes: shared.rounds.history,
                labels: Some(s.labels.clone()),
            },
        )?);
        for (z, phi) in self.phis.iter().enumerate() {
            out.artifacts.push(json(
                &format!("phi/code{z}"),
                "model_weights",
                &ModelArtifact {
                    spec: s.phi_spec.clone(),
                    params: phi.params(),
                },
            )?);
        }
        Ok(out)
    }
}

impl Run<'_> {
    /// The state after an iteration, as a checkpoint.
    fn state(&self) -> LoopState {
        let model = match &self.model {
            Model::Density(m, opt, _) => SavedModel::Density(m.params(), opt.clone()),
            Model::Classifier(m, opt, _) => SavedModel::Classifier(m.params(), opt.clone()),
        };
        LoopState {
            phis: self.phis.iter().map(Mlp::params).collect(),
            phi_opts: self.phi_opts.clone(),
            model,
            probs: self.probs.clone(),
            nu: self.nu.clone(),
            sample_rng: RngState::of(&self.sample_rng),
            noise_rng: RngState::of(&self.noise_rng),
            eval_rng: RngState::of(&self.eval_rng),
            replay: self.replay.clone(),
        }
    }

    /// This fresh run brought to the state of a checkpoint it wrote; refused
    /// unless its shapes are those this run's configuration builds.
    fn restore_state(&mut self, st: LoopState) -> Result<(), MethodError> {
        let n_codes = self.s.n_codes;
        let fits = st.phis.len() == n_codes
            && st.phi_opts.len() == n_codes
            && st.probs.len() == n_codes
            && st
                .probs
                .iter()
                .zip(&self.probs)
                .all(|(a, b)| a.len() == b.len())
            && st.nu.len() == n_codes
            && st.replay.len() == n_codes;
        if !fits {
            return Err(bad(&"it does not match this run's configuration"));
        }
        for (phi, w) in self.phis.iter_mut().zip(&st.phis) {
            phi.set_params(w).map_err(|e| bad(&e))?;
        }
        match (&mut self.model, st.model) {
            (Model::Density(m, opt, _), SavedModel::Density(w, o)) => {
                m.set_params(&w).map_err(|e| bad(&e))?;
                *opt = o;
            }
            (Model::Classifier(m, opt, _), SavedModel::Classifier(w, o)) => {
                m.set_params(&w).map_err(|e| bad(&e))?;
                *opt = o;
            }
            _ => return Err(bad(&"identifier state does not match the method")),
        }
        self.phi_opts = st.phi_opts;
        self.probs = st.probs;
        self.nu = st.nu;
        self.sample_rng = st.sample_rng.restore();
        self.noise_rng = st.noise_rng.restore();
        self.eval_rng = st.eval_rng.restore();
        self.replay = st.replay;
        Ok(())
    }
}

/// The Gridworld's multi-modal phases: the exact tabular solver closes each
/// iteration, under the costs and augmentation just learned.
impl<'a> Phases for Run<'a> {
    type Nominal = Nominal;
    type Saved<'b>
        = LoopState
    where
        Self: 'b;
    type State = LoopState;
    type Output = RunOutput;
    fn forward_first(&self) -> bool {
        false
    }

    fn n_codes(&self) -> usize {
        self.s.n_codes
    }
    fn identifies(&self) -> bool {
        true
    }
    fn forward(&mut self, it: u32, shared: &Shared, m: &mut Metrics) -> Result<(), MethodError> {
        let aug = std::mem::take(&mut self.aug);
        self.solve(it + 1, &aug, &shared.tcodes, m)
    }
    fn nominal(&mut self, m: &mut Metrics) -> Result<Nominal, MethodError> {
        let nom = self.sample();
        m.push(("train/nominal_steps".into(), nom.code.len() as f64));
        Ok(nom)
    }
    fn train_identifier(
        &mut self,
        it: u32,
        nom: &Nominal,
        shared: &Shared,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        let distinct = self.identifier_rows(nom, shared);
        self.train_model(it + 1, &distinct, m)
    }
    fn identification(&self, _: &mut Metrics) -> Result<Identify<'_>, MethodError> {
        let s = self.s;
        Ok(Identify {
            mp: s.mp,
            identifier: s.design.identifier,
            scores: self.model.scores(&s.expert_id, s.expert_steps),
            experts: ExpertSteps {
                traj_of_step: &s.expert_traj,
                n_traj: s.experts.len(),
                labels: Some(&s.labels),
                step_labels: Some(&s.step_labels),
            },
        })
    }
    fn fit_phis(
        &mut self,
        it: u32,
        nom: &Nominal,
        step_codes: Option<&[usize]>,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        let codes = step_codes.ok_or_else(|| bad(&"a multi-modal run without codes"))?;
        self.fit_codes(it, nom, codes, m)
    }
    fn augment(&mut self, nom: &Nominal, m: &mut Metrics) -> Result<(), MethodError> {
        self.aug = self.augmentation(nom, m);
        Ok(())
    }
    fn evaluate(
        &mut self,
        iter: u32,
        _: u32,
        shared: &mut Shared,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        self.judge(iter, &shared.agent_for_type, m);
        Ok(())
    }
    fn saved(&self) -> LoopState {
        self.state()
    }
    fn restore(&mut self, state: LoopState) -> Result<(), MethodError> {
        self.restore_state(state)
    }
    fn finish(self, shared: Shared) -> Result<RunOutput, MethodError> {
        self.output(shared)
    }
}
