//! The phases of the single-constraint baselines (B2CL, MEICRL) on the
//! Gridworld, run by the engine with one code and no identification: one
//! constraint model φ for the whole unlabeled mixture, in alternation with
//! the exact forward solver.
//!
//! Per outer iteration: sample nominal trajectories from the current policy,
//! update φ with the method's loss, solve the forward problem under the
//! learned cost c = 1 − φ, evaluate.

use super::engine::{self, bad_checkpoint, Metrics, Phases, Shared};
use super::kit::grid::{expert_discounted_cost, gather, phi_map, step_batch};
use super::kit::loss::{mean, ConstraintLoss, StepBatch};
use super::kit::output::{json, ModelArtifact, TrajectoriesArtifact};
use super::params::{ConstraintParams, MethodParams, SolverParams};
use super::{Method, MethodError, Metric, RunContext, RunOutput};
use crate::envs::gridworld::mdp::{grid_tables, rollout, GridTables, Trajectory};
use crate::envs::gridworld::GridMap;
use crate::envs::EnvConfig;
use crate::eval;
use crate::eval::oracle;
use crate::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec};
use crate::rl::forward;
use crate::rl::ppo::RngState;
use crate::seed::{Rng, SeedTree};
use serde::{Deserialize, Serialize};

/// The stored map of what a run learned.
#[derive(Debug, Serialize)]
pub struct ConstraintMapArtifact<'a> {
    /// Rows of the map.
    pub rows: usize,
    /// Columns of the map.
    pub cols: usize,
    /// One grid per learned model: learned cost 1 − φ per cell (as next state).
    pub cost: Vec<Vec<f64>>,
    /// The final Lagrange multiplier ν of each learned model's policy.
    pub nu: Vec<f64>,
    /// Per true type, the learned model that acts for it (`None` where none does).
    pub agent_for_type: Vec<Option<usize>>,
    /// The map the run learned on.
    pub map: &'a GridMap,
    /// Per true type, the oracle's set (`eval::oracle`; evaluation only):
    /// what that type's demonstrations determine.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub oracle: Option<Vec<Vec<bool>>>,
}

/// Runs a single-constraint method (its loss `loss`) on `ctx`'s environment: the
/// continuous loop for MuJoCo and driving, one φ per type with `per_type`, else one φ
/// for the whole Gridworld mixture. Fails for an unsupported environment, a
/// checkpoint that does not fit the run, a cancelled run, or a failed fit.
pub fn run_single<L: ConstraintLoss>(
    method: &dyn Method,
    ctx: &RunContext,
    loss: &L,
) -> Result<RunOutput, MethodError> {
    if ctx.env.is_continuous() {
        return super::continuous::run_single_constraint(ctx, loss);
    }
    let EnvConfig::Gridworld(map) = ctx.env else {
        return Err(MethodError::UnsupportedEnv {
            method: ctx.method.name.clone(),
            env: ctx.env.label().to_string(),
        });
    };
    let _ = method;
    if ctx.method.params.per_type {
        return super::per_type::run(ctx, map, loss);
    }
    let experts: Vec<&Trajectory> = ctx.experts.trajectories.iter().collect();
    let phases = Fit::new(ctx, map, loss, &experts, &ctx.seeds, None)?;
    let shared = Shared::new(&ctx.seeds, experts.len(), 1, map.n_types());
    let iterations = ctx.method.params.iterations;
    let fit = engine::run(ctx, phases, shared, iterations, engine::Hooks::of(ctx))?;
    let n_types = map.n_types();
    let mut out = RunOutput {
        metrics: fit.metrics,
        evaluations: fit.evaluations,
        artifacts: Vec::new(),
    };
    out.artifacts.push(json(
        "constraint_map",
        "constraint_map",
        &ConstraintMapArtifact {
            rows: map.rows,
            cols: map.cols,
            cost: vec![fit.cost],
            nu: vec![fit.nu],
            agent_for_type: vec![Some(0); n_types],
            map,
            oracle: fit.oracle,
        },
    )?);
    // The one policy acts for every type; keep its trajectories once.
    out.artifacts.push(json(
        "trajectories",
        "trajectories",
        &TrajectoriesArtifact {
            agents: vec![fit.trajectories],
        },
    )?);
    out.artifacts.push(json(
        "phi",
        "model_weights",
        &ModelArtifact {
            spec: fit.spec,
            params: fit.params,
        },
    )?);
    Ok(out)
}

