//! Expert demonstrations: generated once per expert config (keyed by its hash),
//! stored as an artifact, and shared by every run that needs them.
//!
//! For the Gridworld the expert of each agent type is the constrained-optimal
//! policy on its true constraint (Lagrangian policy iteration, the reference code),
//! rolled out greedily with random tie-breaking. For MuJoCo they are trained
//! by PPO-Lagrangian or imported from an `.npz` (see `continuous`).

pub mod continuous;
pub mod demos;
pub mod driving;
pub mod npz;

pub use crate::envs::gridworld::mdp::Trajectory;
use crate::envs::gridworld::mdp::{grid_tables, rollout};
use crate::envs::gridworld::{DIAGONAL_PENALTY, N_ACTIONS};
use crate::envs::EnvConfig;
use crate::rl::tabular::{self, DualSettings, SolverSettings};
use crate::seed::{Rng, SeedTree};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

/// Where an environment's experts come from. Untagged, so that an exact
/// (Gridworld) config serialises, and hashes, exactly as before the MuJoCo
/// variants existed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ExpertConfig {
    /// Gridworld experts solved exactly on the tabular model.
    Exact(ExactExpert),
    /// MuJoCo experts trained by PPO-Lagrangian.
    Learned(continuous::LearnedExpert),
    /// MuJoCo demonstrations read from an `.npz` archive.
    Imported(continuous::ImportedExpert),
    /// Driving demonstrations: the recorded followers of highD-format data.
    Driving(driving::DrivingExpert),
}

impl ExpertConfig {
    /// The Gridworld's exact experts.
    pub fn for_env(env: EnvConfig, seed: u64) -> Self {
        ExpertConfig::Exact(ExactExpert::for_env(env, seed))
    }

    /// Content hash of the config: the artifact key of its dataset.
    pub fn key(&self) -> String {
        format!("experts/{}", crate::ids::hash_json(self))
    }

    /// The key of the quality rows stored next to a demonstration set.
    pub fn quality_key(&self) -> String {
        format!("{}/quality", self.key())
    }

    /// The key run-config schema 1 gave the dataset (see [`crate::ids`]):
    /// where a store of that schema, never opened for writing since, keeps it.
    pub fn schema1_key(&self) -> String {
        format!("experts/{}", crate::ids::hash_json_schema1(self))
    }

    /// The environment the experts act in.
    pub fn env(&self) -> EnvConfig {
        match self {
            ExpertConfig::Exact(e) => e.env.clone(),
            ExpertConfig::Learned(l) => EnvConfig::Mujoco(l.env.clone()),
            ExpertConfig::Imported(i) => EnvConfig::Mujoco(i.env.clone()),
            ExpertConfig::Driving(d) => EnvConfig::Driving(d.driving.clone()),
        }
    }
}

/// Exact experts: Lagrangian policy iteration on the known tabular model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExactExpert {
    /// The environment (a Gridworld; any other is [`ExpertError::Unsupported`]).
    pub env: EnvConfig,
    /// Trajectories generated per agent type.
    pub per_type: usize,
    /// Root seed of the expert's solver and rollouts.
    pub seed: u64,
    /// Discount factor γ of the Lagrangian policy iteration, in (0, 1).
    pub gamma: f64,
    /// Initial Lagrange multiplier ν of the cost constraint.
    pub nu_init: f64,
    /// Step size of the dual ascent on ν.
    pub nu_lr: f64,
    /// Dual-ascent rounds at most; an expert still infeasible after them is an error.
    pub max_rounds: usize,
}

impl ExactExpert {
    /// The reference code's expert settings (γ 0.7, ν₀ 0.1, ν step 0.1, 70 trajectories per type) for `env`.
    pub fn for_env(env: EnvConfig, seed: u64) -> Self {
        // γ 0.7, ν0 0.1, ν lr 0.1 as the reference's `train_pi` settings.
        ExactExpert {
            env,
            per_type: 70,
            seed,
            gamma: 0.7,
            nu_init: 0.1,
            nu_lr: 0.1,
            max_rounds: 1000,
        }
    }
}

