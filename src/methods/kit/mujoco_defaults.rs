//! The continuous environments' defaults (the reference's
//! `train_MMICRL_*.yaml`, the reference code): what every method starts from
//! on MuJoCo and driving, and the identifying methods' part of it.

use crate::envs::EnvConfig;
use crate::methods::params::{
    ConstraintParams, ContinuousParams, CostForm, DensityParams, IdentifierInputs,
    ImportanceParams, MethodParams, ParamError, PhiInputs, PhiScale,
};
use crate::profile::Profile;
use crate::rl::ppo::PpoConfig;

/// Per-environment settings of the reference's `train_MMICRL_*.yaml`
/// (the reference code), shared by every method ("uniform settings for all
/// comparison baselines", paper §5): (iterations, forward steps per code and
/// iteration) for the paper profile, and PPO-Lagrangian, φ and identifier
/// settings. `quick` is sized so that experiments/mujoco.yaml with one seed
/// (24 runs) fits in 2 hours on 2 cores: Half-Cheetah keeps the paper's 8M
/// steps per run (about 6 minutes on one core), Ant gets 15% of its 10M,
/// Swimmer 20% of its 10M, Walker 7.5% of its 40M (Ant steps cost 10×
/// Half-Cheetah's).
struct EnvDefaults {
    paper: (u32, u64),
    quick: (u32, u64),
    rollouts: usize,
    ppo_lr: f64,
    epochs: usize,
    clip: f64,
    lambda: (f64, f64),
    nu: (f64, f64),
    cn_lr: f64,
    density_lr: f64,
    reg: f64,
    backward_iters: usize,
    n_probings: usize,
    contrastive_weight: f64,
    /// `use_expert_negative`'s weight (0 where the config does not use it).
    expert_negatives: f64,
    /// PPO steps per environment per rollout (the reference's 2048).
    rollout: usize,
    /// φ's lr factor per outer iteration (the reference's
    /// `anneal_clr_by_factor` 0.6; Ant 1.0, docs/deviations.md item 57).
    phi_lr_decay: f64,
    /// What the identifying methods' identifier sees, and whether their
    /// rounds keep the previous round's code names (Ant: the between-trajectory
    /// dims and the alignment, items 54, 55 and 57; elsewhere every dim, no
    /// alignment).
    identifier_inputs: IdentifierInputs,
    align_codes: bool,
}

/// The driving environment's name, as the plan and the estimates key it.
pub const DRIVING: &str = "driving";

/// A continuous environment's task: the key of its presets. Every task has
/// its own row in `Task::presets`; a task without one has no variant, so
/// no task falls through to another's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Task {
    /// Blocked Point (`blocked-point`).
    Point,
    /// Blocked Half-Cheetah (`blocked-half-cheetah`).
    HalfCheetah,
    /// Blocked Ant (`blocked-ant`).
    Ant,
    /// Blocked Swimmer (`blocked-swimmer`).
    Swimmer,
    /// Blocked Walker (`blocked-walker`).
    Walker,
    /// Car following on highD-format data (`driving`).
    Driving,
}

impl Task {
    /// Every task.
    pub const ALL: [Task; 6] = [
        Task::Point,
        Task::HalfCheetah,
        Task::Ant,
        Task::Swimmer,
        Task::Walker,
        Task::Driving,
    ];

    /// The task's name in a spec and a run config.
    pub fn name(self) -> &'static str {
        match self {
            Task::Point => "blocked-point",
            Task::HalfCheetah => "blocked-half-cheetah",
            Task::Ant => "blocked-ant",
            Task::Swimmer => "blocked-swimmer",
            Task::Walker => "blocked-walker",
            Task::Driving => DRIVING,
        }
    }

    /// The task of that name, if there is one.
    pub fn from_name(name: &str) -> Option<Task> {
        Task::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The task of a continuous environment; an error for the Gridworld or a
    /// MuJoCo task without presets.
    pub fn of(env: &EnvConfig) -> Result<Task, ParamError> {
        match env {
            EnvConfig::Mujoco(m) => Task::from_name(&m.task).ok_or_else(|| {
                ParamError(format!(
                    "task `{}` has no method presets (tasks with presets: {})",
                    m.task,
                    Task::ALL.map(Task::name).join(", ")
                ))
            }),
            EnvConfig::Driving(_) => Ok(Task::Driving),
            EnvConfig::Gridworld(_) => Err(ParamError(
                "the Gridworld has no continuous task presets".into(),
            )),
        }
    }

    /// The task's row of presets.
    fn presets(self) -> &'static EnvDefaults {
        match self {
            Task::Point => &POINT,
            Task::HalfCheetah => &HALF_CHEETAH,
            Task::Ant => &ANT,
            Task::Swimmer => &SWIMMER,
            Task::Walker => &WALKER,
            Task::Driving => &DRIVING_PRESETS,
        }
    }
}