/// What one single-constraint fit learned: its metrics and final evaluation,
/// the final learned cost 1 − φ per cell, ν, the evaluation trajectories
/// (cell paths) and φ's weights.
#[derive(Serialize, Deserialize)]
pub struct Fitted {
    /// Every metric of every iteration.
    pub metrics: Vec<Metric>,
    /// The final iteration's evaluation episodes, with that iteration.
    pub evaluations: Vec<(u32, eval::Episode)>,
    /// Learned cost 1 − φ of each cell (as the next state), row-major.
    pub cost: Vec<f64>,
    /// The final Lagrange multiplier ν.
    pub nu: f64,
    /// Cell paths of the final evaluation's trajectories, at most `eval_episodes`.
    pub trajectories: Vec<Vec<(usize, usize)>>,
    /// φ's network shape.
    pub spec: MlpSpec,
    /// φ's final weights.
    pub params: Vec<f32>,
    /// The oracle's set per true type, where the demonstrations are labelled.
    pub oracle: Option<Vec<Vec<bool>>>,
}

/// What one fit carries from one outer iteration to the next beside the
/// engine's state, as one serialisable value: φ's weights and optimiser, the
/// policy (action probabilities per state) and ν, and the generators' exact
/// positions. Restoring it and running the remaining iterations gives the
/// same numbers as never stopping (test
/// `interrupted_gridworld_runs_resume_to_identical_results`).
#[derive(Clone, Serialize, Deserialize)]
pub struct FitState {
    /// φ's weights.
    pub phi: Vec<f32>,
    /// φ's optimiser state.
    pub opt: Adam,
    /// The policy π(a|s), indexed `s * n_actions + a`.
    pub probs: Vec<f64>,
    /// The Lagrange multiplier ν of the forward solution.
    pub nu: f64,
    /// Generator of the nominal trajectories.
    pub sample_rng: RngState,
    /// Generator of the evaluation episodes.
    pub eval_rng: RngState,
}

/// One single-constraint fit on the Gridworld as the engine's phases: one φ
/// learned from `experts` in alternation with the exact forward solver,
/// evaluated for every true type, or with `only = Some(k)` for type k alone
/// (whose training-side metrics, `train/*` and `solver/*`, then end in
/// `/type{k}`).
pub struct Fit<'a, L> {
    ctx: &'a RunContext<'a>,
    map: &'a GridMap,
    loss: &'a L,
    p: &'a MethodParams,
    sp: &'a SolverParams,
    tables: GridTables,
    experts: &'a [&'a Trajectory],
    expert_batch: StepBatch,
    spec: MlpSpec,
    net: Mlp,
    opt: Adam,
    suffix: String,
    types: Vec<usize>,
    /// The one model for each type it acts for.
    who: Vec<Option<usize>>,
    /// The policy and ν, carried across iterations.
    probs: Vec<f64>,
    nu: f64,
    /// φ's cell map at the last forward solve.
    phi: Vec<f64>,
    /// What each type's demonstrations determine (the hidden labels, for
    /// evaluation only).
    recoverable: Option<Vec<Vec<bool>>>,
    sample_rng: Rng,
    eval_rng: Rng,
    evaluations: Vec<(u32, eval::Episode)>,
    last_trajs: Vec<Trajectory>,
}

impl<'a, L: ConstraintLoss> Fit<'a, L> {
    /// The fit before its first iteration: φ from its seed, and the policy
    /// for the true reward under the untrained φ.
    pub fn new(
        ctx: &'a RunContext<'a>,
        map: &'a GridMap,
        loss: &'a L,
        experts: &'a [&'a Trajectory],
        seeds: &SeedTree,
        only: Option<usize>,
    ) -> Result<Fit<'a, L>, MethodError> {
        let p = &ctx.method.params;
        let sp = p.solver().map_err(|e| MethodError::Other(e.to_string()))?;
        let tables: GridTables = grid_tables(map);
        let n_types = map.n_types();
        let spec = MlpSpec {
            input: map.n_cells(),
            hidden: p.constraint.hidden.clone(),
            output: 1,
            hidden_activation: Activation::Relu,
            output_activation: Activation::Sigmoid,
        };
        let net = Mlp::new(&spec, seeds.seed("phi/init"));
        let opt = Adam::new(AdamConfig {
            lr: p.constraint.lr,
            ..Default::default()
        });
        let types: Vec<usize> = match only {
            Some(k) => vec![k],
            None => (0..n_types).collect(),
        };
        let (first, phi, _) = solve_under(&net, map, &tables, sp, experts, None);
        let recoverable = ctx.experts.labels_for_evaluation().map(|l| {
            let o = oracle::for_solver(sp.gamma, sp.temperature);
            oracle::per_type(map, &ctx.experts.trajectories, l, &o)
        });
        Ok(Fit {
            ctx,
            map,
            loss,
            p,
            sp,
            expert_batch: step_batch(map, experts),
            tables,
            experts,
            spec,
            net,
            opt,
            suffix: only.map_or(String::new(), |k| format!("/type{k}")),
            who: (0..n_types)
                .map(|k| types.contains(&k).then_some(0))
                .collect(),
            types,
            probs: first.probs,
            nu: first.nu,
            phi,
            recoverable,
            sample_rng: seeds.rng("nominal"),
            eval_rng: seeds.rng("eval"),
            evaluations: Vec::new(),
            last_trajs: Vec::new(),
        })
    }
}