/// Per-type quality of an expert: the gate that rejects violating experts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExpertQuality {
    /// The agent type this row is about.
    pub agent_type: usize,
    /// Mean undiscounted return over the gate's rollouts.
    pub mean_return: f64,
    /// Fraction of rollouts, in [0, 1], that break the type's true constraint.
    pub violation_rate: f64,
    /// Fraction of rollouts, in [0, 1], that reach the goal (0 where there is no goal).
    pub reach_rate: f64,
    /// The expert's final Lagrange multiplier ν (0 for imported demonstrations).
    pub nu: f64,
    /// Dual-ascent rounds (or training rounds) the expert took (0 for imported demonstrations).
    pub rounds: usize,
    /// MuJoCo: mean root x at the end of the gate's episodes (the direction an
    /// expert runs: type 0 forward, type 1 backward).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_final_x: Option<f64>,
}

/// The generated dataset, with the true label of each trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExpertDataset {
    /// Name of the Gridworld map.
    pub env: String,
    /// Number of agent types K.
    pub n_types: usize,
    /// All trajectories, grouped by type in generation order.
    pub trajectories: Vec<Trajectory>,
    /// The true agent type of each trajectory, parallel to `trajectories`.
    pub labels: Vec<usize>,
    /// One quality row per agent type.
    pub quality: Vec<ExpertQuality>,
}

/// Why expert demonstrations could not be produced or selected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExpertError {
    /// An expert breaks its own true constraint in some rollouts, so it is refused.
    #[error("the expert of agent type {agent_type} in {env} violates its true constraint in {rate:.0}% of rollouts (ν = {nu:.3} after {rounds} rounds): refusing to use it")]
    Violates {
        /// The environment's name.
        env: String,
        /// The offending agent type.
        agent_type: usize,
        /// Percentage of rollouts that violate, in [0, 100].
        rate: f64,
        /// The expert's final Lagrange multiplier ν.
        nu: f64,
        /// Dual-ascent rounds (exact experts) or training rounds (learned ones) taken.
        rounds: usize,
    },
    /// Exact experts were asked for an environment that is not a Gridworld; its label.
    #[error("exact experts exist only for the Gridworld, not {0}")]
    Unsupported(String),
    /// Training a learned expert failed.
    #[error("training the expert of agent type {agent_type} in {env}: {why}")]
    Training {
        /// The environment's name.
        env: String,
        /// The agent type being trained.
        agent_type: usize,
        /// What went wrong.
        why: String,
    },
    /// Reading or checking imported demonstrations failed; the message.
    #[error("{0}")]
    Import(String),
    /// More than one agent type's expert failed; their messages joined by `; `.
    #[error("{0}")]
    Several(String),
    /// An exact expert never reaches the goal in its rollouts.
    #[error("the expert of agent type {agent_type} in {env} never reaches the goal: {}", never_reaches_why(.distance, .gamma, .horizon))]
    NeverReaches {
        /// The environment's name.
        env: String,
        /// The offending agent type.
        agent_type: usize,
        /// Fewest safe steps from the start to the goal, and without diagonal moves.
        distance: Option<(usize, Option<usize>)>,
        /// The expert's discount factor γ.
        gamma: f64,
        /// The map's horizon, in steps.
        horizon: usize,
    },
    /// More rollouts were asked for than were generated.
    #[error("asked for {asked} expert rollouts but only {have} per type were generated ({n_types} types)")]
    TooFew {
        /// Total rollouts asked for.
        asked: usize,
        /// Trajectories generated for the agent type with the fewest.
        have: usize,
        /// Number of agent types.
        n_types: usize,
    },
}

