//! The loop shared by the single-constraint baselines (B2CL, MEICRL) on the
//! Gridworld: one constraint model φ for the whole unlabeled mixture, in
//! alternation with the exact forward solver.
//!
//! Per outer iteration (Algorithm 2 without identification): sample nominal
//! trajectories from the current policy, update φ with the method's loss, solve
//! the forward problem under the learned cost c = 1 − φ, evaluate.

use super::kit::grid::{expert_discounted_cost, gather, phi_map, step_batch};
use super::kit::loss::{mean, ConstraintLoss, StepBatch};
use super::kit::output::{json, ModelArtifact, TrajectoriesArtifact};
use super::params::{ConstraintParams, SolverParams};
use super::{Method, MethodError, Metric, RunContext, RunOutput};
use crate::envs::gridworld::GridMap;
use crate::envs::EnvConfig;
use crate::eval;
use crate::eval::oracle;
use crate::experts::{grid_tables, rollout, GridTables, Trajectory};
use crate::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec};
use crate::rl::forward;
use crate::rl::ppo::RngState;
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
    let progress = |iter: u32, of: u32| (ctx.progress)(iter, of);
    let checkpoint = |st: &FitState| {
        let bytes = serde_json::to_vec(st).map_err(|e| bad_checkpoint(&e))?;
        (ctx.checkpoint)(st.iteration, bytes, latest(&st.metrics, st.iteration));
        Ok(())
    };
    let resume = ctx
        .resume
        .map(|b| serde_json::from_slice::<FitState>(b).map_err(|e| bad_checkpoint(&e)))
        .transpose()?;
    let hooks = FitHooks {
        progress: &progress,
        resume,
        checkpoint: &checkpoint,
    };
    let fit = fit(ctx, map, loss, &experts, &ctx.seeds, None, hooks)?;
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

/// What one fit carries from one outer iteration to the next, as one
/// serialisable value: φ's weights and optimiser, the policy (action
/// probabilities per state) and ν, the generators' exact positions and
/// every metric so far. Restoring it and running the remaining iterations
/// gives the same numbers as never stopping (test
/// `interrupted_gridworld_runs_resume_to_identical_results`).
#[derive(Clone, Serialize, Deserialize)]
pub struct FitState {
    /// Outer iterations completed.
    pub iteration: u32,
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
    /// Every metric so far.
    pub metrics: Vec<Metric>,
}

/// Where a fit goes: its progress (iteration, iterations), the state to
/// resume from, and the sink of its state after each iteration but its last.
pub struct FitHooks<'a> {
    /// Called with (iterations done, iterations) after each iteration.
    pub progress: &'a dyn Fn(u32, u32),
    /// The state to resume from, if any.
    pub resume: Option<FitState>,
    /// Takes the state after each iteration but the last; an error stops the fit.
    pub checkpoint: &'a dyn Fn(&FitState) -> Result<(), MethodError>,
}

/// The error of a checkpoint that cannot be read or does not fit the run.
pub(crate) fn bad_checkpoint(e: &dyn std::fmt::Display) -> MethodError {
    MethodError::Other(format!("checkpoint: {e}"))
}

/// One iteration's metrics as the checkpoint sink takes them.
pub(crate) fn latest(metrics: &[Metric], iter: u32) -> Vec<(String, f64)> {
    metrics
        .iter()
        .filter(|m| m.iteration == iter)
        .map(|m| (m.name.clone(), m.value))
        .collect()
}