/// The single-constraint Gridworld phases: no identification, one code, the
/// exact solver closing each iteration.
impl<'a, L: ConstraintLoss> Phases for Fit<'a, L> {
    type Nominal = StepBatch;
    type Saved<'b>
        = FitState
    where
        Self: 'b;
    type State = FitState;
    type Output = Fitted;
    fn forward_first(&self) -> bool {
        false
    }

    fn n_codes(&self) -> usize {
        1
    }
    fn identifies(&self) -> bool {
        false
    }
    fn forward(&mut self, _: u32, _: &Shared, m: &mut Metrics) -> Result<(), MethodError> {
        let warm = Some((self.probs.clone(), self.nu));
        let (sol, phi, budget) = solve_under(
            &self.net,
            self.map,
            &self.tables,
            self.sp,
            self.experts,
            warm,
        );
        self.phi = phi;
        m.push((format!("solver/budget{}", self.suffix), budget));
        m.extend(sol.metrics(&self.suffix));
        (self.probs, self.nu) = (sol.probs, sol.nu);
        Ok(())
    }
    fn nominal(&mut self, _: &mut Metrics) -> Result<StepBatch, MethodError> {
        let nominal: Vec<Trajectory> = (0..self.p.sample_rollouts)
            .map(|_| rollout(self.map, &self.probs, &mut self.sample_rng))
            .collect();
        let refs: Vec<&Trajectory> = nominal.iter().collect();
        Ok(step_batch(self.map, &refs))
    }
    fn fit_phis(
        &mut self,
        it: u32,
        nominal: &StepBatch,
        _: Option<&[usize]>,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        let c = &self.p.constraint;
        self.opt.set_lr(c.lr * c.lr_decay.powi(it as i32));
        let (last_loss, epochs_run) = update_phi(
            &mut self.net,
            &mut self.opt,
            self.loss,
            c,
            self.map,
            &self.expert_batch,
            nominal,
            it + 1,
            &self.suffix,
            m,
        )?;
        m.push((format!("train/loss{}", self.suffix), last_loss));
        m.push((format!("train/epochs{}", self.suffix), epochs_run as f64));
        phi_metrics(&self.net, [&self.expert_batch, nominal], &self.suffix, m);
        Ok(())
    }
    fn evaluate(
        &mut self,
        iter: u32,
        iterations: u32,
        _: &mut Shared,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        let (episodes, trajs) = eval::evaluate(
            self.map,
            std::slice::from_ref(&self.probs),
            &self.who,
            self.ctx.eval_episodes,
            self.ctx.eval_deterministic,
            &mut self.eval_rng,
        );
        let last = iter == iterations;
        let oracle = self.recoverable.as_deref();
        let mut push = |name: String, value: f64| m.push((name, value));
        eval_metrics(
            self.map,
            &episodes,
            &self.types,
            &self.phi,
            oracle,
            last,
            &mut push,
        );
        if last {
            self.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            self.last_trajs = trajs;
        }
        Ok(())
    }
    fn saved(&self) -> FitState {
        FitState {
            phi: self.net.params(),
            opt: self.opt.clone(),
            probs: self.probs.clone(),
            nu: self.nu,
            sample_rng: RngState::of(&self.sample_rng),
            eval_rng: RngState::of(&self.eval_rng),
        }
    }
    fn restore(&mut self, st: FitState) -> Result<(), MethodError> {
        if st.probs.len() != self.probs.len() {
            return Err(bad_checkpoint(
                &"it does not match this run's configuration",
            ));
        }
        self.net
            .set_params(&st.phi)
            .map_err(|e| bad_checkpoint(&e))?;
        self.opt = st.opt;
        (self.probs, self.nu) = (st.probs, st.nu);
        self.sample_rng = st.sample_rng.restore();
        self.eval_rng = st.eval_rng.restore();
        Ok(())
    }
    fn finish(self, shared: Shared) -> Result<Fitted, MethodError> {
        let trajectories = self
            .last_trajs
            .iter()
            .take(self.ctx.eval_episodes)
            .map(|t| t.cells.clone())
            .collect();
        Ok(Fitted {
            metrics: shared.metrics,
            evaluations: self.evaluations,
            cost: self.phi.iter().map(|f| 1.0 - f).collect(),
            nu: self.nu,
            trajectories,
            spec: self.spec,
            params: self.net.params(),
            oracle: self.recoverable,
        })
    }
}

