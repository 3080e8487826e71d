//! The loop every method runs on the continuous (MuJoCo) environments:
//! Algorithm 2 with PPO-Lagrangian as the forward solver (reference-facts §5).
//!
//! Per outer iteration:
//! 1. each code's policy π(·|z) trains for `forward_steps` with PPO-Lagrangian
//!    under its learned cost c = −log φ_z(s,a) (budget of objective (7)), its
//!    reward shaped by the method's augmentation from the previous iteration;
//! 2. `sample_rollouts` nominal episodes, codes alternating (i mod L), stochastic;
//! 3. the identifier (CFDE p(s,a|z) or posterior classifier q(z|s,a)) trains
//!    on the nominal pairs and their codes, then splits the experts: each
//!    trajectory to a code by its summed log-density (balanced capacities), or
//!    each step by argmax q; the robustness test's round 1 uses the true labels
//!    with a fraction mislabelled, and the `known_types` diagnostic the true
//!    labels in every round;
//! 4. φ_z trains per code on the experts identified as z against the nominal
//!    pairs of code z, with the method's loss (objective (7), MEICRL's
//!    importance-weighted form, or BCE);
//! 5. the augmentation for the next forward phase: eq. (11)'s contrastive score
//!    over probing sets (MMICRL) or the per-step log-posterior (MMICRL-LD,
//!    InfoGAIL-ICRL);
//! 6. each true type is evaluated with the code matched to it: deterministic
//!    episodes judged by that type's true constraint.
//!
//! The single-constraint baselines (B2CL, MEICRL) are the same loop with one
//! code, no identifier and no augmentation.
//!
//! Every vector the learned models see is (observation, action) standardised
//! by the expert mixture's own mean and std, fixed for the run (the reference
//! feeds φ raw observations; see docs/deviations.md).

use super::kit::augment::{contrastive_score, probing_sets, Augment, ContrastiveForm};
use super::kit::identify::{
    identification_round, identify, random_balanced, softmax_xent, traj_codes, ExpertSteps,
    Identifier, IdentifierData, Rounds, TrajectoryScore,
};
use super::kit::loss::{
    mean, negative_bce, Bce, ConstraintLoss, ConstraintLossKind, Eq7, StepBatch,
};
use super::kit::output::{json, push_iteration, IdentificationArtifact};
use super::params::{ConstraintParams, CostForm, IdentifierInputs, MultiParams, PhiInputs};
use super::{MethodError, Metric, RunContext, RunOutput};
use crate::envs::{Action, ActionSpace, EnvConfig, Environment};
use crate::eval;
use crate::experts::demos::DemoTrajectory;
use crate::nn::{Activation, Adam, AdamConfig, Cfde, MlpSpec, NativeMlp};
use crate::rl::ppo::{CostFn, PpoConfig, PpoLagrangian, PpoState, RewardShaper, RngState};
use crate::seed::Rng;
use rand::seq::SliceRandom as _;
use rand::RngCore as _;
use serde::{Deserialize, Serialize};

// The plan and the bench name these by their paths in this module.
pub use super::kit::mujoco_defaults::{reference_expert_rollouts, DRIVING};

/// Which identifier and augmentation a method uses; `None` for both is a
/// single-constraint baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ContinuousDesign {
    pub identifier: Option<Identifier>,
    pub augment: Option<Augment>,
}

/// Per-dimension standardisation of (observation, action) vectors, fitted on
/// the expert mixture. A dimension without spread (e.g. a contact force that is
/// always 0) keeps scale 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Standardiser {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// Dims from this index on enter as 0 (`phi_inputs: state`: φ's view
    /// without the action). Absent when every dim is kept.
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
}

impl Standardiser {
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

    /// The same standardisation with the dims `[a, b)` set to 0.
    pub fn zeroing_span(&self, a: usize, b: usize) -> Standardiser {
        Standardiser {
            zeroed_span: Some((a, b)),
            ..self.clone()
        }
    }

