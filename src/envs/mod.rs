//! Environments. Each one is a file behind [`Environment`]; the true costs it
//! returns are for experts and evaluation only: learners never see them.

pub mod driving;
pub mod gridworld;
pub mod mujoco;
pub mod tabular;

pub use gridworld::{GridMap, Gridworld};

/// An action: an index for discrete spaces, a vector for continuous ones.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// The index of one of a finite set of actions.
    Discrete(usize),
    /// One value per action dimension.
    Continuous(Vec<f64>),
}

/// The actions an environment accepts.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionSpace {
    /// Actions `0..n`.
    Discrete(usize),
    /// Real vectors inside a box, one bound per dimension.
    Box {
        /// Lower bound of each dimension.
        low: Vec<f64>,
        /// Upper bound of each dimension.
        high: Vec<f64>,
    },
}

/// What one step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub obs: Vec<f64>,
    /// The environment's task reward for the transition.
    pub reward: f64,
    /// The true cost of this transition for every agent type (1.0 = violation).
    pub costs: Vec<f64>,
    /// The episode has ended (goal, termination or horizon).
    pub done: bool,
    /// It ended only because the horizon was hit: a learner should bootstrap
    /// from the value of `obs` rather than treat it as terminal.
    pub truncated: bool,
    /// The task's destination was reached on this step.
    pub reached: bool,
}

/// An episodic environment with several agent types, each with its own true constraint.
pub trait Environment: Send {
    /// A name for logs and reports.
    fn name(&self) -> &str;
    /// Length of each observation vector.
    fn obs_dim(&self) -> usize;
    /// The actions it accepts.
    fn action_space(&self) -> ActionSpace;
    /// Number of agent types, each with its own true constraint.
    fn n_types(&self) -> usize;
    /// Steps after which an episode is truncated.
    fn horizon(&self) -> usize;
    /// Start an episode; `seed` drives any randomness of the initial state.
    fn reset(&mut self, seed: u64) -> Vec<f64>;
    /// Applies `action` and returns the transition.
    fn step(&mut self, action: &Action) -> Step;
}

/// A resolved environment: what a run config names. Serialized into the run id.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvConfig {
    /// A Gridworld map.
    Gridworld(GridMap),
    /// A MuJoCo task with its constraint settings.
    Mujoco(mujoco::MujocoConfig),
    /// A driving environment from recorded scenes.
    Driving(driving::DrivingConfig),
}

/// Why an environment cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The MuJoCo environment could not be made.
    #[error(transparent)]
    Mujoco(#[from] mujoco::MujocoError),
    /// The driving environment could not be made.
    #[error(transparent)]
    Driving(#[from] driving::DrivingError),
}

impl EnvConfig {
    /// The label used in plans and reports.
    pub fn label(&self) -> &str {
        match self {
            EnvConfig::Gridworld(m) => &m.name,
            EnvConfig::Mujoco(m) => &m.task,
            EnvConfig::Driving(d) => &d.name,
        }
    }

    /// Number of agent types (always 2 for MuJoCo).
    pub fn n_types(&self) -> usize {
        match self {
            EnvConfig::Gridworld(m) => m.n_types(),
            EnvConfig::Mujoco(_) => 2,
            EnvConfig::Driving(d) => d.n_types(),
        }
    }

    /// Whether the methods take the continuous loop (MuJoCo, driving).
    pub fn is_continuous(&self) -> bool {
        !matches!(self, EnvConfig::Gridworld(_))
    }

    /// Builds a fresh environment. Fails for an unknown MuJoCo task or a model MuJoCo
    /// cannot load, and for driving data that is missing, changed or invalid.
    pub fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(match self {
            EnvConfig::Gridworld(m) => Box::new(Gridworld::new(m.clone())),
            EnvConfig::Mujoco(m) => Box::new(mujoco::Blocked::new(m)?),
            EnvConfig::Driving(d) => Box::new(driving::Driving::new(d)?),
        })
    }
}