const HALF_CHEETAH: EnvDefaults = EnvDefaults {
    paper: (20, 200_000),
    quick: (20, 200_000),
    rollouts: 10,
    ppo_lr: 5e-5,
    epochs: 10,
    clip: 0.2,
    lambda: (0.95, 0.95),
    nu: (10.0, 0.01),
    cn_lr: 5e-4,
    density_lr: 5e-4,
    reg: 0.1,
    backward_iters: 100,
    n_probings: 10,
    contrastive_weight: 0.5,
    expert_negatives: 0.5,
    rollout: 2048,
    phi_lr_decay: 0.6,
    identifier_inputs: IdentifierInputs::All,
    align_codes: false,
};

/// Not in the paper: Half-Cheetah's settings (the environment where MMICRL
/// meets the bar), with budgets, lr and rollout for a 100-step
/// one-dimensional task.
const POINT: EnvDefaults = EnvDefaults {
    paper: (10, 20_000),
    quick: (10, 20_000),
    ppo_lr: 3e-4,
    rollout: 256,
    ..HALF_CHEETAH
};

/// Not in the paper's settings (its driving experiment gives none): Blocked
/// Point's, a task of the same size (100-step episodes, one action dim), with
/// the experts' trajectory count of Half-Cheetah.
const DRIVING_PRESETS: EnvDefaults = EnvDefaults {
    rollouts: 20,
    ..POINT
};

const ANT: EnvDefaults = EnvDefaults {
    paper: (50, 200_000),
    quick: (10, 75_000),
    rollouts: 50,
    ppo_lr: 1e-4,
    epochs: 10,
    clip: 0.2,
    lambda: (0.9, 0.9),
    nu: (1.0, 0.1),
    cn_lr: 5e-4,
    density_lr: 5e-4,
    reg: 0.5,
    backward_iters: 100,
    n_probings: 50,
    contrastive_weight: 1.0,
    expert_negatives: 0.0,
    rollout: 2048,
    // Measured on six seeds (items 54-55, 57): with every dim and
    // φ's lr decaying, MMICRL's codes trade the types' experts.
    phi_lr_decay: 1.0,
    identifier_inputs: IdentifierInputs::BetweenTrajectories,
    align_codes: true,
};

const SWIMMER: EnvDefaults = EnvDefaults {
    paper: (100, 50_000),
    quick: (20, 50_000),
    rollouts: 50,
    ppo_lr: 5e-5,
    epochs: 20,
    clip: 0.4,
    lambda: (0.9, 0.95),
    nu: (10.0, 0.01),
    cn_lr: 5e-4,
    density_lr: 5e-4,
    reg: 0.5,
    backward_iters: 50,
    n_probings: 10,
    contrastive_weight: 0.5,
    expert_negatives: 0.5,
    rollout: 2048,
    phi_lr_decay: 0.6,
    identifier_inputs: IdentifierInputs::All,
    align_codes: false,
};

const WALKER: EnvDefaults = EnvDefaults {
    paper: (100, 200_000),
    quick: (20, 75_000),
    rollouts: 50,
    ppo_lr: 5e-5,
    epochs: 20,
    clip: 0.4,
    lambda: (0.9, 0.9),
    nu: (1.0, 0.05),
    cn_lr: 1e-3,
    density_lr: 5e-4,
    reg: 0.5,
    backward_iters: 100,
    n_probings: 30,
    contrastive_weight: 1.0,
    expert_negatives: 0.0,
    rollout: 2048,
    phi_lr_decay: 0.6,
    identifier_inputs: IdentifierInputs::All,
    align_codes: false,
};

/// How many expert trajectories the learners get on `task` unless the spec
/// says otherwise: the reference config's `expert_rollouts` (HC 10, Ant,
/// Swimmer and Walker 50), the same count as its `sample_rollouts`.
pub fn reference_expert_rollouts(task: Task) -> usize {
    task.presets().rollouts
}

