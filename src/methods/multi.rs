//! The loop shared by the multi-modal methods (MMICRL, MMICRL-LD, InfoGAIL-ICRL)
//! on the Gridworld: Algorithm 2 with one code per agent type.
//!
//! Per outer iteration:
//! 1. sample nominal trajectories from π(·|z), alternating codes (reference §5);
//! 2. train the identifier on them: the CFDE p_ψ(s,a|z) by maximum likelihood
//!    (§4.1), or InfoGAIL's posterior classifier q(z|s,a);
//! 3. identify the expert data: each trajectory to argmax_z Σ_t log p_ψ(s_t,a_t|z)
//!    (full log-density, Jacobians included), or each step to argmax_z q(z|s,a);
//!    in the robustness test, round 1 instead uses the true labels with a
//!    fraction mislabelled at random, and the diagnostic `known_types` uses the
//!    true labels in every round;
//! 4. train φ_z per code with the gradient of objective (7): expert pairs of D_z
//!    against nominal pairs of π(·|z);
//! 5. build the policy's reward per code: r + α₁·L_ce(s,a; V) with probing sets
//!    from Algorithm 1 (MMICRL, objective 10), or r + α₁·log p(z|s,a) (objective
//!    9, per step: MMICRL-LD with the CFDE, InfoGAIL with q);
//! 6. solve each code's constrained problem exactly (soft policy iteration with
//!    dual ascent on ν_z) under its learned cost 1 − φ_z;
//! 7. evaluate each true type with the code matched to it (best one-to-one
//!    matching of the current identification against the hidden labels, which
//!    the method itself never reads except for the robustness test's round 1
//!    and the `known_types` diagnostic).

use super::kit::augment::{contrastive_score, probing_sets, return_std, Augment};
use super::kit::identify::{
    distinct_rows, identification_round, random_balanced, softmax_xent, ExpertSteps, Identifier,
    Rounds,
};
use super::kit::loss::{eq7_loss, Bce, ConstraintLoss, NO_STEPS};
use super::kit::model::Model;
use super::kit::output::{
    json, push_iteration, IdentificationArtifact, ModelArtifact, TrajectoriesArtifact,
};
use super::single::{expert_discounted_cost, phi_map};
use super::{MethodError, RunContext, RunOutput};
use crate::envs::gridworld::{GridMap, ACTIONS, N_ACTIONS};
use crate::envs::EnvConfig;
use crate::eval::{self, oracle};
use crate::experts::{grid_tables, rollout, Trajectory};
use crate::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec};
use crate::rl::forward::{self, ForwardSolution};
use serde::Serialize;

// The spec and the plan name these types by their paths in this module.
pub use super::kit::augment::{ContrastiveForm, ContrastiveScale};
pub use super::kit::identify::{Assignment, IdentifierData, TrajectoryScore};
pub use super::kit::loss::ConstraintLossKind;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Design {
    pub identifier: Identifier,
    pub augment: Augment,
}

/// Width of the state-action feature vector.
pub const FEATURES: usize = 4;

/// State-action features for the density, the classifier and the cosine score:
/// the cell's coordinates centred and scaled to [-1, 1], then the move (dr, dc).
/// Centring makes cosine similarity measure direction from the grid's centre,
/// so points on the same side of the map score high (raw, all-positive
/// coordinates would have cosine ≈ 1 everywhere).
pub fn features(map: &GridMap, cell: (usize, usize), action: usize) -> [f32; FEATURES] {
    let half = |n: usize| ((n.max(2) - 1) as f32) / 2.0;
    let (hr, hc) = (half(map.rows), half(map.cols));
    let (dr, dc) = ACTIONS[action];
    [
        (cell.0 as f32 - hr) / hr,
        (cell.1 as f32 - hc) / hc,
        dr as f32,
        dc as f32,
    ]
}

/// Features of every step of a set of trajectories, flattened row-major.
fn step_features(map: &GridMap, trajs: &[&Trajectory]) -> Vec<f32> {
    let mut x = Vec::new();
    for t in trajs {
        for (i, &a) in t.actions.iter().enumerate() {
            x.extend_from_slice(&features(map, t.cells[i], a));
        }
    }
    x
}

/// Features of every (state, action) pair of the MDP, in table order.
fn table_features(map: &GridMap) -> Vec<f32> {
    let mut x = Vec::with_capacity(map.n_cells() * N_ACTIONS * FEATURES);
    for s in 0..map.n_cells() {
        for a in 0..N_ACTIONS {
            x.extend_from_slice(&features(map, map.cell(s), a));
        }
    }
    x
}

