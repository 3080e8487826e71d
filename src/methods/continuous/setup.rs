//! What a continuous run fixes before its first iteration: the parameters,
//! the environments' dims, the experts as standardised rows, the views φ and
//! the identifier take of them, and the hidden labels.

use super::{between_trajectory_dims, between_trajectory_share};
use super::{ConstraintAxis, ContinuousDesign, Standardiser};
use crate::envs::{ActionSpace, Environment};
use crate::experts::demos::DemoTrajectory;
use crate::methods::kit::identify::Identifier;
use crate::methods::params::{
    ContinuousParams, IdentifierInputs, MethodParams, MultiParams, PhiInputs, PhiScale,
};
use crate::methods::{MethodError, RunContext};
use crate::nn::{Activation, MlpSpec};

pub fn other(e: &dyn std::fmt::Display) -> MethodError {
    MethodError::Other(e.to_string())
}

/// The forward agents' environments and the one episodes are recorded in.
/// They hold no state across phases: every forward phase and every episode
/// starts with a reset.
pub struct Envs {
    pub train: Vec<Box<dyn Environment>>,
    pub eval: Box<dyn Environment>,
}

/// The run's fixed inputs, shared by every phase.
pub struct Setup<'a> {
    pub ctx: &'a RunContext<'a>,
    pub design: ContinuousDesign,
    pub p: &'a MethodParams,
    pub cp: &'a ContinuousParams,
    /// The multi-modal parameters of an identifying design.
    pub multi: Option<&'a MultiParams>,
    pub axis: ConstraintAxis,
    pub n_types: usize,
    pub n_codes: usize,
    pub obs_dim: usize,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
    /// The width of one (observation, action) row.
    pub d: usize,
    /// The hidden labels per trajectory and per step; `None` for imported
    /// demonstrations without `agent_type`: then no identification accuracy,
    /// and evaluation matches codes to types by the true constraints instead.
    pub labels: Option<Vec<usize>>,
    pub step_labels: Option<Vec<usize>>,
    pub n_demos: usize,
    /// The experts' raw rows and the trajectory of each.
    pub expert_raw: Vec<f32>,
    pub expert_traj: Vec<usize>,
    /// The experts' standardised rows as φ and the identifier see them.
    pub phi_expert_x: Vec<f32>,
    pub ident_expert_x: Vec<f32>,
    pub norm: Standardiser,
    pub phi_norm: Standardiser,
    pub ident_norm: Standardiser,
    pub phi_spec: MlpSpec,
}

impl<'a> Setup<'a> {
    /// The set-up of a run of `design`, with the forward agents'
    /// environments and the evaluation's.
    pub fn new(
        ctx: &'a RunContext<'a>,
        design: ContinuousDesign,
        axis: ConstraintAxis,
    ) -> Result<(Setup<'a>, Envs), MethodError> {
        let p = &ctx.method.params;
        let cp = p
            .continuous
            .as_ref()
            .ok_or_else(|| MethodError::Other("continuous parameters missing".into()))?;
        let multi = match design.identifier.map(|_| p.multi.as_ref()) {
            None => None,
            Some(Some(m)) => Some(m),
            // A multi-modal design without multi-modal parameters is a config error.
            Some(None) => return Err(MethodError::Other("multi-modal parameters missing".into())),
        };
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
        let envs = Envs {
            train: (0..cp.n_envs)
                .map(|_| make_env())
                .collect::<Result<_, _>>()?,
            eval: make_env()?,
        };
        let obs_dim = envs.eval.obs_dim();
        let ActionSpace::Box { low, high } = envs.eval.action_space() else {
            return Err(MethodError::Other(
                "a continuous action space is required".into(),
            ));
        };
        let d = obs_dim + low.len();
        let demos: &[DemoTrajectory] = &ctx.experts.demos;
        if demos.is_empty() {
            return Err(MethodError::Other(
                "no continuous demonstrations in the expert mixture".into(),
            ));
        }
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
        let (expert_raw, expert_traj) = expert_rows(demos, obs_dim, low.len())?;
        let norm = Standardiser::fit(&expert_raw, d);
        let mut expert_x = expert_raw.clone();
        norm.apply(&mut expert_x);
        // φ's view of the same rows: every dim, the observation only, or dim 0.
        let phi_norm = phi_view(&norm, cp.phi_inputs, cp.phi_scale, obs_dim);
        let phi_expert_x = phi_norm.view(&expert_x).into_owned();
        let ident_norm = identifier_view(
            ctx,
            cp,
            &axis,
            &norm,
            &expert_x,
            &expert_traj,
            demos.len(),
            obs_dim,
        )?;
        let ident_expert_x = ident_norm.view(&expert_x).into_owned();
        let step_labels: Option<Vec<usize>> = labels
            .as_ref()
            .map(|l| expert_traj.iter().map(|&i| l[i]).collect());
        // φ per code: [obs, action] → (0, 1); PyTorch-style uniform init as the reference.
        let phi_spec = MlpSpec {
            input: d,
            hidden: p.constraint.hidden.clone(),
            output: 1,
            hidden_activation: Activation::Relu,
            output_activation: Activation::Sigmoid,
        };
        let setup = Setup {
            ctx,
            design,
            p,
            cp,
            multi,
            axis,
            n_types,
            n_codes,
            obs_dim,
            low,
            high,
            d,
            labels,
            step_labels,
            n_demos: demos.len(),
            expert_raw,
            expert_traj,
            phi_expert_x,
            ident_expert_x,
            norm,
            phi_norm,
            ident_norm,
            phi_spec,
        };
        Ok((setup, envs))
    }