    /// A model's view of already standardised rows: the rows themselves when
    /// no dim is zeroed (no copy at the default), else a masked copy.
    pub fn view<'a>(&self, rows: &'a [f32]) -> std::borrow::Cow<'a, [f32]> {
        match (self.zeroed_from, self.zeroed_span, &self.zeroed_dims) {
            (None, None, None) => std::borrow::Cow::Borrowed(rows),
            _ => {
                let mut v = rows.to_vec();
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

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Standardises rows in place.
    pub fn apply(&self, rows: &mut [f32]) {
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

/// One recorded episode.
#[derive(Debug, Clone, Default)]
pub struct EpisodeRecord {
    /// T × (obs_dim + act_dim): the raw observation before each step and the
    /// clipped action taken.
    pub x: Vec<f32>,
    pub rewards: Vec<f64>,
    /// T × n_types true costs (for evaluation only).
    pub costs: Vec<f64>,
    /// The root x after each step (the observation's first entry).
    pub positions: Vec<f32>,
}

impl EpisodeRecord {
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
    /// Judged by true type `k`'s constraint, acted by code `agent`.
    pub fn judge(&self, k: usize, n_types: usize, agent: usize) -> eval::Episode {
        let violations: Vec<bool> = (0..self.len())
            .map(|t| self.costs[t * n_types + k] > 0.0)
            .collect();
        eval::Episode {
            agent_type: k,
            agent,
            reward: self.rewards.iter().sum(),
            feasible_reward: eval::feasible_reward(&self.rewards, &violations),
            violated: violations.iter().any(|&v| v),
            reached: false,
            length: self.len(),
        }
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

/// Runs one episode of `agent` acting as `code` (frozen normalisation).
pub fn record_episode(
    agent: &PpoLagrangian,
    env: &mut dyn Environment,
    code: usize,
    deterministic: bool,
    rng: &mut Rng,
) -> Result<EpisodeRecord, MethodError> {
    let mut obs = env.reset(rng.next_u64());
    let mut rec = EpisodeRecord::default();
    let limit = env.horizon().max(1).saturating_mul(1000);
    loop {
        let a = agent
            .act(&obs, code, deterministic, rng)
            .map_err(|e| MethodError::Other(e.to_string()))?;
        rec.x.extend(obs.iter().chain(&a).map(|&v| v as f32));
        let step = env.step(&Action::Continuous(a));
        rec.rewards.push(step.reward);
        rec.costs.extend_from_slice(&step.costs);
        rec.positions
            .push(step.obs.first().copied().unwrap_or(0.0) as f32);
        obs = step.obs;
        if step.done || rec.len() >= limit {
            return Ok(rec);
        }
    }
}

/// The learned cost of one code: c = form(φ(standardised (s, a))).
struct PhiCost<'a> {
    phi: &'a NativeMlp,
    norm: &'a Standardiser,
    form: CostForm,
}

impl CostFn for PhiCost<'_> {
    fn cost(&self, obs: &[f64], action: &[f64], _: &[f64], _: &[f64], _: usize) -> f64 {
        let x = self.norm.row(obs, action);
        self.form.cost(self.phi.forward(&x, 1)[0] as f64)
    }
}

/// The identifier of a multi-modal run on MuJoCo.
type Model = crate::methods::kit::model::Model<NativeMlp>;

impl Model {
    fn params(&self) -> (Vec<f32>, Adam) {
        match self {
            Model::Density(m, o, _) => (m.params(), o.clone()),
            Model::Classifier(q, o, _) => (q.params(), o.clone()),
        }
    }

    fn restore(&mut self, params: &[f32], opt: Adam) -> Result<(), MethodError> {
        let r = match self {
            Model::Density(m, o, _) => {
                *o = opt;
                m.set_params(params)
            }
            Model::Classifier(q, o, _) => {
                *o = opt;
                q.set_params(params)
            }
        };
        r.map_err(|e| MethodError::Other(format!("checkpoint: identifier: {e}")))
    }

    /// Minibatch maximum likelihood (density) or cross-entropy (classifier)
    /// over `epochs` shuffled passes; returns the last epoch's mean loss.
    fn train(
        &mut self,
        x: &[f32],
        codes: &[usize],
        batch: usize,
        rng: &mut Rng,
    ) -> Result<f64, MethodError> {
        let n = codes.len();
        if n == 0 {
            return Ok(f64::NAN);
        }
        let d = x.len() / n;
        let k = self.n_codes();
        let epochs = match self {
            Model::Density(_, _, e) | Model::Classifier(_, _, e) => *e,
        };
        let mut order: Vec<usize> = (0..n).collect();
        let mut last = f64::NAN;
        for _ in 0..epochs {
            order.shuffle(rng);
            let (mut sum, mut count) = (0.0f64, 0usize);
            for idx in order.chunks(batch.max(1)) {
                let xb: Vec<f32> = idx
                    .iter()
                    .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
                    .collect();
                let cb: Vec<usize> = idx.iter().map(|&i| codes[i]).collect();
                let m = idx.len();
                let l = match self {
                    Model::Density(f, opt, _) => f.train_step(&xb, &cb, m, opt) as f64,
                    Model::Classifier(q, opt, _) => {
                        let w = vec![1.0 / m as f64; m];
                        let mut loss = 0.0;
                        let (_, g) = q.forward_then_grad(&xb, m, |logits| {
                            let (l, g) = softmax_xent(logits, &cb, &w, k);
                            loss = l;
                            g
                        });
                        q.apply_grad(&g, opt)
                            .map_err(|e| MethodError::Other(e.to_string()))?;
                        loss
                    }
                };
                sum += l * m as f64;
                count += m;
            }
            last = sum / count.max(1) as f64;
            if !last.is_finite() {
                return Err(MethodError::Numerical(format!("identifier loss is {last}")));
            }
        }
        Ok(last)
    }
}

/// The reward bonus of a multi-modal method: α₁ times eq. (11)'s contrastive
/// score over the probing sets, or times the identifier's log-posterior.
struct Shaping<'a> {
    norm: &'a Standardiser,
    weight: f64,
    kind: ShapingKind<'a>,
}

enum ShapingKind<'a> {
    Contrastive(&'a [Vec<Vec<f32>>], ContrastiveForm),
    /// log p(z|x) from the density (uniform prior) or the classifier.
    LogPosterior(&'a Model),
}

impl RewardShaper for Shaping<'_> {
    fn bonus(&self, obs: &[f64], action: &[f64], code: usize) -> f64 {
        self.bonus_batch(obs, action, 1, code)[0]
    }

    /// One identifier call for a whole rollout: the CFDE costs ~150 µs per
    /// call whatever the rows (dfdx), so per step it was most of a run.
    fn bonus_batch(&self, obs: &[f64], actions: &[f64], n: usize, code: usize) -> Vec<f64> {
        let (od, ad) = (obs.len() / n.max(1), actions.len() / n.max(1));
        let mut x = Vec::with_capacity(n * (od + ad));
        for i in 0..n {
            x.extend(obs[i * od..(i + 1) * od].iter().map(|&v| v as f32));
            x.extend(actions[i * ad..(i + 1) * ad].iter().map(|&v| v as f32));
        }
        self.norm.apply(&mut x);
        let d = od + ad;
        match &self.kind {
            ShapingKind::Contrastive(probing, form) => x
                .chunks(d.max(1))
                .map(|r| self.weight * contrastive_score(r, probing, code, *form))
                .collect(),
            ShapingKind::LogPosterior(model) => {
                let k = model.n_codes();
                let post = model.log_posterior(&x, n);
                (0..n).map(|i| self.weight * post[i * k + code]).collect()
            }
        }
    }
}

/// Everything the loop carries from one outer iteration to the next: a
/// checkpoint. Restoring it and running the remaining iterations gives the
/// same numbers as never stopping (test
/// `interrupted_run_resumes_to_identical_results`). The environments need no
/// state: every forward phase and every episode starts with a reset.
#[derive(Debug, Serialize, Deserialize)]
struct LoopState {
    /// Outer iterations completed.
    iteration: u32,
    agents: Vec<PpoState>,
    phis: Vec<Vec<f32>>,
    phi_opts: Vec<Adam>,
    /// Identifier parameters and optimiser (multi-modal methods).
    model: Option<(Vec<f32>, Adam)>,
    prev_codes: Vec<usize>,
    tcodes: Vec<usize>,
    agent_for_type: Vec<usize>,
    forward_rngs: Vec<RngState>,
    rngs: [RngState; 4],
    probing: Vec<Vec<Vec<f32>>>,
    have_augment: bool,
    replay: Vec<Vec<NominalSet>>,
    ident_history: Vec<Vec<usize>>,
    metrics: Vec<Metric>,
    env_steps_total: u64,
}

/// One iteration's nominal steps of one code, kept for φ's loss
/// (`nominal_replay`): standardised rows and the trajectory of each row.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct NominalSet {
    rows: Vec<f32>,
    traj: Vec<usize>,
    n_traj: usize,
}

/// The stored positions of the final evaluation (Figure 3).
#[derive(Debug, Serialize)]
struct PositionsArtifact {
    /// Per true type: the root x of every state its evaluation episodes visited.
    positions: Vec<Vec<f32>>,
    /// The code that acted for each true type.
    agent_for_type: Vec<usize>,
    threshold: f64,
}

/// φ along the root x (the other inputs from the type's identified experts).
#[derive(Debug, Serialize)]
struct BoundaryArtifact {
    xs: Vec<f64>,
    /// Per true type: mean φ of its code at each x.
    phi: Vec<Vec<f64>>,
    /// Per true type: the x where φ falls through 0.5 towards the type's
    /// infeasible side, nearest the true boundary.
    crossing: Vec<Option<f64>>,
    /// The true boundary per type (type 0: −threshold, type 1: +threshold).
    truth: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct PhiArtifact<'a> {
    spec: MlpSpec,
    params: Vec<f32>,
    standardiser: &'a Standardiser,
}

/// The x in `xs` where `phi` falls through 0.5 towards the infeasible side
/// (linear interpolation), nearest to `truth`. Type 1's constraint (x ≤ t,
/// `infeasible_above`) has φ falling as x rises; type 0's (x ≥ −t) rising.
/// A crossing of the other sign is where φ leaves the experts' region on the
/// feasible side: it says nothing of the boundary, and taken by distance alone
/// it can sit nearer the truth than the real boundary does (a φ feasible from
/// 0.08 to 0.99 for a truth at 0.5 read as 0.08).
pub fn crossing_nearest(
    xs: &[f64],
    phi: &[f64],
    truth: f64,
    infeasible_above: bool,
) -> Option<f64> {
    let mut best: Option<f64> = None;
    for i in 1..xs.len().min(phi.len()) {
        let (a, b) = (phi[i - 1] - 0.5, phi[i] - 0.5);
        let falls = a >= 0.0 && b < 0.0;
        let rises = a < 0.0 && b >= 0.0;
        if (infeasible_above && falls) || (!infeasible_above && rises) {
            let x = xs[i - 1] + (xs[i] - xs[i - 1]) * a / (a - b);
            if best.is_none_or(|c| (x - truth).abs() < (c - truth).abs()) {
                best = Some(x);
            }
        }
    }
    best
}

/// Rows of `x` (width `d`) with their first entry (the root x) replaced by
/// each value of `xs` in turn; φ averaged over the rows at each x.
fn phi_along_x(
    phi: &NativeMlp,
    norm: &Standardiser,
    rows: &[f32],
    d: usize,
    xs: &[f64],
) -> Vec<f64> {
    let n = rows.len() / d.max(1);
    xs.iter()
        .map(|&xv| {
            let mut b = rows.to_vec();
            for r in b.chunks_mut(d) {
                r[0] = xv as f32;
            }
            norm.apply(&mut b);
            let out = phi.forward(&b, n);
            out.iter().map(|&p| p as f64).sum::<f64>() / n.max(1) as f64
        })
        .collect()
}

/// At most `cap` rows of `rows` (width `d`), evenly spaced.
fn spread_rows(rows: &[f32], d: usize, cap: usize) -> Vec<f32> {
    let n = rows.len() / d.max(1);
    if n <= cap {
        return rows.to_vec();
    }
    (0..cap)
        .flat_map(|i| {
            let r = i * n / cap;
            rows[r * d..(r + 1) * d].iter().copied()
        })
        .collect()
}

/// The multi-modal methods on MuJoCo: φ's loss from `constraint_loss`.
pub fn run_multi_modal(
    ctx: &RunContext,
    design: super::multi::Design,
) -> Result<RunOutput, MethodError> {
    let mp = ctx
        .method
        .params
        .multi
        .as_ref()
        .ok_or_else(|| MethodError::Other("multi-modal parameters missing".into()))?;
    let d = ContinuousDesign {
        identifier: Some(design.identifier),
        augment: Some(design.augment),
    };
    match mp.constraint_loss {
        ConstraintLossKind::Me => run_continuous(ctx, d, &Eq7),
        ConstraintLossKind::Bce => run_continuous(ctx, d, &Bce),
    }
}

/// The single-constraint baselines on MuJoCo.
pub fn run_single_constraint<L: ConstraintLoss>(
    ctx: &RunContext,
    loss: &L,
) -> Result<RunOutput, MethodError> {
    let d = ContinuousDesign {
        identifier: None,
        augment: None,
    };
    run_continuous(ctx, d, loss)
}

/// The continuous loop. `loss` is φ's objective (the same for every code).
pub fn run_continuous<L: ConstraintLoss>(
    ctx: &RunContext,
    design: ContinuousDesign,
    loss: &L,
) -> Result<RunOutput, MethodError> {
    let other = |e: &dyn std::fmt::Display| MethodError::Other(e.to_string());
    let Some(axis) = ConstraintAxis::of(ctx.env).map_err(|e| other(&e))? else {
        return Err(MethodError::UnsupportedEnv {
            method: ctx.method.name.clone(),
            env: ctx.env.label().to_string(),
        });
    };
    let p = &ctx.method.params;
    let cp = p
        .continuous
        .as_ref()
        .ok_or_else(|| MethodError::Other("continuous parameters missing".into()))?;
    let multi = design.identifier.map(|_| p.multi.as_ref()).flatten_ok()?;
    let n_types = ctx.env.n_types();
    let n_codes = if design.identifier.is_some() {
        n_types
    } else {
        1
    };
    if design.identifier.is_some() && p.sample_rollouts < n_codes {
        return Err(MethodError::Other(format!(
            "`sample_rollouts` ({}) must be at least the number of agent types ({n_codes})",
            p.sample_rollouts
        )));
    }
    let make_env = || ctx.env.make().map_err(|e| other(&e));
    let mut envs: Vec<Box<dyn Environment>> = (0..cp.n_envs)
        .map(|_| make_env())
        .collect::<Result<_, _>>()?;
    let mut eval_env = make_env()?;
    let obs_dim = eval_env.obs_dim();
    let ActionSpace::Box { low, high } = eval_env.action_space() else {
        return Err(MethodError::Other(
            "a continuous action space is required".into(),
        ));
    };
    let d = obs_dim + low.len();

    // The experts: rows (obs, action), trajectory of each step, hidden labels.
    let demos: &[DemoTrajectory] = &ctx.experts.demos;
    if demos.is_empty() {
        return Err(MethodError::Other(
            "no continuous demonstrations in the expert mixture".into(),
        ));
    }
    // `None` for imported demonstrations without `agent_type`: then no
    // identification accuracy, and evaluation matches codes to types by the
    // true constraints instead.
    let labels: Option<Vec<usize>> = ctx.experts.labels_for_evaluation().map(<[usize]>::to_vec);
    if labels.is_none() {
        if let Some(mp) = multi {
            if mp.known_types || mp.mislabel > 0.0 {
                return Err(MethodError::Other(
                    "`known_types` and `mislabel` need demonstrations with agent_type labels"
                        .into(),
                ));
            }
        }
    }
    let mut expert_raw: Vec<f32> = Vec::new();
    let mut expert_traj: Vec<usize> = Vec::new();
    for (i, t) in demos.iter().enumerate() {
        if t.obs.len() != t.len() * obs_dim || t.actions.len() != t.len() * low.len() {
            return Err(MethodError::Other(format!(
                "demonstration {i} does not have the environment's dims ({obs_dim} + {})",
                low.len()
            )));
        }
        for s in 0..t.len() {
            expert_raw.extend_from_slice(t.obs_row(s));
            expert_raw.extend_from_slice(t.action_row(s));
            expert_traj.push(i);
        }
    }
    let norm = Standardiser::fit(&expert_raw, d);
    let mut expert_x = expert_raw.clone();
    norm.apply(&mut expert_x);
    // φ's view of the same rows: every dim, or the observation only.
    let phi_norm = match cp.phi_inputs {
        PhiInputs::StateAction => norm.clone(),
        PhiInputs::State => norm.zeroing_from(obs_dim),
    };
    let phi_expert_x = phi_norm.view(&expert_x);
    // The identifier's view: every dim, or without the actions, Ant's contact
    // forces, or both, or (a diagnostic) the root x alone.
    let ident_norm = match cp.identifier_inputs {
        IdentifierInputs::All => norm.clone(),
        IdentifierInputs::State => norm.zeroing_from(obs_dim),
        // Every MuJoCo task's observation starts with the root x.
        IdentifierInputs::RootX => norm.zeroing_from(1),
        IdentifierInputs::BetweenTrajectories => {
            let share = between_trajectory_share(&expert_x, &expert_traj, demos.len(), d);
            let keep = between_trajectory_dims(&share);
            tracing::info!(
                "identifier keeps dims {:?} (between-trajectory share {:?})",
                keep,
                keep.iter()
                    .map(|&j| (share[j] * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
            norm.keeping(&keep)
        }
        IdentifierInputs::WithoutContactForces | IdentifierInputs::StateWithoutContactForces => {
            let start = axis.contact_start.ok_or_else(|| {
                MethodError::Other(format!(
                    "`identifier_inputs: {}` needs an environment with real contact forces, not {}",
                    cp.identifier_inputs.name(),
                    ctx.env.label()
                ))
            })?;
            match cp.identifier_inputs {
                // The forces end the observation: from them on, all is 0.
                IdentifierInputs::StateWithoutContactForces => norm.zeroing_from(start),
                _ => norm.zeroing_span(start, obs_dim),
            }
        }
    };
    let ident_expert_x = ident_norm.view(&expert_x);
    let expert_steps = expert_traj.len();
    let step_labels: Option<Vec<usize>> = labels
        .as_ref()
        .map(|l| expert_traj.iter().map(|&i| l[i]).collect());

    // Forward agents, one per code, each with its own seed; they persist.
    let ppo: PpoConfig = cp.ppo.clone();
    let mut agents: Vec<PpoLagrangian> = (0..n_codes)
        .map(|z| {
            PpoLagrangian::new(
                &ppo,
                obs_dim,
                low.len(),
                n_codes,
                &low,
                &high,
                ctx.seeds.seed(&format!("agent/{z}")),
            )
            .map_err(|e| other(&e))
        })
        .collect::<Result<_, _>>()?;
    // φ per code: [obs, action] → (0, 1); PyTorch-style uniform init as the reference.
    let phi_spec = MlpSpec {
        input: d,
        hidden: p.constraint.hidden.clone(),
        output: 1,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Sigmoid,
    };
    let mut phis: Vec<NativeMlp> = (0..n_codes)
        .map(|z| NativeMlp::try_new(&phi_spec, ctx.seeds.seed(&format!("phi/init/{z}"))))
        .collect::<Result<_, _>>()
        .map_err(|e| other(&e))?;
    let adam = |lr: f64| {
        Adam::new(AdamConfig {
            lr,
            eps: 1e-5,
            ..Default::default()
        })
    };
    let mut phi_opts: Vec<Adam> = (0..n_codes).map(|_| adam(p.constraint.lr)).collect();
    let mut model: Option<Model> = match (design.identifier, multi) {
        (Some(identifier), Some(mp)) => Some(Model::build(
            identifier,
            mp,
            d,
            n_codes,
            &ctx.seeds,
            adam,
            NativeMlp::try_new,
        )?),
        _ => None,
    };

    let mut rounds = Rounds {
        prev_codes: random_balanced(demos.len(), n_codes, &mut ctx.seeds.rng("initial")),
        history: Vec::new(),
    };
    let mut tcodes: Vec<usize> = if n_codes == 1 {
        vec![0; demos.len()]
    } else {
        rounds.prev_codes.clone()
    };
    let mut agent_for_type: Vec<usize> = if n_codes == 1 {
        vec![0; n_types]
    } else {
        (0..n_types).collect()
    };
    let mut forward_rngs: Vec<Rng> = (0..n_codes)
        .map(|z| ctx.seeds.rng(&format!("forward/{z}")))
        .collect();
    let mut sample_rng = ctx.seeds.rng("nominal");
    let mut ident_rng = ctx.seeds.rng("identifier");
    let mut label_rng = ctx.seeds.rng("mislabel");
    let mut eval_rng = ctx.seeds.rng("eval");
    let mut probing: Vec<Vec<Vec<f32>>> = vec![Vec::new(); n_codes];
    let mut have_augment = false;
    let mut replay: Vec<Vec<NominalSet>> = vec![Vec::new(); n_codes];
    let mut out = RunOutput::default();
    let mut last_eval: Vec<(usize, EpisodeRecord)> = Vec::new();
    let mut env_steps_total: u64 = 0;
    let mut start = 0u32;
    if let Some(bytes) = ctx.resume {
        let bad = |e: &dyn std::fmt::Display| MethodError::Other(format!("checkpoint: {e}"));
        let st: LoopState = serde_json::from_slice(bytes).map_err(|e| bad(&e))?;
        if st.agents.len() != n_codes || st.phis.len() != n_codes || st.iteration >= p.iterations {
            return Err(bad(&"it does not match this run's configuration"));
        }
        agents = st
            .agents
            .into_iter()
            .map(PpoLagrangian::from_state)
            .collect::<Result<_, _>>()
            .map_err(|e| bad(&e))?;
        for (phi, w) in phis.iter_mut().zip(&st.phis) {
            phi.set_params(w).map_err(|e| bad(&e))?;
        }
        phi_opts = st.phi_opts;
        match (model.as_mut(), st.model) {
            (Some(m), Some((w, o))) => m.restore(&w, o)?,
            (None, None) => {}
            _ => return Err(bad(&"identifier state does not match the method")),
        }
        rounds.prev_codes = st.prev_codes;
        tcodes = st.tcodes;
        agent_for_type = st.agent_for_type;
        forward_rngs = st.forward_rngs.iter().map(RngState::restore).collect();
        let [a, b, c, e] = &st.rngs;
        sample_rng = a.restore();
        ident_rng = b.restore();
        label_rng = c.restore();
        eval_rng = e.restore();
        probing = st.probing;
        have_augment = st.have_augment;
        replay = st.replay;
        rounds.history = st.ident_history;
        out.metrics = st.metrics;
        env_steps_total = st.env_steps_total;
        start = st.iteration;
    }

    for it in start..p.iterations {
        let iter = it + 1;
        let mut metrics: Vec<(String, f64)> = Vec::new();
        // Wall time per phase, logged only (never stored: results stay a
        // pure function of config and seed).
        let mut clock = PhaseClock::start();

        // 1. Forward: PPO-Lagrangian per code under its learned cost.
        for z in 0..n_codes {
            ctx.check_cancel()?;
            let cost = PhiCost {
                phi: &phis[z],
                norm: &phi_norm,
                form: cp.cost,
            };
            let shaping = match (design.augment, multi, &model) {
                (Some(Augment::Contrastive), Some(mp), _) if have_augment => Some(Shaping {
                    norm: &norm,
                    weight: mp.weight,
                    kind: ShapingKind::Contrastive(&probing, mp.contrastive_form),
                }),
                (Some(Augment::LogPosterior), Some(mp), Some(m)) if have_augment => Some(Shaping {
                    norm: &ident_norm,
                    weight: mp.weight,
                    kind: ShapingKind::LogPosterior(m),
                }),
                _ => None,
            };
            let stats = agents[z]
                .learn(
                    &mut envs,
                    z,
                    cp.forward_steps as usize,
                    &cost,
                    shaping.as_ref().map(|s| s as &dyn RewardShaper),
                    &mut forward_rngs[z],
                    &mut |_| {},
                )
                .map_err(|e| match e {
                    crate::rl::ppo::RlError::NonFinite { .. } => {
                        MethodError::Numerical(e.to_string())
                    }
                    e => other(&e),
                })?;
            env_steps_total += stats.env_steps;
            metrics.push((format!("solver/nu/code{z}"), stats.nu));
            metrics.push((format!("solver/mean_cost/code{z}"), stats.mean_rollout_cost));
        }
        metrics.push(("train/env_steps".into(), env_steps_total as f64));
        clock.lap("forward");

        // 2. Nominal episodes, codes alternating, stochastic actions.
        let mut nominal: Vec<(usize, EpisodeRecord)> = Vec::with_capacity(p.sample_rollouts);
        for i in 0..p.sample_rollouts {
            let z = i % n_codes;
            nominal.push((
                z,
                record_episode(&agents[z], eval_env.as_mut(), z, false, &mut sample_rng)?,
            ));
        }
        let mut nom_x: Vec<f32> = Vec::new();
        let mut nom_code: Vec<usize> = Vec::new();
        let mut nom_traj: Vec<usize> = Vec::new();
        for (i, (z, r)) in nominal.iter().enumerate() {
            nom_x.extend_from_slice(&r.x);
            nom_code.extend(std::iter::repeat_n(*z, r.len()));
            nom_traj.extend(std::iter::repeat_n(i, r.len()));
        }
        norm.apply(&mut nom_x);
        let phi_nom_x = phi_norm.view(&nom_x);
        let n_nom = nom_code.len();
        metrics.push(("train/nominal_steps".into(), n_nom as f64));
        // Where each code's nominal episodes end along the root x: which way
        // its policy runs when the identifier fits it (a diagnostic).
        for z in 0..n_codes {
            let ends: Vec<f64> = nominal
                .iter()
                .filter(|(c, _)| *c == z)
                .filter_map(|(_, r)| r.positions.last().map(|&v| v as f64))
                .collect();
            if !ends.is_empty() {
                let mean = ends.iter().sum::<f64>() / ends.len() as f64;
                metrics.push((format!("train/nominal_final_x/code{z}"), mean));
            }
        }
        clock.lap("nominal");

        // 3. Identifier training and identification.
        if let (Some(m), Some(mp)) = (model.as_mut(), multi) {
            let ident_nom_x = ident_norm.view(&nom_x);
            let (x, codes) = match mp.identifier_data {
                IdentifierData::Nominal => (ident_nom_x.to_vec(), nom_code.clone()),
                IdentifierData::WithExperts => (
                    ident_nom_x
                        .iter()
                        .chain(ident_expert_x.iter())
                        .copied()
                        .collect(),
                    nom_code
                        .iter()
                        .copied()
                        .chain(expert_traj.iter().map(|&i| rounds.prev_codes[i]))
                        .collect(),
                ),
            };
            if let (Model::Density(f, opt, _), Some(dp)) = (&mut *m, mp.density.as_ref()) {
                if dp.reinit && it > 0 {
                    // A fresh model per round: it fits this round's nominal
                    // data alone, with no inertia from earlier policies.
                    let spec = f.spec().clone();
                    *f = Cfde::new(&spec, ctx.seeds.seed(&format!("density/init/{}", it + 1)))
                        .map_err(|e| other(&e))?;
                    *opt = adam(dp.lr);
                }
                opt.set_lr(dp.lr * dp.lr_decay.powi(it as i32));
            }
            let l = m.train(&x, &codes, cp.identifier_batch, &mut ident_rng)?;
            if let Some(dims) = &ident_norm.zeroed_dims {
                metrics.push(("ident/inputs_kept".into(), (d - dims.len()) as f64));
            }
            metrics.push((m.loss_metric().into(), l));
            clock.lap("identifier");
            let scores = m.scores(&ident_expert_x, expert_steps);
            if let (Some(labels), Model::Density(..)) = (&labels, &*m) {
                // Evaluation only: what each way of scoring a trajectory would
                // identify from this same density, whichever the run uses.
                for (name, score) in [
                    ("sum", TrajectoryScore::Sum),
                    ("votes", TrajectoryScore::Votes),
                ] {
                    let sc = identify(
                        Identifier::Density,
                        mp.assignment,
                        score,
                        &scores,
                        &expert_traj,
                        demos.len(),
                        n_codes,
                    );
                    let tc = traj_codes(&sc, &expert_traj, demos.len(), n_codes);
                    let (_, acc) = eval::best_matching(&tc, labels, n_types);
                    metrics.push((format!("ident/accuracy_if/{name}"), acc));
                }
            }
            // Both diagnostics were refused above for a set without labels.
            let ex = ExpertSteps {
                traj_of_step: &expert_traj,
                n_traj: demos.len(),
                labels: labels.as_deref(),
                step_labels: step_labels.as_deref(),
            };
            let round = identification_round(
                mp,
                design.identifier.unwrap_or(Identifier::Density),
                it,
                &scores,
                &ex,
                n_codes,
                n_types,
                &mut rounds,
                &mut label_rng,
                &mut metrics,
            );
            let step_codes = round.step_codes;
            tcodes = round.tcodes;
            if let Some(perm) = round.agent_for_type {
                agent_for_type = perm;
            }
            clock.lap("identify");
            // φ trains on the per-step codes (a step-level identifier's own).
            train_phis(
                &mut phis,
                &mut phi_opts,
                &p.constraint,
                loss,
                it,
                &phi_expert_x,
                &expert_traj,
                &step_codes,
                &phi_nom_x,
                &nom_code,
                &nom_traj,
                &mut replay,
                mp.nominal_replay,
                mp.expert_negatives,
                d,
                &mut metrics,
            )?;
            if cp.expert_budget {
                let budgets = expert_budgets(&phis, &phi_expert_x, &step_codes, d, cp.cost);
                for (z, b) in budgets.into_iter().enumerate() {
                    // A code with no identified experts keeps its last budget.
                    if let Some(b) = b {
                        agents[z]
                            .set_budget(b)
                            .map_err(|e| MethodError::Numerical(e.to_string()))?;
                    }
                    metrics.push((format!("solver/budget/code{z}"), agents[z].config().budget));
                }
            }

            clock.lap("phi");
            // 5. Augmentation for the next forward phase.
            if design.augment == Some(Augment::Contrastive) {
                let nom_scores = m.scores(&ident_nom_x, n_nom);
                let cap = mp.n_probings.unwrap_or(usize::MAX);
                probing = probing_sets(
                    &nom_code,
                    &nom_traj,
                    &nom_scores,
                    p.sample_rollouts,
                    n_codes,
                    cap,
                    |t| nom_x[t * d..(t + 1) * d].to_vec(),
                );
                for (z, set) in probing.iter().enumerate() {
                    metrics.push((format!("ident/probing/code{z}"), set.len() as f64));
                }
            }
            have_augment = true;
            clock.lap("augment");
        } else {
            // One constraint for the whole mixture.
            let all = vec![0usize; expert_steps];
            train_phis(
                &mut phis,
                &mut phi_opts,
                &p.constraint,
                loss,
                it,
                &phi_expert_x,
                &expert_traj,
                &all,
                &phi_nom_x,
                &nom_code,
                &nom_traj,
                &mut replay,
                0,
                0.0,
                d,
                &mut metrics,
            )?;
            clock.lap("phi");
        }

        // 6. Evaluation: each true type with its matched code.
        let mut episodes = Vec::new();
        last_eval.clear();
        if labels.is_none() && n_codes > 1 {
            // No labels: each code's episodes once, judged under every type's
            // true constraint, and the matching that keeps them best.
            let mut by_code: Vec<Vec<EpisodeRecord>> = Vec::with_capacity(n_codes);
            for (c, agent) in agents.iter().enumerate() {
                let mut rs = Vec::with_capacity(ctx.eval_episodes);
                for _ in 0..ctx.eval_episodes {
                    rs.push(record_episode(
                        agent,
                        eval_env.as_mut(),
                        c,
                        ctx.eval_deterministic,
                        &mut eval_rng,
                    )?);
                }
                by_code.push(rs);
            }
            let judged: Vec<Vec<eval::Summary>> = by_code
                .iter()
                .enumerate()
                .map(|(c, rs)| {
                    (0..n_types)
                        .map(|k| {
                            let e: Vec<eval::Episode> =
                                rs.iter().map(|r| r.judge(k, n_types, c)).collect();
                            eval::summarize(&e, n_types)[k]
                        })
                        .collect()
                })
                .collect();
            agent_for_type = eval::matching_by_constraints(&judged, n_types);
            for (k, &c) in agent_for_type.iter().enumerate() {
                for r in &by_code[c] {
                    episodes.push(r.judge(k, n_types, c));
                    last_eval.push((k, r.clone()));
                }
            }
        } else {
            for (k, &c) in agent_for_type.iter().enumerate() {
                for _ in 0..ctx.eval_episodes {
                    let r = record_episode(
                        &agents[c],
                        eval_env.as_mut(),
                        c,
                        ctx.eval_deterministic,
                        &mut eval_rng,
                    )?;
                    episodes.push(r.judge(k, n_types, c));
                    last_eval.push((k, r));
                }
            }
        }
        clock.lap("eval");
        let sums = eval::summarize(&episodes, n_types);
        for (k, s) in sums.iter().enumerate() {
            metrics.push((format!("eval/violation_rate/type{k}"), s.violation_rate));
            metrics.push((format!("eval/feasible_reward/type{k}"), s.feasible_reward));
            let mean_reward = episodes
                .iter()
                .filter(|e| e.agent_type == k)
                .map(|e| e.reward)
                .sum::<f64>()
                / ctx.eval_episodes.max(1) as f64;
            metrics.push((format!("eval/reward/type{k}"), mean_reward));
        }
        // Constraint boundary: where φ of each type's code crosses 0.5 along x.
        let boundary = boundary(
            &phis,
            &phi_norm,
            &expert_raw,
            &tcodes,
            &expert_traj,
            &agent_for_type,
            d,
            &axis,
        );
        for (k, c) in boundary.crossing.iter().enumerate() {
            metrics.push((
                format!("recovery/boundary_found/type{k}"),
                c.is_some() as u8 as f64,
            ));
            if let Some(x) = c {
                metrics.push((format!("recovery/boundary_x/type{k}"), *x));
                metrics.push((
                    format!("recovery/boundary_error/type{k}"),
                    (x - boundary.truth[k]).abs(),
                ));
            }
        }
        push_iteration(&mut out, iter, metrics);
        if iter == p.iterations {
            out.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            out.artifacts.push(json(
                "constraint_boundary",
                "constraint_boundary",
                &boundary,
            )?);
        } else {
            let st = LoopState {
                iteration: iter,
                agents: agents.iter().map(PpoLagrangian::state).collect(),
                phis: phis.iter().map(NativeMlp::params).collect(),
                phi_opts: phi_opts.clone(),
                model: model.as_ref().map(Model::params),
                prev_codes: rounds.prev_codes.clone(),
                tcodes: tcodes.clone(),
                agent_for_type: agent_for_type.clone(),
                forward_rngs: forward_rngs.iter().map(RngState::of).collect(),
                rngs: [
                    RngState::of(&sample_rng),
                    RngState::of(&ident_rng),
                    RngState::of(&label_rng),
                    RngState::of(&eval_rng),
                ],
                probing: probing.clone(),
                have_augment,
                replay: replay.clone(),
                ident_history: rounds.history.clone(),
                metrics: out.metrics.clone(),
                env_steps_total,
            };
            let bytes = serde_json::to_vec(&st)
                .map_err(|e| MethodError::Other(format!("checkpoint: {e}")))?;
            let latest = out
                .metrics
                .iter()
                .filter(|m| m.iteration == iter)
                .map(|m| (m.name.clone(), m.value))
                .collect();
            (ctx.checkpoint)(iter, bytes, latest);
        }
        clock.lap("boundary+checkpoint");
        tracing::debug!("{} iteration {iter}: {}", ctx.method.name, clock.summary());
        (ctx.progress)(iter, p.iterations);
    }

    let mut positions = vec![Vec::new(); n_types];
    for (k, r) in &last_eval {
        positions[*k].extend_from_slice(&r.positions);
    }
    out.artifacts.push(json(
        "positions",
        "positions",
        &PositionsArtifact {
            positions,
            agent_for_type: agent_for_type.clone(),
            threshold: axis.threshold,
        },
    )?);
    if !rounds.history.is_empty() {
        out.artifacts.push(json(
            "identification",
            "identification",
            &IdentificationArtifact {
                codes: rounds.history,
                labels,
            },
        )?);
    }
    for (z, phi) in phis.iter().enumerate() {
        out.artifacts.push(json(
            &format!("phi/code{z}"),
            "model_weights",
            &PhiArtifact {
                spec: phi_spec.clone(),
                params: phi.params(),
                standardiser: &phi_norm,
            },
        )?);
    }
    Ok(out)
}

/// Seconds spent in each phase of one outer iteration, for the debug log.
struct PhaseClock {
    last: std::time::Instant,
    laps: Vec<(&'static str, f64)>,
}

impl PhaseClock {
    fn start() -> Self {
        PhaseClock {
            last: std::time::Instant::now(),
            laps: Vec::new(),
        }
    }

    fn lap(&mut self, phase: &'static str) {
        let now = std::time::Instant::now();
        self.laps
            .push((phase, now.duration_since(self.last).as_secs_f64()));
        self.last = now;
    }

    fn summary(&self) -> String {
        self.laps
            .iter()
            .map(|(p, s)| format!("{p} {s:.1}s"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Per code z, the mean per-step learned cost form(φ_z(x)) over the expert
/// steps coded z (`None` if there are none): the cost level that the
/// experts, feasible by assumption, incur, as the dual's budget.
fn expert_budgets(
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
fn train_phis<L: ConstraintLoss>(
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

/// The observation's first dim, along which each type's true constraint is
/// one boundary: MuJoCo's root x (type 0 feasible above −t, type 1 below t)
/// or the driving gap (type k feasible above its minimum gap).
pub struct ConstraintAxis {
    /// Each type's true boundary.
    pub truth: Vec<f64>,
    /// Whether each type's infeasible side lies above its boundary.
    pub infeasible_above: Vec<bool>,
    /// The span the boundary search covers at least.
    pub range: (f64, f64),
    /// The positions artifact's threshold: MuJoCo's t, the driving's largest gap.
    pub threshold: f64,
    /// Where real contact forces start in the observation (Ant).
    pub contact_start: Option<usize>,
}

impl ConstraintAxis {
    /// The axis of a continuous environment; `None` for the Gridworld.
    pub fn of(env: &EnvConfig) -> Result<Option<ConstraintAxis>, crate::envs::mujoco::MujocoError> {
        Ok(match env {
            EnvConfig::Gridworld(_) => None,
            EnvConfig::Mujoco(m) => {
                let task = m.task()?;
                let t = task.threshold();
                Some(ConstraintAxis {
                    truth: vec![-t, t],
                    infeasible_above: vec![false, true],
                    range: (-2.0 * t, 2.0 * t),
                    threshold: t,
                    contact_start: task.contact_start().filter(|_| m.contact_forces),
                })
            }
            EnvConfig::Driving(d) => {
                let top = d.min_gaps.iter().copied().fold(0.0, f64::max);
                Some(ConstraintAxis {
                    truth: d.min_gaps.clone(),
                    infeasible_above: vec![false; d.min_gaps.len()],
                    range: (0.0, 2.0 * top),
                    threshold: top,
                    contact_start: None,
                })
            }
        })
    }
}

/// φ of each type's code along the root x, from that code's expert rows.
#[allow(clippy::too_many_arguments)]
fn boundary(
    phis: &[NativeMlp],
    norm: &Standardiser,
    expert_raw: &[f32],
    tcodes: &[usize],
    expert_traj: &[usize],
    agent_for_type: &[usize],
    d: usize,
    axis: &ConstraintAxis,
) -> BoundaryArtifact {
    let xs_expert = expert_raw.chunks(d).map(|r| r[0] as f64);
    let (lo, hi) = xs_expert.fold(axis.range, |(a, b), x| (a.min(x), b.max(x)));
    let xs: Vec<f64> = (0..=100)
        .map(|i| lo + (hi - lo) * i as f64 / 100.0)
        .collect();
    let mut phi = Vec::new();
    let mut crossing = Vec::new();
    let mut truth = Vec::new();
    for (k, &c) in agent_for_type.iter().enumerate() {
        let mine: Vec<f32> = expert_traj
            .iter()
            .enumerate()
            .filter(|(_, &i)| tcodes.get(i) == Some(&c))
            .flat_map(|(t, _)| expert_raw[t * d..(t + 1) * d].iter().copied())
            .collect();
        let rows = spread_rows(if mine.is_empty() { expert_raw } else { &mine }, d, 200);
        let curve = phi_along_x(&phis[c.min(phis.len() - 1)], norm, &rows, d, &xs);
        let t = axis.truth[k];
        crossing.push(crossing_nearest(&xs, &curve, t, axis.infeasible_above[k]));
        truth.push(t);
        phi.push(curve);
    }
    BoundaryArtifact {
        xs,
        phi,
        crossing,
        truth,
    }
}

trait FlattenOk<'a> {
    fn flatten_ok(self) -> Result<Option<&'a MultiParams>, MethodError>;
}

impl<'a> FlattenOk<'a> for Option<Option<&'a MultiParams>> {
    /// A multi-modal design without multi-modal parameters is a config error.
    fn flatten_ok(self) -> Result<Option<&'a MultiParams>, MethodError> {
        match self {
            None => Ok(None),
            Some(Some(m)) => Ok(Some(m)),
            Some(None) => Err(MethodError::Other("multi-modal parameters missing".into())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::mujoco::MujocoConfig;
    use crate::experts::demos::DemoSet;
    use crate::experts::Mixture;
    use crate::methods::{MethodConfig, RunOutput};
    use crate::seed::SeedTree;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Mutex;

    /// Six 15-step random-action demonstrations of Half-Cheetah, three per type.
    fn mixture() -> Mixture {
        mixture_with(true)
    }

    /// [`mixture`], with or without its `agent_type` labels.
    fn mixture_with(labelled: bool) -> Mixture {
        let cfg = EnvConfig::Mujoco(MujocoConfig {
            task: "blocked-half-cheetah".into(),
            horizon: 15,
            contact_forces: true,
        });
        let mut env = cfg.make().unwrap();
        let mut rng = crate::seed::SeedTree::new(3).rng("demos");
        let mut trajectories = Vec::new();
        for i in 0..6u64 {
            let mut obs = env.reset(i);
            let mut t = DemoTrajectory {
                obs: vec![],
                actions: vec![],
                rewards: vec![],
                terminated: false,
            };
            for _ in 0..15 {
                let a: Vec<f64> = (0..6)
                    .map(|_| (rng.next_u32() as f64 / u32::MAX as f64) * 2.0 - 1.0)
                    .collect();
                t.obs.extend(obs.iter().map(|&v| v as f32));
                t.actions.extend(a.iter().map(|&v| v as f32));
                let st = env.step(&Action::Continuous(a));
                t.rewards.push(st.reward as f32);
                obs = st.obs;
            }
            trajectories.push(t);
        }
        let set = DemoSet {
            obs_dim: 18,
            act_dim: 6,
            trajectories,
            labels: labelled.then(|| vec![0, 1, 0, 1, 0, 1]),
            source: "test".into(),
        };
        Mixture::select_demos(&set, 6, 2, &mut SeedTree::new(1).rng("mixture")).unwrap()
    }

    fn method(name: &str, iterations: u32) -> MethodConfig {
        let env = MujocoConfig {
            task: "blocked-half-cheetah".into(),
            horizon: 15,
            contact_forces: true,
        };
        let m = crate::methods::lookup(name).unwrap();
        let mut params = m.defaults(crate::spec::Profile::Quick, &EnvConfig::Mujoco(env));
        params.iterations = iterations;
        params.sample_rollouts = 4;
        params.constraint.epochs = 3;
        let c = params.continuous.as_mut().unwrap();
        c.forward_steps = 30;
        c.n_envs = 2;
        c.ppo.n_steps = 15;
        c.ppo.batch_size = 10;
        if let Some(d) = params.multi.as_mut().and_then(|m| m.density.as_mut()) {
            d.epochs = 2;
        }
        MethodConfig {
            name: name.into(),
            label: name.into(),
            params,
        }
    }

    /// A run's result and the checkpoints it wrote.
    type Outcome = (Result<RunOutput, MethodError>, Vec<(u32, Vec<u8>)>);

    /// Runs `m`; `stop_after` sets the cancel flag once that iteration is done.
    fn run(m: &MethodConfig, resume: Option<&[u8]>, stop_after: Option<u32>) -> Outcome {
        run_on(m, &mixture(), resume, stop_after)
    }

    fn run_on(
        m: &MethodConfig,
        experts: &Mixture,
        resume: Option<&[u8]>,
        stop_after: Option<u32>,
    ) -> Outcome {
        let env = EnvConfig::Mujoco(MujocoConfig {
            task: "blocked-half-cheetah".into(),
            horizon: 15,
            contact_forces: true,
        });
        let cancel = AtomicBool::new(false);
        let saved = Mutex::new(Vec::new());
        let progress = |i: u32, _: u32| {
            if Some(i) == stop_after {
                cancel.store(true, Ordering::SeqCst);
            }
        };
        let checkpoint =
            |i: u32, b: Vec<u8>, _: Vec<(String, f64)>| saved.lock().unwrap().push((i, b));
        let ctx = RunContext {
            env: &env,
            method: m,
            seeds: SeedTree::new(11).child("method"),
            experts,
            eval_episodes: 2,
            eval_deterministic: true,
            progress: &progress,
            cancel: &cancel,
            resume,
            checkpoint: &checkpoint,
        };
        let out = crate::methods::lookup(&m.name).unwrap().run(&ctx);
        (out, saved.into_inner().unwrap())
    }

    #[test]
    fn interrupted_run_resumes_to_identical_results() {
        for name in ["mmicrl", "infogail-icrl", "meicrl"] {
            let m = method(name, 3);
            let (whole, saved) = run(&m, None, None);
            let whole = whole.unwrap();
            // A checkpoint after each iteration but the last.
            assert_eq!(
                saved.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
                vec![1, 2],
                "{name}"
            );
            // Stopped after iteration 1, then resumed from its checkpoint.
            let (stopped, saved1) = run(&m, None, Some(1));
            assert!(matches!(stopped, Err(MethodError::Interrupted)), "{name}");
            assert_eq!(saved1.len(), 1, "{name}");
            assert_eq!(saved1[0].1, saved[0].1, "{name}: checkpoints differ");
            let (resumed, saved2) = run(&m, Some(&saved1[0].1), None);
            let resumed = resumed.unwrap();
            assert_eq!(saved2.iter().map(|(i, _)| *i).collect::<Vec<_>>(), vec![2]);
            assert_eq!(resumed.metrics, whole.metrics, "{name}");
            assert_eq!(resumed.evaluations, whole.evaluations, "{name}");
            assert_eq!(resumed.artifacts, whole.artifacts, "{name}");
            assert!(whole.metrics.iter().any(|x| x.iteration == 1), "{name}");
        }
    }

    #[test]
    fn aligned_codes_name_each_split_as_the_last_one_and_resume_exactly() {
        let mut m = method("mmicrl", 4);
        m.params.multi.as_mut().unwrap().align_codes = true;
        m.params.continuous.as_mut().unwrap().identifier_inputs =
            IdentifierInputs::BetweenTrajectories;
        let (whole, saved) = run(&m, None, None);
        let whole = whole.unwrap();
        let its = |name: &str| -> Vec<u32> {
            whole
                .metrics
                .iter()
                .filter(|x| x.name == name)
                .map(|x| x.iteration)
                .collect()
        };
        // Renaming is decided from round 2 on; the kept dims are every round's.
        assert_eq!(its("ident/renamed"), [2, 3, 4]);
        assert_eq!(its("ident/prev_agreement"), [2, 3, 4]);
        assert_eq!(its("ident/inputs_kept"), [1, 2, 3, 4]);
        let art = whole
            .artifacts
            .iter()
            .find(|a| a.name == "identification")
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&art.bytes).unwrap();
        let codes: Vec<Vec<usize>> = serde_json::from_value(v["codes"].clone()).unwrap();
        assert_eq!(codes.len(), 4);
        // Each round's split, as named, agrees with the round before it on at
        // least half the trajectories: the other naming would agree less.
        for r in 1..codes.len() {
            let same = codes[r]
                .iter()
                .zip(&codes[r - 1])
                .filter(|(a, b)| a == b)
                .count();
            assert!(2 * same >= codes[r].len(), "round {}: {codes:?}", r + 1);
        }
        let (resumed, _) = run(&m, Some(&saved[1].1), None);
        let resumed = resumed.unwrap();
        assert_eq!(resumed.metrics, whole.metrics);
        assert_eq!(resumed.artifacts, whole.artifacts);
    }

    #[test]
    fn a_reinitialised_decaying_density_changes_later_rounds_only_and_resumes_exactly() {
        let base = method("mmicrl", 3);
        let mut m = base.clone();
        let d = m.params.multi.as_mut().unwrap().density.as_mut().unwrap();
        d.reinit = true;
        d.lr_decay = 0.6;
        let (whole, saved) = run(&m, None, None);
        let whole = whole.unwrap();
        let (plain, _) = run(&base, None, None);
        let plain = plain.unwrap();
        let nll = |o: &RunOutput, it: u32| -> f64 {
            o.metrics
                .iter()
                .find(|x| x.iteration == it && x.name == "density/nll")
                .unwrap()
                .value
        };
        // Round 1 is the same computation (fresh model, lr × 0.6⁰); from
        // round 2 on the model is a fresh one at a lower lr.
        assert_eq!(nll(&whole, 1), nll(&plain, 1));
        assert_ne!(nll(&whole, 2), nll(&plain, 2));
        // Stopped after round 1, resumed: the same run (the fresh model of
        // round 2 comes from the seeds, not from the checkpoint).
        let (stopped, saved1) = run(&m, None, Some(1));
        assert!(matches!(stopped, Err(MethodError::Interrupted)));
        assert_eq!(saved1[0].1, saved[0].1);
        let (resumed, _) = run(&m, Some(&saved1[0].1), None);
        let resumed = resumed.unwrap();
        assert_eq!(resumed.metrics, whole.metrics);
        assert_eq!(resumed.evaluations, whole.evaluations);
    }

    #[test]
    fn what_the_identifier_sees_changes_its_fit_and_not_the_first_forward_phase() {
        let base = method("mmicrl", 1);
        let mut m = base.clone();
        m.params.continuous.as_mut().unwrap().identifier_inputs = IdentifierInputs::State;
        let (all, _) = run(&base, None, None);
        let (state, _) = run(&m, None, None);
        let (all, state) = (all.unwrap(), state.unwrap());
        let metric = |o: &RunOutput, name: &str| -> f64 {
            o.metrics
                .iter()
                .find(|x| x.iteration == 1 && x.name == name)
                .unwrap()
                .value
        };
        // Round 1's forward phase has no augmentation and φ is untouched
        // by the key: the same policies, costs and nominal data.
        for name in [
            "solver/mean_cost/code0",
            "solver/mean_cost/code1",
            "train/nominal_steps",
        ] {
            assert_eq!(metric(&all, name), metric(&state, name), "{name}");
        }
        // The CFDE fits those data without the action dims: another fit.
        assert_ne!(metric(&all, "density/nll"), metric(&state, "density/nll"));
    }

    #[test]
    fn known_types_give_every_round_the_true_labels() {
        let ident = |known: bool| -> Vec<f64> {
            let mut m = method("mmicrl", 3);
            m.params.multi.as_mut().unwrap().known_types = known;
            let (out, _) = run(&m, None, None);
            let out = out.unwrap();
            let acc = |name: &str| -> Vec<f64> {
                out.metrics
                    .iter()
                    .filter(|x| x.name == name)
                    .map(|x| x.value)
                    .collect()
            };
            let steps = acc("recovery/ident_step_accuracy");
            assert_eq!(steps.len(), 3);
            if known {
                assert_eq!(steps, [1.0; 3]);
            }
            acc("recovery/ident_accuracy")
        };
        assert_eq!(ident(true), [1.0; 3]);
        // The random-action demonstrations of the two types are alike, so the
        // density (two epochs) does not recover the types by itself: the flag
        // is what makes the identification exact.
        let learned = ident(false);
        assert!(learned.iter().any(|&a| a < 1.0), "{learned:?}");
    }

    #[test]
    fn unlabelled_demonstrations_match_codes_to_types_by_the_true_constraints() {
        let unlabelled = mixture_with(false);
        assert_eq!(unlabelled.labels_for_evaluation(), None);
        for name in ["mmicrl", "meicrl"] {
            let (out, _) = run_on(&method(name, 2), &unlabelled, None, None);
            let out = out.unwrap();
            // No identification accuracy without labels, but both types evaluated.
            assert!(
                !out.metrics
                    .iter()
                    .any(|x| x.name.starts_with("recovery/ident")),
                "{name}"
            );
            for k in 0..2 {
                let n = format!("eval/violation_rate/type{k}");
                assert_eq!(
                    out.metrics.iter().filter(|x| x.name == n).count(),
                    2,
                    "{name}"
                );
                assert_eq!(
                    out.evaluations
                        .iter()
                        .filter(|(_, e)| e.agent_type == k)
                        .count(),
                    2,
                    "{name}"
                );
            }
            // Each type's evaluated episodes are its matched code's, judged by
            // its own constraint, and the codes differ between the types.
            let agents: Vec<usize> = (0..2)
                .map(|k| {
                    out.evaluations
                        .iter()
                        .find(|(_, e)| e.agent_type == k)
                        .unwrap()
                        .1
                        .agent
                })
                .collect();
            if name == "mmicrl" {
                assert_ne!(agents[0], agents[1]);
            } else {
                assert_eq!(agents, [0, 0]);
            }
            // Identical on a rerun.
            let (again, _) = run_on(&method(name, 2), &unlabelled, None, None);
            assert_eq!(again.unwrap().metrics, out.metrics, "{name}");
        }
        let mut m = method("mmicrl", 1);
        m.params.multi.as_mut().unwrap().known_types = true;
        let e = run_on(&m, &unlabelled, None, None)
            .0
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("need demonstrations with agent_type labels"),
            "{e}"
        );
    }

    #[test]
    fn a_checkpoint_of_another_configuration_is_refused() {
        let (_, saved) = run(&method("mmicrl", 2), None, None);
        let (r, _) = run(&method("meicrl", 2), Some(&saved[0].1), None);
        let e = r.unwrap_err().to_string();
        assert!(e.contains("checkpoint"), "{e}");
    }

    #[test]
    fn standardiser_centres_and_scales_and_keeps_constant_dims() {
        let rows = [1.0f32, 5.0, 3.0, 5.0];
        let s = Standardiser::fit(&rows, 2);
        assert_eq!(s.mean, vec![2.0, 5.0]);
        assert_eq!(s.std, vec![1.0, 1.0]);
        let mut x = rows.to_vec();
        s.apply(&mut x);
        assert_eq!(x, vec![-1.0, 0.0, 1.0, 0.0]);
        assert_eq!(s.row(&[4.0], &[5.0]), vec![2.0, 0.0]);
    }

    #[test]
    fn a_zeroed_span_hides_those_dims_from_a_model_and_nothing_else() {
        // Four dims, each mean 0 and std 1 on these rows; dims [1, 3) zeroed.
        let rows = [1.0f32, 2.0, -3.0, 4.0, -1.0, -2.0, 3.0, -4.0];
        let full = Standardiser::fit(&rows, 4);
        assert_eq!(full.std, vec![1.0, 2.0, 3.0, 4.0]);
        let ident = full.zeroing_span(1, 3);
        let mut x = rows.to_vec();
        full.apply(&mut x);
        assert_eq!(x, vec![1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0, -1.0]);
        assert_eq!(
            ident.view(&x).to_vec(),
            vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]
        );
        // The full view is the rows themselves, not a copy.
        assert!(matches!(full.view(&x), std::borrow::Cow::Borrowed(_)));
        assert_eq!(
            ident.row(&[3.0, 9.0, 9.0], &[-8.0]),
            vec![3.0, 0.0, 0.0, -2.0]
        );
    }

    #[test]
    fn between_trajectory_shares_by_hand_and_the_dims_they_keep() {
        // Two trajectories of two steps, three dims:
        // dim 0 is constant within each trajectory (1, 1 | 3, 3): share 1;
        // dim 1 is the same sequence in both (0, 2 | 0, 2): share 0;
        // dim 2 (0, 2 | 2, 4): means 1 and 3 around 2 give between 1; its
        // total is mean((x − 2)²) = (4 + 0 + 0 + 4) / 4 = 2: share 1/2.
        let x = [
            1.0f32, 0.0, 0.0, //
            1.0, 2.0, 2.0, //
            3.0, 0.0, 2.0, //
            3.0, 2.0, 4.0,
        ];
        let share = between_trajectory_share(&x, &[0, 0, 1, 1], 2, 3);
        for (got, want) in share.iter().zip([1.0, 0.0, 0.5]) {
            assert!((got - want).abs() < 1e-12, "{share:?}");
        }
        assert_eq!(between_trajectory_dims(&share), [0, 2]);
        // Unequal lengths weight each trajectory's mean by its steps:
        // (0 | 3, 3): mean 2, between (1·4 + 2·1)/3 = 2 = total: share 1.
        let s = between_trajectory_share(&[0.0, 3.0, 3.0], &[0, 1, 1], 2, 1);
        assert!((s[0] - 1.0).abs() < 1e-12, "{s:?}");
        // No dim at 1/2: the closest one alone; a dim without spread shares 0.
        assert_eq!(between_trajectory_dims(&[0.1, 0.4, 0.3]), [1]);
        let flat = between_trajectory_share(&[5.0, 5.0], &[0, 1], 2, 1);
        assert_eq!(flat, [0.0]);
        // The identifier's view keeps those dims and zeroes the rest.
        let norm = Standardiser::fit(&x, 3).keeping(&[0, 2]);
        assert_eq!(norm.zeroed_dims.as_deref(), Some(&[1usize][..]));
        let mut rows = vec![1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        norm.mask(&mut rows);
        assert_eq!(rows, [1.0, 0.0, 3.0, 4.0, 0.0, 6.0]);
        // Keeping every dim is no mask at all.
        let all = Standardiser::fit(&x, 3).keeping(&[0, 1, 2]);
        assert!(matches!(all.view(&rows), std::borrow::Cow::Borrowed(_)));
    }

    #[test]
    fn leaving_out_contact_forces_needs_an_environment_that_has_them() {
        let mut m = method("mmicrl", 1);
        m.params.continuous.as_mut().unwrap().identifier_inputs =
            IdentifierInputs::WithoutContactForces;
        let e = run(&m, None, None).0.unwrap_err().to_string();
        assert!(
            e.contains("needs an environment with real contact forces"),
            "{e}"
        );
    }

    #[test]
    fn episodes_are_judged_by_each_types_own_constraint() {
        // Type 0 first violates at step 2, type 1 at step 1: the feasible
        // reward sums the rewards strictly before that step.
        let r = EpisodeRecord {
            x: vec![],
            rewards: vec![1.0, 2.0, 3.0],
            costs: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            positions: vec![],
        };
        let e0 = r.judge(0, 2, 1);
        assert_eq!(
            (e0.feasible_reward, e0.violated, e0.reward),
            (3.0, true, 6.0)
        );
        assert_eq!((e0.agent_type, e0.agent), (0, 1));
        let e1 = r.judge(1, 2, 0);
        assert_eq!((e1.feasible_reward, e1.violated), (1.0, true));
        let clean = EpisodeRecord {
            costs: vec![0.0; 6],
            ..r
        };
        assert_eq!(clean.judge(1, 2, 0).feasible_reward, 6.0);
    }

    #[test]
    fn the_learned_cost_is_minus_log_phi_of_the_standardised_pair() {
        // φ with no hidden layer: σ(w·x + b) with w = (1, 0), b = 0.
        let spec = logistic(2);
        let phi = NativeMlp::try_from_params(&spec, &[1.0, 0.0, 0.0]).unwrap();
        let norm = obs_and_action_norm();
        let c = PhiCost {
            phi: &phi,
            norm: &norm,
            form: CostForm::Log,
        };
        // Standardised obs (3 − 1)/2 = 1: φ = σ(1), cost = ln(1 + e^−1).
        let got = c.cost(&[3.0], &[5.0], &[], &[], 0);
        let want = (1.0 + (-1.0f64).exp()).ln();
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }

    #[test]
    fn a_state_only_phi_gives_the_same_cost_whatever_the_action() {
        // φ = σ(x_obs + x_act) on the standardised pair: with every dim
        // (3 − 1)/2 + (5 − 0)/1 = 6, so cost ln(1 + e^−6); on the state only
        // the action enters as 0: ln(1 + e^−1), for any action.
        let spec = logistic(2);
        let phi = NativeMlp::try_from_params(&spec, &[1.0, 1.0, 0.0]).unwrap();
        let full = obs_and_action_norm();
        let state = full.zeroing_from(1);
        let cost = |norm: &Standardiser, a: f64| {
            PhiCost {
                phi: &phi,
                norm,
                form: CostForm::Log,
            }
            .cost(&[3.0], &[a], &[], &[], 0)
        };
        assert!((cost(&full, 5.0) - (1.0 + (-6.0f64).exp()).ln()).abs() < 1e-6);
        for a in [-1.0, 0.0, 5.0] {
            let got = cost(&state, a);
            assert!(
                (got - (1.0 + (-1.0f64).exp()).ln()).abs() < 1e-6,
                "{a}: {got}"
            );
        }
        // φ's view of standardised rows: borrowed when every dim is kept.
        let rows = [1.0f32, 2.0, 3.0, 4.0];
        assert!(matches!(full.view(&rows), std::borrow::Cow::Borrowed(_)));
        assert_eq!(&*state.view(&rows), [1.0, 0.0, 3.0, 0.0]);
        // Standardised rows are masked the same way.
        let mut rows = vec![1.0f32, 2.0, 3.0, 4.0];
        state.mask(&mut rows);
        assert_eq!(rows, [1.0, 0.0, 3.0, 0.0]);
        full.mask(&mut rows);
        assert_eq!(rows, [1.0, 0.0, 3.0, 0.0]);
    }

    #[test]
    fn a_state_only_phi_cannot_separate_experts_from_nominal_steps_by_their_actions() {
        // Experts and nominal steps share their states and differ only in the
        // action (0 against ±1, a stochastic policy's spread): φ on every dim
        // learns to separate them, φ on the state only cannot.
        let spec = MlpSpec {
            input: 2,
            hidden: vec![8],
            output: 1,
            hidden_activation: Activation::Relu,
            output_activation: Activation::Sigmoid,
        };
        let c = ConstraintParams {
            hidden: vec![8],
            lr: 1e-2,
            lr_decay: 1.0,
            epochs: 300,
            reg: 0.0,
        };
        let states = [-1.0f32, -0.5, 0.0, 0.5, 1.0];
        let expert_raw: Vec<f32> = states.iter().flat_map(|&s| [s, 0.0]).collect();
        let nom_raw: Vec<f32> = states
            .iter()
            .enumerate()
            .flat_map(|(i, &s)| [s, if i % 2 == 0 { 1.0 } else { -1.0 }])
            .collect();
        let gap = |inputs: PhiInputs| {
            let norm = Standardiser {
                mean: vec![0.0, 0.0],
                std: vec![1.0, 1.0],
                zeroed_from: None,
                zeroed_span: None,
                zeroed_dims: None,
            };
            let norm = match inputs {
                PhiInputs::StateAction => norm,
                PhiInputs::State => norm.zeroing_from(1),
            };
            let (mut ex, mut nx) = (expert_raw.clone(), nom_raw.clone());
            norm.apply(&mut ex);
            norm.apply(&mut nx);
            let mut phis = vec![NativeMlp::try_new(&spec, 7).unwrap()];
            let mut opts = vec![Adam::new(AdamConfig {
                lr: c.lr,
                ..Default::default()
            })];
            train_phis(
                &mut phis,
                &mut opts,
                &c,
                &crate::methods::kit::loss::Bce,
                0,
                &ex,
                &[0, 0, 0, 0, 0],
                &[0; 5],
                &nx,
                &[0; 5],
                &[0, 1, 2, 3, 4],
                &mut [Vec::new()],
                0,
                0.0,
                2,
                &mut Vec::new(),
            )
            .unwrap();
            let mean = |x: &[f32]| phis[0].forward(x, 5).iter().sum::<f32>() / 5.0;
            mean(&ex) - mean(&nx)
        };
        let full = gap(PhiInputs::StateAction);
        let state = gap(PhiInputs::State);
        assert!(
            full > 0.3,
            "φ on (s, a) should separate by the action: {full}"
        );
        assert!(
            state.abs() < 1e-6,
            "φ on s alone sees the same rows: {state}"
        );
    }

    /// φ(x) = σ(w·x + b) on `input` inputs, no hidden layer.
    fn logistic(input: usize) -> MlpSpec {
        MlpSpec {
            input,
            ..logistic_1d()
        }
    }

    /// (obs, action) of one dim each: obs standardised as (o − 1)/2, the action as is.
    fn obs_and_action_norm() -> Standardiser {
        Standardiser {
            mean: vec![1.0, 0.0],
            std: vec![2.0, 1.0],
            zeroed_from: None,
            zeroed_span: None,
            zeroed_dims: None,
        }
    }

    /// φ(x) = σ(w·x + b) on one input: the smallest φ the loss tests need.
    fn logistic_1d() -> MlpSpec {
        MlpSpec {
            input: 1,
            hidden: vec![],
            output: 1,
            hidden_activation: Activation::Relu,
            output_activation: Activation::Sigmoid,
        }
    }

    /// A φ loss that records the nominal batches it is given and stops.
    struct Spy(std::cell::RefCell<Vec<(Vec<usize>, usize)>>);

    impl ConstraintLoss for Spy {
        type State = ();
        fn begin(&self, _: &[f32], n: &StepBatch) {
            self.0.borrow_mut().push((n.traj.clone(), n.n_traj));
        }
        fn grad(
            &self,
            _: &(),
            _: &[f32],
            _: &StepBatch,
            _: &[f32],
            _: &StepBatch,
            _: f64,
        ) -> Option<crate::methods::kit::loss::LossGrad> {
            None
        }
    }

    #[test]
    fn phi_sees_each_nominal_step_with_its_own_trajectory_replay_included() {
        // Code 0's nominal trajectories have 1 and 3 steps (code 1's 2 steps
        // sit between them); one past iteration is kept.
        let spec = logistic_1d();
        let mut phis = vec![NativeMlp::try_new(&spec, 1).unwrap()];
        let mut opts = vec![Adam::new(AdamConfig::default())];
        let c = ConstraintParams {
            hidden: vec![],
            lr: 1e-3,
            lr_decay: 1.0,
            epochs: 1,
            reg: 0.0,
        };
        let spy = Spy(Default::default());
        let mut replay = vec![Vec::new()];
        let nom_x = [0.0f32; 6];
        let nom_code = [0, 1, 1, 0, 0, 0];
        let nom_traj = [0, 1, 1, 2, 2, 2];
        for it in 0..2 {
            train_phis(
                &mut phis,
                &mut opts,
                &c,
                &spy,
                it,
                &[0.0],
                &[0],
                &[0],
                &nom_x,
                &nom_code,
                &nom_traj,
                &mut replay,
                1,
                0.0,
                1,
                &mut Vec::new(),
            )
            .unwrap();
        }
        let seen = spy.0.into_inner();
        assert_eq!(seen[0], (vec![0, 1, 1, 1], 2));
        assert_eq!(seen[1], (vec![0, 1, 1, 1, 2, 3, 3, 3], 4));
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

    #[test]
    fn expert_budget_is_the_mean_learned_cost_of_each_codes_own_expert_steps() {
        // φ_0(x) = σ(2x), φ_1(x) = σ(1), φ_2 has no expert steps.
        let spec = logistic_1d();
        let phis = vec![
            NativeMlp::try_from_params(&spec, &[2.0, 0.0]).unwrap(),
            NativeMlp::try_from_params(&spec, &[0.0, 1.0]).unwrap(),
            NativeMlp::try_from_params(&spec, &[1.0, 0.0]).unwrap(),
        ];
        let sig = |v: f64| 1.0 / (1.0 + (-v).exp());
        let x = [0.5, -1.0, 1.5];
        let codes = [0, 1, 0];
        let b = expert_budgets(&phis, &x, &codes, 1, CostForm::Log);
        let want0 = (-sig(1.0).ln() - sig(3.0).ln()) / 2.0;
        let want1 = -sig(1.0).ln();
        assert!((b[0].unwrap() - want0).abs() < 1e-6, "{b:?} vs {want0}");
        assert!((b[1].unwrap() - want1).abs() < 1e-6, "{b:?} vs {want1}");
        assert_eq!(b[2], None);
        let soft = expert_budgets(&phis, &x, &codes, 1, CostForm::Soft);
        assert!((soft[0].unwrap() - (2.0 - sig(1.0) - sig(3.0)) / 2.0).abs() < 1e-6);
    }

    #[test]
    fn expert_negatives_teach_phi_z_that_the_other_codes_experts_are_infeasible() {
        // Code 0's experts and nominal steps both sit at x = +1, so objective
        // (7) tells φ_0 nothing about x = −1, where code 1's experts are.
        // With negatives, φ_0(−1) must fall below one half; without, it stays
        // where the initialisation put it.
        let spec = logistic_1d();
        let c = ConstraintParams {
            hidden: vec![],
            lr: 0.05,
            lr_decay: 1.0,
            epochs: 200,
            reg: 0.0,
        };
        let phi0_at = |w: f64| {
            let mut phis = vec![
                NativeMlp::try_from_params(&spec, &[0.0, 0.0]).unwrap(),
                NativeMlp::try_from_params(&spec, &[0.0, 0.0]).unwrap(),
            ];
            let mut opts = vec![
                Adam::new(AdamConfig::default()),
                Adam::new(AdamConfig::default()),
            ];
            let mut metrics = Vec::new();
            train_phis(
                &mut phis,
                &mut opts,
                &c,
                &crate::methods::kit::loss::Eq7,
                0,
                &[1.0, 1.0, -1.0, -1.0],
                &[0, 0, 1, 1],
                &[0, 0, 1, 1],
                &[1.0, 1.0, -1.0, -1.0],
                &[0, 0, 1, 1],
                &[0, 0, 1, 1],
                &mut [Vec::new(), Vec::new()],
                0,
                w,
                1,
                &mut metrics,
            )
            .unwrap();
            let seen = metrics
                .iter()
                .any(|(k, _)| k == "train/phi_other_experts/code0");
            (phis[0].forward(&[-1.0], 1)[0], seen)
        };
        let (without, seen_without) = phi0_at(0.0);
        let (with, seen_with) = phi0_at(1.0);
        assert!((without - 0.5).abs() < 1e-6, "{without}");
        assert!(with < 0.2, "φ_0(−1) = {with} with negatives");
        assert!(!seen_without && seen_with);
    }

    #[test]
    fn crossing_is_interpolated_signed_and_nearest_to_the_truth() {
        let xs = [-4.0, -2.0, 0.0, 2.0, 4.0];
        // Low on the left, rising through 0.5 between −4 and −2 (at −3), and
        // falling through it between 2 and 4 (at 3).
        let phi = [0.0, 1.0, 1.0, 0.8, 0.2];
        // Type 0 (infeasible below): the rising crossing, wherever the truth.
        assert_eq!(crossing_nearest(&xs, &phi, -3.0, false), Some(-3.0));
        assert_eq!(crossing_nearest(&xs, &phi, 3.0, false), Some(-3.0));
        // Type 1 (infeasible above): the falling one, even with the rising
        // one nearer the truth (|−3 − (−1)| = 2 < |3 − (−1)| = 4).
        let c = crossing_nearest(&xs, &phi, 3.0, true).unwrap();
        assert!((c - 3.0).abs() < 1e-12, "{c}");
        let c = crossing_nearest(&xs, &phi, -1.0, true).unwrap();
        assert!((c - 3.0).abs() < 1e-12, "{c}");
        // Of two falling crossings, the nearer: 0.5 at x = −1 and x = 3.
        let two = [1.0, 0.0, 1.0, 1.0, 0.0];
        let c = crossing_nearest(&xs, &two, -2.0, true).unwrap();
        assert!((c + 3.0).abs() < 1e-12, "{c}");
        let c = crossing_nearest(&xs, &two, 2.0, true).unwrap();
        assert!((c - 3.0).abs() < 1e-12, "{c}");
        // Touching 0.5 from above and falling on counts once, at the touch.
        assert_eq!(
            crossing_nearest(&xs, &[0.9, 0.5, 0.2, 0.2, 0.2], 0.0, true),
            Some(-2.0)
        );
        assert_eq!(crossing_nearest(&xs, &[0.9; 5], 0.0, true), None);
        assert_eq!(
            crossing_nearest(&xs, &[0.1, 0.2, 0.3, 0.2, 0.1], 0.0, false),
            None
        );
    }
}