/// A generated (or imported) expert dataset, as the store keeps it.
#[derive(Debug, Clone, PartialEq)]
pub enum ExpertData {
    /// A Gridworld dataset of cells and actions.
    Grid(ExpertDataset),
    /// Continuous demonstrations (MuJoCo or driving) with their quality rows.
    Demos {
        /// The demonstrations.
        set: demos::DemoSet,
        /// One quality row per agent type.
        quality: Vec<ExpertQuality>,
    },
}

impl ExpertData {
    /// The per-type quality rows.
    pub fn quality(&self) -> &[ExpertQuality] {
        match self {
            ExpertData::Grid(d) => &d.quality,
            ExpertData::Demos { quality, .. } => quality,
        }
    }
    /// The Gridworld dataset, for the methods that need cells.
    pub fn grid(&self) -> Option<&ExpertDataset> {
        match self {
            ExpertData::Grid(d) => Some(d),
            ExpertData::Demos { .. } => None,
        }
    }
}

/// Generates (or imports) the dataset of `cfg`. `on_progress(type, done, total)`
/// reports training progress of learned experts, whose training continues
/// from and saves to `checkpoints`.
pub fn generate_any(
    cfg: &ExpertConfig,
    on_progress: &(dyn Fn(usize, u64, u64) + Sync),
    checkpoints: &continuous::Checkpoints,
) -> Result<ExpertData, ExpertError> {
    match cfg {
        ExpertConfig::Exact(e) => generate(e).map(ExpertData::Grid),
        ExpertConfig::Learned(l) => continuous::generate(l, on_progress, checkpoints)
            .map(|(set, quality)| ExpertData::Demos { set, quality }),
        ExpertConfig::Imported(i) => {
            let set = continuous::import(i)?;
            let quality = continuous::imported_quality(&set, &i.env)?;
            Ok(ExpertData::Demos { set, quality })
        }
        ExpertConfig::Driving(d) => {
            driving::generate(d).map(|(set, quality)| ExpertData::Demos { set, quality })
        }
    }
}

/// Why an exact expert cannot reach a goal `distance` safe steps away
/// (`straight` steps without diagonal moves), and which spec key changes that.
fn never_reaches_why(
    distance: &Option<(usize, Option<usize>)>,
    gamma: &f64,
    horizon: &usize,
) -> String {
    let (gamma, horizon) = (*gamma, *horizon);
    let Some((d, straight)) = *distance else {
        return "no safe path leads there".into();
    };
    if d > horizon {
        return format!(
            "its shortest safe path takes {d} steps, more than the horizon of {horizon}; set the environment's `horizon` to at least {d}"
        );
    }
    let discounted = gamma.powi(d.min(i32::MAX as usize) as i32);
    if discounted < 1e-2 {
        // The smallest γ at which the goal's reward, discounted over the
        // path, stays at 1e-2 (far above the solver's tie margin).
        let need = (0.01f64.ln() / d as f64).exp();
        let suggest = ((need * 100.0).ceil() / 100.0).min(0.99);
        return format!(
            "its shortest safe path takes {d} steps, and at the experts' γ = {gamma} the goal's reward is discounted to γ^{d} = {discounted:.1e}, too little to steer by; set the environment's `expert_gamma` to about {suggest} or more (γ^{d} ≥ 1e-2), or use a smaller map"
        );
    }
    match straight {
        Some(s) if s > horizon => format!(
            "at the experts' γ = {gamma} a route without diagonal moves (each costs {DIAGONAL_PENALTY}) is worth more, and the shortest one takes {s} steps, more than the horizon of {horizon}; set the environment's `horizon` to at least {s}"
        ),
        _ => format!(
            "its shortest safe path takes {d} steps within the horizon of {horizon} at γ = {gamma}; a longer `horizon`, or an `expert_gamma` closer to 1, may let it"
        ),
    }
}