/// One φ learned from `experts` in alternation with the exact forward solver,
/// evaluated for every true type, or with `only = Some(k)` for type k alone
/// (whose training-side metrics, `train/*` and `solver/*`, then end in
/// `/type{k}`).
pub fn fit<L: ConstraintLoss>(
    ctx: &RunContext,
    map: &GridMap,
    loss: &L,
    expert_refs: &[&Trajectory],
    seeds: &crate::seed::SeedTree,
    only: Option<usize>,
    hooks: FitHooks,
) -> Result<Fitted, MethodError> {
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
    let mut net = Mlp::new(&spec, seeds.seed("phi/init"));
    let mut opt = Adam::new(AdamConfig {
        lr: p.constraint.lr,
        ..Default::default()
    });
    let expert_batch = step_batch(map, expert_refs);
    let mut out = RunOutput::default();
    let suffix = only.map_or(String::new(), |k| format!("/type{k}"));
    let types: Vec<usize> = match only {
        Some(k) => vec![k],
        None => (0..n_types).collect(),
    };

    // The forward solution for φ's current cost; ν and the policy persist across iterations.
    let solve = |net: &Mlp, warm| solve_under(net, map, &tables, sp, expert_refs, warm);
    let (first, mut phi, _) = solve(&net, None);
    let (mut probs, mut nu) = (first.probs, first.nu);
    // What each type's demonstrations determine (the hidden labels, for evaluation only).
    let recoverable = ctx.experts.labels_for_evaluation().map(|l| {
        let o = oracle::for_solver(sp.gamma, sp.temperature);
        oracle::per_type(map, &ctx.experts.trajectories, l, &o)
    });
    let mut eval_rng = seeds.rng("eval");
    let mut sample_rng = seeds.rng("nominal");
    let mut start = 0;
    if let Some(st) = hooks.resume {
        if st.iteration >= p.iterations || st.probs.len() != probs.len() {
            return Err(bad_checkpoint(
                &"it does not match this run's configuration",
            ));
        }
        net.set_params(&st.phi).map_err(|e| bad_checkpoint(&e))?;
        opt = st.opt;
        (probs, nu) = (st.probs, st.nu);
        sample_rng = st.sample_rng.restore();
        eval_rng = st.eval_rng.restore();
        out.metrics = st.metrics;
        start = st.iteration;
    }
    let who: Vec<Option<usize>> = (0..n_types)
        .map(|k| types.contains(&k).then_some(0))
        .collect();
    let mut last_trajs = Vec::new();
    for it in start..p.iterations {
        ctx.check_cancel()?;
        let iter = it + 1;
        // 1. Nominal trajectories from the current (stochastic) policy.
        let nominal: Vec<Trajectory> = (0..p.sample_rollouts)
            .map(|_| rollout(map, &probs, &mut sample_rng))
            .collect();
        let nominal_refs: Vec<&Trajectory> = nominal.iter().collect();
        let nominal_batch = step_batch(map, &nominal_refs);
        // 2. Constraint update.
        opt.set_lr(p.constraint.lr * p.constraint.lr_decay.powi(it as i32));
        let (last_loss, epochs_run) = update_phi(
            &mut net,
            &mut opt,
            loss,
            &p.constraint,
            map,
            &expert_batch,
            &nominal_batch,
            iter,
            &suffix,
            &mut out.metrics,
        )?;
        // 3. Forward solve under the new learned cost.
        let (sol, ph, budget) = solve(&net, Some((probs.clone(), nu)));
        phi = ph;
        // 4. Evaluate for every true type with the one model.
        let (episodes, trajs) = eval::evaluate(
            map,
            std::slice::from_ref(&sol.probs),
            &who,
            ctx.eval_episodes,
            ctx.eval_deterministic,
            &mut eval_rng,
        );
        let mut push = |name: String, value: f64| {
            out.metrics.push(Metric {
                iteration: iter,
                name,
                value,
            })
        };
        let last = iter == p.iterations;
        let oracle = recoverable.as_deref();
        eval_metrics(map, &episodes, &types, &phi, oracle, last, &mut push);
        push(format!("train/loss{suffix}"), last_loss);
        push(format!("train/epochs{suffix}"), epochs_run as f64);
        let batches = [&expert_batch, &nominal_batch];
        train_metrics(&net, batches, &suffix, budget, &sol, &mut push);
        (probs, nu) = (sol.probs, sol.nu);
        if iter == p.iterations {
            out.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            last_trajs = trajs;
        } else {
            (hooks.checkpoint)(&FitState {
                iteration: iter,
                phi: net.params(),
                opt: opt.clone(),
                probs: probs.clone(),
                nu,
                sample_rng: RngState::of(&sample_rng),
                eval_rng: RngState::of(&eval_rng),
                metrics: out.metrics.clone(),
            })?;
        }
        (hooks.progress)(iter, p.iterations);
    }
    let trajectories = last_trajs
        .iter()
        .take(ctx.eval_episodes)
        .map(|t| t.cells.clone())
        .collect();
    Ok(Fitted {
        metrics: out.metrics,
        evaluations: out.evaluations,
        cost: phi.iter().map(|f| 1.0 - f).collect(),
        nu,
        trajectories,
        spec,
        params: net.params(),
        oracle: recoverable,
    })
}

/// φ's mean on the expert and the nominal steps, the budget and the solver's
/// certificate, as one iteration's metrics.
fn train_metrics(
    net: &Mlp,
    [expert, nominal]: [&StepBatch; 2],
    suffix: &str,
    budget: f64,
    sol: &forward::ForwardSolution,
    push: &mut impl FnMut(String, f64),
) {
    let phi = net.forward_one_hot();
    push(
        format!("train/phi_expert{suffix}"),
        mean(&gather(&phi, expert)),
    );
    push(
        format!("train/phi_nominal{suffix}"),
        mean(&gather(&phi, nominal)),
    );
    push(format!("solver/budget{suffix}"), budget);
    for (name, value) in sol.metrics(suffix) {
        push(name, value);
    }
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
    metrics: &mut Vec<Metric>,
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
                metrics.push(Metric {
                    iteration: iter,
                    name: format!("{}{suffix}", m.name),
                    value: m.value,
                });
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
                crate::spec::Profile::default(),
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