/// The stored map of a multi-modal run: one learned cost grid per true type,
/// taken from the code matched to that type.
#[derive(Debug, Serialize)]
struct MultiMapArtifact<'a> {
    rows: usize,
    cols: usize,
    cost: Vec<Vec<f64>>,
    nu: Vec<f64>,
    /// Code acting for each true type.
    agent_for_type: Vec<Option<usize>>,
    map: &'a GridMap,
    /// Per true type, the oracle's set (evaluation only).
    oracle: &'a [Vec<bool>],
}

pub fn run_multi(ctx: &RunContext, design: Design) -> Result<RunOutput, MethodError> {
    if ctx.env.is_continuous() {
        return super::continuous::run_multi_modal(ctx, design);
    }
    let EnvConfig::Gridworld(map) = ctx.env else {
        return Err(MethodError::UnsupportedEnv {
            method: ctx.method.name.clone(),
            env: ctx.env.label().to_string(),
        });
    };
    let p = &ctx.method.params;
    let sp = p.solver().map_err(|e| MethodError::Other(e.to_string()))?;
    let mp = p
        .multi
        .as_ref()
        .ok_or_else(|| MethodError::Other("multi-modal parameters missing".into()))?;
    let n_types = map.n_types();
    let n_codes = n_types;
    if p.sample_rollouts < n_codes {
        return Err(MethodError::Other(format!(
            "`sample_rollouts` ({}) must be at least the number of agent types ({n_codes})",
            p.sample_rollouts
        )));
    }
    let tables = grid_tables(map);
    // Gridworld experts are always generated, so always labelled.
    let labels = ctx
        .experts
        .labels_for_evaluation()
        .ok_or_else(|| MethodError::Other("Gridworld experts without labels".into()))?
        .to_vec();
    // What each type's demonstrations determine (evaluation only).
    let recoverable = oracle::per_type(
        map,
        &ctx.experts.trajectories,
        &labels,
        &oracle::for_solver(sp.gamma, sp.temperature),
    );
    let experts: Vec<&Trajectory> = ctx.experts.trajectories.iter().collect();
    // What the identifier sees of each pair (`identifier_encoding`).
    let enc = mp.identifier_encoding;
    let id_dim = enc.dim(map);
    let expert_id = enc.steps(map, &experts);
    let expert_steps: usize = experts.iter().map(|t| t.len()).sum();
    // Step → its trajectory, and its next cell (φ's input).
    let mut expert_traj = Vec::with_capacity(expert_steps);
    let mut expert_next = Vec::with_capacity(expert_steps);
    for (i, t) in experts.iter().enumerate() {
        for &c in &t.cells[1..] {
            expert_traj.push(i);
            expert_next.push(map.index(c));
        }
    }
    let step_labels: Vec<usize> = expert_traj.iter().map(|&i| labels[i]).collect();
    // (cell, action) of every expert step, for the identifier's distinct rows.
    let expert_key: Vec<(usize, usize)> = experts
        .iter()
        .flat_map(|t| {
            t.actions
                .iter()
                .enumerate()
                .map(|(s, &a)| (map.index(t.cells[s]), a))
        })
        .collect();
    // The previous identification, per trajectory (`identifier_data: with_experts`).
    let mut rounds = Rounds {
        prev_codes: random_balanced(experts.len(), n_codes, &mut ctx.seeds.rng("initial")),
        history: Vec::new(),
    };
    let table_x = table_features(map);
    let table_id = enc.table(map);
    let n_table = map.n_cells() * N_ACTIONS;

    // Models: one φ per code (separate networks, as the reference), one identifier.
    let phi_spec = MlpSpec {
        input: map.n_cells(),
        hidden: p.constraint.hidden.clone(),
        output: 1,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Sigmoid,
    };
    let mut phis: Vec<Mlp> = (0..n_codes)
        .map(|z| Mlp::new(&phi_spec, ctx.seeds.seed(&format!("phi/init/{z}"))))
        .collect();
    let mut phi_opts: Vec<Adam> = (0..n_codes)
        .map(|_| {
            Adam::new(AdamConfig {
                lr: p.constraint.lr,
                ..Default::default()
            })
        })
        .collect();
    let mut model: Model<Mlp> = Model::build(
        design.identifier,
        mp,
        id_dim,
        n_codes,
        &ctx.seeds,
        |lr| {
            Adam::new(AdamConfig {
                lr,
                ..Default::default()
            })
        },
        Mlp::try_new,
    )?;

    let (settings, dual) = (sp.settings(), sp.dual());
    let solve = |phi: &[f64], reward: &[f64], budget: f64, warm: Option<(Vec<f64>, f64)>| {
        let cost: Vec<f64> = tables
            .mdp
            .next
            .iter()
            .map(|&s2| sp.cost.cost(phi[s2]))
            .collect();
        let problem = forward::Problem {
            mdp: &tables.mdp,
            reward,
            cost: &cost,
            budget,
        };
        forward::solve(sp.solver, &problem, &settings, &dual, warm)
    };
    // Initial policies: the true reward under each code's untrained φ.
    let mut sols: Vec<ForwardSolution> = phis
        .iter()
        .map(|phi| solve(&phi_map(phi, map), &tables.reward, sp.budget, None))
        .collect();

    let mut sample_rng = ctx.seeds.rng("nominal");
    let mut noise_rng = ctx.seeds.rng("dequantise");
    let mut label_rng = ctx.seeds.rng("mislabel");
    let mut eval_rng = ctx.seeds.rng("eval");
    let mut out = RunOutput::default();
    let mut replay: Vec<Vec<(Vec<usize>, usize)>> = vec![Vec::new(); n_codes];
    let mut last_trajs: Vec<Trajectory> = Vec::new();
    let mut agent_for_type: Vec<usize> = (0..n_types).collect();
    let w = mp.weight;
    for it in 0..p.iterations {
        ctx.check_cancel()?;
        let iter = it + 1;
        let mut metrics: Vec<(String, f64)> = Vec::new();

        // 1. Nominal trajectories, codes alternating (i mod L).
        let nominal: Vec<(usize, Trajectory)> = (0..p.sample_rollouts)
            .map(|i| {
                let z = i % n_codes;
                (z, rollout(map, &sols[z].probs, &mut sample_rng))
            })
            .collect();
        let nom_refs: Vec<&Trajectory> = nominal.iter().map(|(_, t)| t).collect();
        let nom_x = step_features(map, &nom_refs);
        let nom_id = enc.steps(map, &nom_refs);
        let mut nom_code = Vec::new();
        let mut nom_traj = Vec::new();
        let mut nom_next = Vec::new();
        let mut nom_key = Vec::new();
        for (i, (z, t)) in nominal.iter().enumerate() {
            for (s, &c) in t.cells[1..].iter().enumerate() {
                nom_code.push(*z);
                nom_traj.push(i);
                nom_next.push(map.index(c));
                nom_key.push((map.index(t.cells[s]), t.actions[s]));
            }
        }
        let n_nom = nom_code.len();
        let distinct = match mp.identifier_data {
            IdentifierData::Nominal => distinct_rows(&nom_key, &nom_id, id_dim, &nom_code),
            IdentifierData::WithExperts => {
                let keys: Vec<(usize, usize)> =
                    nom_key.iter().chain(&expert_key).copied().collect();
                let x: Vec<f32> = nom_id.iter().chain(&expert_id).copied().collect();
                let codes: Vec<usize> = nom_code
                    .iter()
                    .copied()
                    .chain(expert_traj.iter().map(|&i| rounds.prev_codes[i]))
                    .collect();
                distinct_rows(&keys, &x, id_dim, &codes)
            }
        };
        let n_distinct = distinct.codes.len();
        metrics.push(("train/nominal_steps".into(), n_nom as f64));

        // 2. Identifier training on the generated pairs and their codes.
        match &mut model {
            Model::Density(m, opt, epochs) => {
                let mut nll = f32::NAN;
                let w32: Vec<f32> = distinct.weights.iter().map(|&w| w as f32).collect();
                for _ in 0..*epochs {
                    // Fresh noise per distinct row and epoch: in expectation the
                    // same dequantised likelihood as noising every step.
                    let mut x = distinct.x.clone();
                    enc.dequantise(map, &mut x, &mut noise_rng);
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
                    let (l, g) = softmax_xent(&logits, &distinct.codes, &distinct.weights, n_codes);
                    m.backward_step(&distinct.x, n_distinct, &g, opt);
                    loss = l;
                }
                metrics.push(("classifier/xent".into(), loss));
            }
        }

        // 3. Identification of the expert data (per step; a trajectory-level
        // identifier gives all steps of a trajectory the same code).
        let expert_scores = model.scores(&expert_id, expert_steps);
        let ex = ExpertSteps {
            traj_of_step: &expert_traj,
            n_traj: experts.len(),
            labels: Some(&labels),
            step_labels: Some(&step_labels),
        };
        let round = identification_round(
            mp,
            design.identifier,
            it,
            &expert_scores,
            &ex,
            n_codes,
            n_types,
            &mut rounds,
            &mut label_rng,
            &mut metrics,
        );
        let (step_codes, tcodes) = (round.step_codes, round.tcodes);
        if let Some(perm) = round.agent_for_type {
            agent_for_type = perm;
        }

        // 4. φ_z per code: expert steps identified as z against nominal steps of z.
        let lr = p.constraint.lr * p.constraint.lr_decay.powi(it as i32);
        for z in 0..n_codes {
            let e_cells: Vec<usize> = (0..expert_steps)
                .filter(|&t| step_codes[t] == z)
                .map(|t| expert_next[t])
                .collect();
            let mut e_trajs: Vec<usize> = (0..expert_steps)
                .filter(|&t| step_codes[t] == z)
                .map(|t| expert_traj[t])
                .collect();
            e_trajs.dedup();
            let now: Vec<usize> = (0..n_nom)
                .filter(|&t| nom_code[t] == z)
                .map(|t| nom_next[t])
                .collect();
            let now_traj = nominal.iter().filter(|(c, _)| *c == z).count();
            // Nominal replay: the last `nominal_replay` iterations' nominal steps
            // of code z stay in its loss (0 = only the current policy's, eq. 7).
            replay[z].push((now, now_traj));
            let keep = mp.nominal_replay + 1;
            if replay[z].len() > keep {
                replay[z].remove(0);
            }
            let n_cells_z: Vec<usize> = replay[z].iter().flat_map(|(c, _)| c.clone()).collect();
            let n_traj_z: usize = replay[z].iter().map(|(_, n)| n).sum();
            metrics.push((format!("ident/assigned/code{z}"), e_trajs.len() as f64));
            if e_cells.is_empty() {
                // Nothing identified as z: its constraint has no evidence this round.
                continue;
            }
            phi_opts[z].set_lr(lr);
            let mut last = f64::NAN;
            for _ in 0..p.constraint.epochs {
                let phi_c = phis[z].forward_one_hot();
                let pe: Vec<f32> = e_cells.iter().map(|&c| phi_c[c]).collect();
                let pn: Vec<f32> = n_cells_z.iter().map(|&c| phi_c[c]).collect();
                let (l, ge, gn) = match mp.constraint_loss {
                    ConstraintLossKind::Me => {
                        eq7_loss(&pe, e_trajs.len(), &pn, n_traj_z, p.constraint.reg)
                    }
                    ConstraintLossKind::Bce => {
                        match Bce.grad(&(), &pe, &NO_STEPS, &pn, &NO_STEPS, p.constraint.reg) {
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
                for (&c, &x) in e_cells.iter().zip(&ge).chain(n_cells_z.iter().zip(&gn)) {
                    g[c] += x;
                }
                phis[z].backward_step_one_hot(&g, &mut phi_opts[z]);
                last = l;
            }
            metrics.push((format!("train/loss/code{z}"), last));
        }

        // 5. Each code's reward: r + α₁·augmentation.
        let aug: Vec<Vec<f64>> = match design.augment {
            Augment::Contrastive => {
                let nom_scores = model.scores(&nom_id, n_nom);
                let steps: Vec<[f32; FEATURES]> = nom_x
                    .chunks(FEATURES)
                    .map(|c| [c[0], c[1], c[2], c[3]])
                    .collect();
                let cap = mp.n_probings.unwrap_or(usize::MAX);
                // Only code z's generated trajectories (D̂_z) are searched.
                let probing: Vec<Vec<[f32; FEATURES]>> = probing_sets(
                    &nom_code,
                    &nom_traj,
                    &nom_scores,
                    p.sample_rollouts,
                    n_codes,
                    cap,
                    |t| steps[t],
                );
                for (z, v) in probing.iter().enumerate() {
                    metrics.push((format!("ident/probing/code{z}"), v.len() as f64));
                }
                let mut per_step = match mp.contrastive_form {
                    ContrastiveForm::Information => 1.0 - sp.gamma,
                    _ => 1.0,
                };
                if mp.contrastive_scale == ContrastiveScale::ReturnStd {
                    let sd = return_std(&nom_refs, sp.gamma);
                    metrics.push(("ident/return_std".into(), sd));
                    per_step *= sd;
                }
                (0..n_codes)
                    .map(|z| {
                        table_x
                            .chunks(FEATURES)
                            .map(|x| {
                                per_step * contrastive_score(x, &probing, z, mp.contrastive_form)
                            })
                            .collect()
                    })
                    .collect()
            }
            Augment::LogPosterior => {
                let post = model.log_posterior(&table_id, n_table);
                (0..n_codes)
                    .map(|z| (0..n_table).map(|i| post[i * n_codes + z]).collect())
                    .collect()
            }
        };

        // 6. Forward solve per code (ν_z and π_z carried across iterations).
        for z in 0..n_codes {
            let reward: Vec<f64> = tables
                .reward
                .iter()
                .zip(&aug[z])
                .map(|(r, a)| r + w * a)
                .collect();
            if reward.iter().any(|r| !r.is_finite()) {
                return Err(MethodError::Numerical(format!(
                    "augmented reward of code {z} is not finite at iteration {iter}"
                )));
            }
            let ph = phi_map(&phis[z], map);
            let budget = if sp.expert_budget {
                // The experts are feasible by assumption: code z may incur as
                // much discounted learned cost as its identified experts do.
                let mine: Vec<&Trajectory> = experts
                    .iter()
                    .zip(&tcodes)
                    .filter(|(_, &c)| c == z)
                    .map(|(t, _)| *t)
                    .collect();
                expert_discounted_cost(map, &ph, &mine, sp)
            } else {
                sp.budget
            };
            metrics.push((format!("solver/budget/code{z}"), budget));
            let warm = Some((sols[z].probs.clone(), sols[z].nu));
            sols[z] = solve(&ph, &reward, budget, warm);
            metrics.extend(sols[z].metrics(&format!("/code{z}")));
        }

        // 7. Evaluation: each true type with its matched code.
        let policies: Vec<Vec<f64>> = sols.iter().map(|s| s.probs.clone()).collect();
        let aft: Vec<Option<usize>> = agent_for_type.iter().map(|&c| Some(c)).collect();
        let (episodes, trajs) = eval::evaluate(
            map,
            &policies,
            &aft,
            ctx.eval_episodes,
            ctx.eval_deterministic,
            &mut eval_rng,
        );
        let sums = eval::summarize(&episodes, n_types);
        for (k, s) in sums.iter().enumerate() {
            metrics.push((format!("eval/violation_rate/type{k}"), s.violation_rate));
            metrics.push((format!("eval/feasible_reward/type{k}"), s.feasible_reward));
            metrics.push((format!("eval/reach_rate/type{k}"), s.reach_rate));
            let ph = phi_map(&phis[agent_for_type[k]], map);
            metrics.push((
                format!("recovery/iou/type{k}"),
                eval::constraint_iou(&ph, &map.unsafe_mask(k)),
            ));
            let last = iter == p.iterations;
            metrics.extend(oracle::metrics(
                &ph,
                &recoverable[k],
                &map.unsafe_mask(k),
                k,
                last,
            ));
        }
        push_iteration(&mut out, iter, metrics);
        if iter == p.iterations {
            out.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            last_trajs = trajs;
        }
        (ctx.progress)(iter, p.iterations);
    }

    // Artifacts, ordered by true type (code agent_for_type[k] for type k).
    let cost: Vec<Vec<f64>> = agent_for_type
        .iter()
        .map(|&c| phi_map(&phis[c], map).iter().map(|f| 1.0 - f).collect())
        .collect();
    out.artifacts.push(json(
        "constraint_map",
        "constraint_map",
        &MultiMapArtifact {
            rows: map.rows,
            cols: map.cols,
            cost,
            nu: agent_for_type.iter().map(|&c| sols[c].nu).collect(),
            agent_for_type: agent_for_type.iter().map(|&c| Some(c)).collect(),
            map,
            oracle: &recoverable,
        },
    )?);
    // evaluate() emits `eval_episodes` trajectories per type, in type order.
    let per_type: Vec<Vec<Vec<(usize, usize)>>> = last_trajs
        .chunks(ctx.eval_episodes.max(1))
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
            codes: rounds.history,
            labels: Some(labels),
        },
    )?);
    for (z, phi) in phis.iter().enumerate() {
        out.artifacts.push(json(
            &format!("phi/code{z}"),
            "model_weights",
            &ModelArtifact {
                spec: phi_spec.clone(),
                params: phi.params(),
            },
        )?);
    }
    Ok(out)
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_are_centred_and_scaled() {
        let map = GridMap::setting(1).unwrap();
        assert_eq!(features(&map, (0, 0), 0), [-1.0, -1.0, 0.0, 1.0]);
        assert_eq!(features(&map, (6, 6), 2), [1.0, 1.0, 1.0, 0.0]);
        assert_eq!(features(&map, (3, 3), 4)[..2], [0.0, 0.0]);
    }
}