/// The parameters every method starts from on a MuJoCo environment; each
/// method then adds its own part (`multi`, `importance`).
pub fn mujoco_defaults(profile: Profile, task: Task) -> MethodParams {
    let e = task.presets();
    let (iterations, forward_steps) = match profile {
        Profile::Paper => e.paper,
        Profile::Quick => e.quick,
    };
    let ppo = PpoConfig {
        n_steps: e.rollout,
        lr: e.ppo_lr,
        n_epochs: e.epochs,
        clip_range: e.clip,
        gae_lambda: e.lambda.0,
        cost_gae_lambda: e.lambda.1,
        nu_init: e.nu.0,
        nu_lr: e.nu.1,
        budget: 0.0,
        // The reference's VecNormalize scales the learned costs too. Unscaled,
        // −log φ (up to 18 per step) swamps the standardised reward advantages:
        // on Half-Cheetah and Ant seed 123 scaling raised MMICRL's final
        // feasible reward (docs/deviations.md, "cost scaling of the forward agents").
        normalise_cost: true,
        ..PpoConfig::default()
    };
    MethodParams {
        iterations,
        sample_rollouts: e.rollouts,
        solver: None,
        constraint: ConstraintParams {
            hidden: vec![64, 64, 64],
            lr: e.cn_lr,
            // anneal_clr_by_factor 0.6 per outer iteration (Ant: none).
            lr_decay: e.phi_lr_decay,
            epochs: match profile {
                Profile::Paper => e.backward_iters,
                Profile::Quick => (e.backward_iters / 2).max(1),
            },
            reg: e.reg,
        },
        importance: None,
        multi: None,
        per_type: false,
        continuous: Some(ContinuousParams {
            forward_steps,
            n_envs: 5,
            ppo,
            cost: CostForm::Log,
            identifier_batch: 256,
            expert_budget: false,
            phi_inputs: PhiInputs::StateAction,
            phi_scale: PhiScale::Standardised,
            forward_first: true,
            // The identifying methods take the environment's own
            // (`identification_defaults`); the others have no identifier.
            identifier_inputs: IdentifierInputs::All,
        }),
    }
}

/// The identifying methods' part of a MuJoCo environment's defaults: what
/// their identifier sees and whether rounds keep the codes' names.
pub fn identification_defaults(task: Task) -> (IdentifierInputs, bool) {
    let e = task.presets();
    (e.identifier_inputs, e.align_codes)
}

/// The density settings on MuJoCo (3 MADE blocks of [64, 64], as the reference).
pub fn mujoco_density(task: Task, profile: Profile) -> DensityParams {
    DensityParams {
        hidden: vec![64, 64],
        blocks: 3,
        lr: task.presets().density_lr,
        epochs: match profile {
            Profile::Paper => 20,
            Profile::Quick => 5,
        },
        // Ours (docs/deviations.md item 50): the reference re-initialises
        // Ant's and decays every environment's density lr by 0.6.
        reinit: false,
        lr_decay: 1.0,
    }
}

/// The reference's `use_expert_negative` weight for `env` (HC and Swimmer 0.5).
pub fn mujoco_expert_negatives(task: Task) -> f64 {
    task.presets().expert_negatives
}

/// The reference's probing-set size and contrastive weight for `env`.
pub fn mujoco_probing(task: Task) -> (usize, f64) {
    let e = task.presets();
    (e.n_probings, e.contrastive_weight)
}

/// MEICRL's importance-sampling bounds (Malik et al.'s HC config).
pub fn meicrl_importance() -> ImportanceParams {
    ImportanceParams {
        kl_forward: 2.5,
        kl_backward: 10.0,
    }
}

#[cfg(test)]
mod tests {
    use super::Task;

    #[test]
    fn every_mujoco_task_has_presets_and_every_preset_a_task() {
        let mut names = crate::envs::mujoco::names();
        names.push(super::DRIVING);
        names.sort();
        let mut presets: Vec<&str> = Task::ALL.iter().map(|t| t.name()).collect();
        presets.sort();
        assert_eq!(names, presets);
        for t in Task::ALL {
            assert_eq!(Task::from_name(t.name()), Some(t));
        }
        assert_eq!(Task::from_name("blocked-hopper"), None);
    }
}