/// φ's mean on the expert and the nominal steps, as one iteration's metrics.
fn phi_metrics(net: &Mlp, [expert, nominal]: [&StepBatch; 2], suffix: &str, metrics: &mut Metrics) {
    let phi = net.forward_one_hot();
    let e = mean(&gather(&phi, expert));
    metrics.push((format!("train/phi_expert{suffix}"), e));
    let n = mean(&gather(&phi, nominal));
    metrics.push((format!("train/phi_nominal{suffix}"), n));
}

/// The exact forward solution under the learned cost of `net`'s cell map
/// (within the experts' own discounted cost with `expert_budget`), warm-started
/// from `warm`; with the cell map and the budget.
fn solve_under(
    net: &Mlp,
    map: &GridMap,
    tables: &GridTables,
    sp: &SolverParams,
    expert_refs: &[&Trajectory],
    warm: Option<(Vec<f64>, f64)>,
) -> (forward::ForwardSolution, Vec<f64>, f64) {
    let phi = phi_map(net, map);
    let cost: Vec<f64> = tables
        .mdp
        .next
        .iter()
        .map(|&s2| sp.cost.cost(phi[s2]))
        .collect();
    let budget = if sp.expert_budget {
        expert_discounted_cost(map, &phi, expert_refs, sp)
    } else {
        sp.budget
    };
    let problem = forward::Problem {
        mdp: &tables.mdp,
        reward: &tables.reward,
        cost: &cost,
        budget,
    };
    (
        forward::solve(sp.solver, &problem, &sp.settings(), &sp.dual(), warm),
        phi,
        budget,
    )
}

/// φ's epochs of one iteration: the expert steps against the nominal steps
/// under `loss`; the last epoch's loss and the epochs run. The loss's own
/// metrics of the last epoch go to `metrics`, their names ending in `suffix`.
#[allow(clippy::too_many_arguments)]
fn update_phi<L: ConstraintLoss>(
    net: &mut Mlp,
    opt: &mut Adam,
    loss: &L,
    c: &ConstraintParams,
    map: &GridMap,
    expert_batch: &StepBatch,
    nominal_batch: &StepBatch,
    iter: u32,
    suffix: &str,
    metrics: &mut Metrics,
) -> Result<(f64, usize), MethodError> {
    let phi_n0 = gather(&net.forward_one_hot(), nominal_batch);
    let state = loss.begin(&phi_n0, nominal_batch);
    let mut last_loss = f64::NAN;
    let mut epochs_run = 0;
    for _ in 0..c.epochs {
        // φ depends on the cell only: one forward over the cells, then a lookup per step.
        let phi_c = net.forward_one_hot();
        let phi_e = gather(&phi_c, expert_batch);
        let phi_n = gather(&phi_c, nominal_batch);
        let Some((l, ge, gn, extra)) =
            loss.grad(&state, &phi_e, expert_batch, &phi_n, nominal_batch, c.reg)
        else {
            break;
        };
        if !l.is_finite() {
            return Err(MethodError::Numerical(format!(
                "constraint loss is {l} at iteration {iter}"
            )));
        }
        // One Adam step: the steps' dL/dφ summed per cell (exactly the gradient of
        // the loss over all steps, since φ of a step is φ of its cell).
        let mut g = vec![0.0f32; map.n_cells()];
        for (b, gs) in [(expert_batch, &ge), (nominal_batch, &gn)] {
            for (&c, &x) in b.cell.iter().zip(gs.iter()) {
                g[c] += x;
            }
        }
        net.backward_step_one_hot(&g, opt);
        last_loss = l;
        epochs_run += 1;
        if epochs_run == c.epochs {
            for m in extra {
                metrics.push((format!("{}{suffix}", m.name), m.value));
            }
        }
    }
    Ok((last_loss, epochs_run))
}

