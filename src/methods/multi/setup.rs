//! What a multi-modal Gridworld run fixes before its first iteration: the
//! parameters, the MDP's tables, the experts as the identifier and φ see
//! them, the hidden labels and the oracle's sets, and the exact forward
//! solve of one code.

use super::Design;
use crate::envs::gridworld::mdp::{grid_tables, GridTables, Trajectory};
use crate::envs::gridworld::{GridMap, N_ACTIONS};
use crate::eval::oracle;
use crate::methods::grid_encoding::IdentifierEncoding;
use crate::methods::kit::grid::table_features;
use crate::methods::params::{MethodParams, MultiParams, SolverParams};
use crate::methods::{MethodError, RunContext};
use crate::nn::{Activation, MlpSpec};
use crate::rl::forward::{self, ForwardSolution};

/// The run's fixed inputs, shared by every phase.
pub struct Setup<'a> {
    pub ctx: &'a RunContext<'a>,
    pub map: &'a GridMap,
    pub design: Design,
    pub p: &'a MethodParams,
    pub sp: &'a SolverParams,
    pub mp: &'a MultiParams,
    pub n_types: usize,
    pub n_codes: usize,
    pub tables: GridTables,
    /// The hidden labels per trajectory and per step (Gridworld experts are
    /// always generated, so always labelled).
    pub labels: Vec<usize>,
    pub step_labels: Vec<usize>,
    /// What each type's demonstrations determine (evaluation only).
    pub recoverable: Vec<Vec<bool>>,
    pub experts: Vec<&'a Trajectory>,
    /// What the identifier sees of each pair (`identifier_encoding`).
    pub enc: IdentifierEncoding,
    pub id_dim: usize,
    pub expert_id: Vec<f32>,
    pub expert_steps: usize,
    /// Step → its trajectory, and its next cell (φ's input).
    pub expert_traj: Vec<usize>,
    pub expert_next: Vec<usize>,
    /// (cell, action) of every expert step, for the identifier's distinct rows.
    pub expert_key: Vec<(usize, usize)>,
    /// Every (state, action) pair of the MDP: its features and its encoding.
    pub table_x: Vec<f32>,
    pub table_id: Vec<f32>,
    pub n_table: usize,
    pub phi_spec: MlpSpec,
}

impl<'a> Setup<'a> {
    pub fn new(
        ctx: &'a RunContext<'a>,
        map: &'a GridMap,
        design: Design,
    ) -> Result<Setup<'a>, MethodError> {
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
        let labels = ctx
            .experts
            .labels_for_evaluation()
            .ok_or_else(|| MethodError::Other("Gridworld experts without labels".into()))?
            .to_vec();
        let recoverable = oracle::per_type(
            map,
            &ctx.experts.trajectories,
            &labels,
            &oracle::for_solver(sp.gamma, sp.temperature),
        );
        let experts: Vec<&Trajectory> = ctx.experts.trajectories.iter().collect();
        let enc = mp.identifier_encoding;
        let id_dim = enc.dim(map);
        let expert_id = enc.steps(map, &experts);
        let expert_steps: usize = experts.iter().map(|t| t.len()).sum();
        let mut expert_traj = Vec::with_capacity(expert_steps);
        let mut expert_next = Vec::with_capacity(expert_steps);
        for (i, t) in experts.iter().enumerate() {
            for &c in &t.cells[1..] {
                expert_traj.push(i);
                expert_next.push(map.index(c));
            }
        }
        let step_labels: Vec<usize> = expert_traj.iter().map(|&i| labels[i]).collect();
        let expert_key: Vec<(usize, usize)> = experts
            .iter()
            .flat_map(|t| {
                t.actions
                    .iter()
                    .enumerate()
                    .map(|(s, &a)| (map.index(t.cells[s]), a))
            })
            .collect();
        // One φ per code (separate networks, as the reference).
        let phi_spec = MlpSpec {
            input: map.n_cells(),
            hidden: p.constraint.hidden.clone(),
            output: 1,
            hidden_activation: Activation::Relu,
            output_activation: Activation::Sigmoid,
        };
        Ok(Setup {
            ctx,
            map,
            design,
            p,
            sp,
            mp,
            n_types,
            n_codes,
            tables,
            labels,
            step_labels,
            recoverable,
            experts,
            enc,
            id_dim,
            expert_id,
            expert_steps,
            expert_traj,
            expert_next,
            expert_key,
            table_x: table_features(map),
            table_id: enc.table(map),
            n_table: map.n_cells() * N_ACTIONS,
            phi_spec,
        })
    }

    /// The exact forward solution of one code: `reward` under the learned
    /// cost of φ's cell map `phi`, within `budget`, warm-started from `warm`.
    pub fn solve(
        &self,
        phi: &[f64],
        reward: &[f64],
        budget: f64,
        warm: Option<(Vec<f64>, f64)>,
    ) -> ForwardSolution {
        let sp = self.sp;
        let cost: Vec<f64> = self
            .tables
            .mdp
            .next
            .iter()
            .map(|&s2| sp.cost.cost(phi[s2]))
            .collect();
        let problem = forward::Problem {
            mdp: &self.tables.mdp,
            reward,
            cost: &cost,
            budget,
        };
        forward::solve(sp.solver, &problem, &sp.settings(), &sp.dual(), warm)
    }
}