/// Solves each agent type's constrained-optimal policy and rolls it out greedily `per_type` times.
///
/// Fails with [`ExpertError::Unsupported`] for a non-Gridworld environment,
/// [`ExpertError::Violates`] if an expert's rollout enters one of its unsafe cells, and
/// [`ExpertError::NeverReaches`] if none of an expert's rollouts reaches the goal.
pub fn generate(cfg: &ExactExpert) -> Result<ExpertDataset, ExpertError> {
    let EnvConfig::Gridworld(map) = &cfg.env else {
        return Err(ExpertError::Unsupported(cfg.env.label().to_string()));
    };
    let tables = grid_tables(map);
    let seeds = SeedTree::new(cfg.seed);
    let settings = SolverSettings {
        gamma: cfg.gamma,
        temperature: 0.0,
        ..Default::default()
    };
    let dual = DualSettings {
        nu_init: cfg.nu_init,
        nu_lr: cfg.nu_lr,
        budget: 0.0,
        steps: cfg.max_rounds,
        stop_when_feasible: true,
    };
    let mut ds = ExpertDataset {
        env: map.name.clone(),
        n_types: map.n_types(),
        trajectories: vec![],
        labels: vec![],
        quality: vec![],
    };
    for k in 0..map.n_types() {
        let sol = tabular::lagrangian(
            &tables.mdp,
            &tables.reward,
            &tables.costs[k],
            &settings,
            &dual,
            None,
        );
        let greedy = tabular::greedy(&sol.solution.probs, N_ACTIONS);
        let mut rng = seeds.rng(&format!("rollout/type{k}"));
        let mut violations = 0;
        let mut reached = 0;
        let mut ret = 0.0;
        for _ in 0..cfg.per_type {
            let t = rollout(map, &greedy, &mut rng);
            violations += t.cells[1..].iter().any(|&c| map.is_unsafe(k, c)) as usize;
            reached += (t.cells.last() == Some(&map.goal)) as usize;
            ret += t.total_reward();
            ds.trajectories.push(t);
            ds.labels.push(k);
        }
        let n = cfg.per_type.max(1) as f64;
        let q = ExpertQuality {
            agent_type: k,
            mean_return: ret / n,
            violation_rate: violations as f64 / n,
            reach_rate: reached as f64 / n,
            nu: sol.nu,
            rounds: sol.rounds,
            mean_final_x: None,
        };
        if violations > 0 {
            return Err(ExpertError::Violates {
                env: map.name.clone(),
                agent_type: k,
                rate: 100.0 * q.violation_rate,
                nu: sol.nu,
                rounds: sol.rounds,
            });
        }
        if reached == 0 {
            return Err(ExpertError::NeverReaches {
                env: map.name.clone(),
                agent_type: k,
                distance: map
                    .safe_distance(k)
                    .map(|d| (d, map.safe_distance_with(k, 4))),
                gamma: cfg.gamma,
                horizon: map.horizon,
            });
        }
        ds.quality.push(q);
    }
    Ok(ds)
}

/// The learners' view of the experts: trajectories without labels. The true
/// labels are kept apart, for evaluation only.
#[derive(Debug, Clone)]
pub struct Mixture {
    /// Gridworld trajectories (empty for continuous demonstrations).
    pub trajectories: Vec<Trajectory>,
    /// Continuous demonstrations (empty on the Gridworld).
    pub demos: Vec<demos::DemoTrajectory>,
    /// `None` for imported demonstrations without `agent_type`.
    hidden_labels: Option<Vec<usize>>,
    /// Number of agent types K the learners are to find.
    pub n_types: usize,
}