/// The evaluation's metrics for each of `types`, with the one model's cell
/// map `phi` and, where the demonstrations are labelled, the oracle's sets.
fn eval_metrics(
    map: &GridMap,
    episodes: &[eval::Episode],
    types: &[usize],
    phi: &[f64],
    recoverable: Option<&[Vec<bool>]>,
    last: bool,
    push: &mut dyn FnMut(String, f64),
) {
    let sums = eval::summarize(episodes, map.n_types());
    for &k in types {
        let s = &sums[k];
        push(format!("eval/violation_rate/type{k}"), s.violation_rate);
        push(format!("eval/feasible_reward/type{k}"), s.feasible_reward);
        push(format!("eval/reach_rate/type{k}"), s.reach_rate);
        push(
            format!("recovery/iou/type{k}"),
            eval::constraint_iou(phi, &map.unsafe_mask(k)),
        );
        if let Some(o) = recoverable {
            for (name, value) in oracle::metrics(phi, &o[k], &map.unsafe_mask(k), k, last) {
                push(name, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experts::{generate, ExactExpert};
    use crate::seed::SeedTree;

    #[test]
    fn the_true_unsafe_mask_as_phi_gives_no_violation_and_the_experts_return() {
        // φ = 1 off type k's unsafe cells and 0 on them: the learners' forward
        // solve (B2CL's solver settings, its soft cost 1 − φ) and the
        // evaluation must behave as the expert of type k does.
        let sp = crate::methods::lookup("b2cl")
            .unwrap()
            .defaults(
                crate::profile::Profile::default(),
                &EnvConfig::Gridworld(GridMap::setting(1).unwrap()),
            )
            .unwrap()
            .solver
            .unwrap();
        for setting in 1..=4 {
            let map = GridMap::setting(setting).unwrap();
            let env = EnvConfig::Gridworld(map.clone());
            let experts = generate(&ExactExpert::for_env(env, 123)).unwrap();
            let tables = grid_tables(&map);
            for k in 0..map.n_types() {
                let phi: Vec<f64> = map
                    .unsafe_mask(k)
                    .iter()
                    .map(|&u| if u { 0.0 } else { 1.0 })
                    .collect();
                let cost: Vec<f64> = tables
                    .mdp
                    .next
                    .iter()
                    .map(|&s2| sp.cost.cost(phi[s2]))
                    .collect();
                // The run's own forward problem: its solver, and its budget rule
                // on the experts of type k (whose learned cost here is 0).
                let mine: Vec<&Trajectory> = experts
                    .trajectories
                    .iter()
                    .zip(&experts.labels)
                    .filter(|(_, &l)| l == k)
                    .map(|(t, _)| t)
                    .collect();
                let budget = if sp.expert_budget {
                    expert_discounted_cost(&map, &phi, &mine, &sp)
                } else {
                    sp.budget
                };
                let problem = forward::Problem {
                    mdp: &tables.mdp,
                    reward: &tables.reward,
                    cost: &cost,
                    budget,
                };
                let sol = forward::solve(sp.solver, &problem, &sp.settings(), &sp.dual(), None);
                let mut who = vec![None; map.n_types()];
                who[k] = Some(0);
                let mut rng = SeedTree::new(1).rng("eval");
                let (episodes, _) = eval::evaluate(
                    &map,
                    std::slice::from_ref(&sol.probs),
                    &who,
                    10,
                    true,
                    &mut rng,
                );
                let s = eval::summarize(&episodes, map.n_types())[k];
                let expert = experts.quality[k].mean_return;
                assert_eq!(
                    (s.violation_rate, s.reach_rate),
                    (0.0, 1.0),
                    "setting {setting} type {k}: {s:?}"
                );
                assert!(
                    (s.feasible_reward - expert).abs() < 1e-9,
                    "setting {setting} type {k}: {} against the expert's {expert}",
                    s.feasible_reward
                );
            }
        }
    }
}