    /// The identifier of an identifying design.
    pub fn identifier(&self) -> Identifier {
        self.design.identifier.unwrap_or(Identifier::Density)
    }
}

/// The experts' rows (obs, action) and the trajectory of each step.
fn expert_rows(
    demos: &[DemoTrajectory],
    obs_dim: usize,
    act_dim: usize,
) -> Result<(Vec<f32>, Vec<usize>), MethodError> {
    let mut expert_raw: Vec<f32> = Vec::new();
    let mut expert_traj: Vec<usize> = Vec::new();
    for (i, t) in demos.iter().enumerate() {
        if t.obs.len() != t.len() * obs_dim || t.actions.len() != t.len() * act_dim {
            return Err(MethodError::Other(format!(
                "demonstration {i} does not have the environment's dims ({obs_dim} + {act_dim})"
            )));
        }
        for s in 0..t.len() {
            expert_raw.extend_from_slice(t.obs_row(s));
            expert_raw.extend_from_slice(t.action_row(s));
            expert_traj.push(i);
        }
    }
    Ok((expert_raw, expert_traj))
}

/// The identifier's view: every dim, or without the actions, Ant's contact
/// forces, or both, or (a diagnostic) the root x alone.
#[allow(clippy::too_many_arguments)]
fn identifier_view(
    ctx: &RunContext,
    cp: &ContinuousParams,
    axis: &ConstraintAxis,
    norm: &Standardiser,
    expert_x: &[f32],
    expert_traj: &[usize],
    n_demos: usize,
    obs_dim: usize,
) -> Result<Standardiser, MethodError> {
    let d = norm.dim();
    Ok(match cp.identifier_inputs {
        IdentifierInputs::All => norm.clone(),
        IdentifierInputs::State => norm.zeroing_from(obs_dim),
        // Every MuJoCo task's observation starts with the root x.
        IdentifierInputs::RootX => norm.zeroing_from(1),
        IdentifierInputs::BetweenTrajectories => {
            let share = between_trajectory_share(expert_x, expert_traj, n_demos, d);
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
    })
}

/// φ's view of standardised (observation, action) rows under `inputs`:
/// every dim, the `obs_dim` observation dims, or dim 0 (the constraint axis),
/// standardised or, under `scale: raw`, unscaled back to the raw vectors.
pub fn phi_view(
    norm: &Standardiser,
    inputs: PhiInputs,
    scale: PhiScale,
    obs_dim: usize,
) -> Standardiser {
    let view = match inputs {
        PhiInputs::StateAction => norm.clone(),
        PhiInputs::State => norm.zeroing_from(obs_dim),
        PhiInputs::Axis => norm.zeroing_from(1),
    };
    match scale {
        PhiScale::Standardised => view,
        PhiScale::Raw => view.unscaled(),
    }
}