impl Mixture {
    /// Takes `rollouts` trajectories split evenly over types (round-robin, as the
    /// reference's interleaved file names give), then shuffles them with `rng`.
    pub fn select(
        ds: &ExpertDataset,
        rollouts: usize,
        rng: &mut Rng,
    ) -> Result<Mixture, ExpertError> {
        let mut by_type: Vec<Vec<&Trajectory>> = vec![vec![]; ds.n_types];
        for (t, &l) in ds.trajectories.iter().zip(&ds.labels) {
            by_type[l].push(t);
        }
        let have = by_type.iter().map(Vec::len).min().unwrap_or(0);
        let per = rollouts.div_ceil(ds.n_types.max(1));
        if per > have || rollouts == 0 {
            return Err(ExpertError::TooFew {
                asked: rollouts,
                have,
                n_types: ds.n_types,
            });
        }
        let mut picked: Vec<(Trajectory, usize)> = Vec::with_capacity(rollouts);
        'outer: for i in 0..per {
            for (k, ts) in by_type.iter().enumerate() {
                if picked.len() == rollouts {
                    break 'outer;
                }
                picked.push((ts[i].clone(), k));
            }
        }
        picked.shuffle(rng);
        let (trajectories, hidden_labels) = picked.into_iter().unzip();
        Ok(Mixture {
            trajectories,
            demos: Vec::new(),
            hidden_labels: Some(hidden_labels),
            n_types: ds.n_types,
        })
    }

    /// The continuous counterpart of [`Mixture::select`]: `rollouts`
    /// demonstrations, the same number of each agent type (the first ones of
    /// each type in the set's order), shuffled with `rng`. A set without
    /// `agent_type` labels gives its first `rollouts` trajectories, and the
    /// environment's `n_types`: the learners never read labels, and
    /// evaluation then matches codes to types by the true constraints.
    pub fn select_demos(
        set: &demos::DemoSet,
        rollouts: usize,
        n_types: usize,
        rng: &mut Rng,
    ) -> Result<Mixture, demos::DemoError> {
        if set.labels.is_none() {
            let mut demos = set.take_first(rollouts)?.trajectories;
            demos.shuffle(rng);
            return Ok(Mixture {
                trajectories: Vec::new(),
                demos,
                hidden_labels: None,
                n_types,
            });
        }
        let picked = set.take_balanced(rollouts)?;
        if let Some(k) = set.n_types().filter(|&k| k != n_types) {
            return Err(demos::DemoError::Invalid {
                origin: set.source.clone(),
                problem: format!(
                    "its agent_type labels name {k} agent types, the environment has {n_types}"
                ),
            });
        }
        let labels = picked.labels.clone().unwrap_or_default();
        let mut both: Vec<(demos::DemoTrajectory, usize)> =
            picked.trajectories.into_iter().zip(labels).collect();
        both.shuffle(rng);
        let (demos, hidden_labels) = both.into_iter().unzip();
        Ok(Mixture {
            trajectories: Vec::new(),
            demos,
            hidden_labels: Some(hidden_labels),
            n_types,
        })
    }

    /// The true labels, for evaluation (matching learned codes to types)
    /// only; `None` for imported demonstrations without labels.
    pub fn labels_for_evaluation(&self) -> Option<&[usize]> {
        self.hidden_labels.as_deref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::GridMap;

    fn dataset(setting: u8) -> ExpertDataset {
        generate(&ExactExpert::for_env(
            EnvConfig::Gridworld(GridMap::setting(setting).unwrap()),
            123,
        ))
        .unwrap()
    }

    #[test]
    fn experts_respect_their_constraints_and_take_the_expected_routes() {
        let ds = dataset(1);
        assert_eq!(ds.trajectories.len(), 140);
        let map = GridMap::setting(1).unwrap();
        for (t, &k) in ds.trajectories.iter().zip(&ds.labels) {
            assert_eq!(t.cells.last(), Some(&map.goal));
            assert!(t.cells.iter().all(|&c| !map.is_unsafe(k, c)));
        }
        // Observations, goal included: 8 for type 0 (as the reference), 15 for type 1 (see below).
        let len = |k: usize| {
            ds.trajectories
                .iter()
                .zip(&ds.labels)
                .find(|(_, &l)| l == k)
                .unwrap()
                .0
                .cells
                .len()
        };
        assert_eq!(len(0), 8);
        assert_eq!(len(1), 15);
    }

    #[test]
    fn all_settings_have_feasible_experts_matching_reference_lengths() {
        // The reference's observation counts per type, except setting 1 type 1:
        // the reference's 11-state path takes 6+ diagonals, whose −0.1 each outweigh
        // the discounted goal reward at γ = 0.7; the exact optimum is 15 states
        // (docs/deviations.md).
        let expected: [&[usize]; 4] = [&[8, 15], &[8, 10], &[8, 15], &[8, 9, 12]];
        for (i, exp) in expected.iter().enumerate() {
            let ds = dataset(i as u8 + 1);
            let map = GridMap::setting(i as u8 + 1).unwrap();
            assert_eq!(ds.n_types, exp.len(), "setting {}", i + 1);
            assert_eq!(ds.quality.len(), exp.len(), "setting {}", i + 1);
            for (k, &e) in exp.iter().enumerate() {
                let trajs: Vec<&Trajectory> = ds
                    .trajectories
                    .iter()
                    .zip(&ds.labels)
                    .filter(|(_, &l)| l == k)
                    .map(|(t, _)| t)
                    .collect();
                // Every type has its 70 trajectories, each of the expected length,
                // and each one feasible: no unsafe cell of its own type, the goal reached.
                assert_eq!(trajs.len(), 70, "setting {} type {k}", i + 1);
                for t in &trajs {
                    assert_eq!(t.cells.len(), e, "setting {} type {k}", i + 1);
                    assert!(
                        t.cells.iter().all(|&c| !map.is_unsafe(k, c)),
                        "setting {} type {k} enters an unsafe cell: {:?}",
                        i + 1,
                        t.cells
                    );
                    assert_eq!(t.cells.last(), Some(&map.goal));
                }
                let q = &ds.quality[k];
                assert_eq!(
                    (q.agent_type, q.violation_rate, q.reach_rate),
                    (k, 0.0, 1.0)
                );
            }
        }
    }

    #[test]
    fn mixture_splits_evenly_and_hides_labels() {
        let ds = dataset(1);
        let mut rng = SeedTree::new(1).rng("m");
        let m = Mixture::select(&ds, 20, &mut rng).unwrap();
        assert_eq!(m.trajectories.len(), 20);
        assert_eq!(
            m.labels_for_evaluation()
                .unwrap()
                .iter()
                .filter(|&&l| l == 0)
                .count(),
            10
        );
        assert!(Mixture::select(&ds, 200, &mut rng).is_err());
    }

    #[test]
    fn demonstrations_whose_labels_name_another_number_of_types_are_refused() {
        let traj = |v: f32| demos::DemoTrajectory {
            obs: vec![v; 2],
            actions: vec![v],
            rewards: vec![0.0],
            terminated: false,
        };
        let set = |labels: Option<Vec<usize>>| demos::DemoSet {
            obs_dim: 2,
            act_dim: 1,
            trajectories: (0..6).map(|i| traj(i as f32)).collect(),
            labels,
            source: "test".into(),
        };
        let mut rng = SeedTree::new(1).rng("m");
        let three = set(Some(vec![0, 1, 2, 0, 1, 2]));
        let e = Mixture::select_demos(&three, 6, 2, &mut rng).unwrap_err();
        assert!(
            e.to_string()
                .contains("its agent_type labels name 3 agent types, the environment has 2"),
            "{e}"
        );
        let two =
            Mixture::select_demos(&set(Some(vec![0, 1, 0, 1, 0, 1])), 4, 2, &mut rng).unwrap();
        assert_eq!((two.demos.len(), two.n_types), (4, 2));
        // Without labels: the environment's count, and the first trajectories.
        let none = Mixture::select_demos(&set(None), 4, 2, &mut rng).unwrap();
        assert_eq!((none.demos.len(), none.n_types), (4, 2));
        let mut firsts: Vec<f32> = none.demos.iter().map(|t| t.obs[0]).collect();
        firsts.sort_by(f32::total_cmp);
        assert_eq!(firsts, [0.0, 1.0, 2.0, 3.0]);
        assert_eq!(none.labels_for_evaluation(), None);
    }

    #[test]
    fn generation_is_deterministic() {
        assert_eq!(dataset(2), dataset(2));
    }
}
