//! Experts for the continuous (MuJoCo) environments (the reference code): per
//! agent type, PPO-Lagrangian on that type's true cost (budget 0), the
//! checkpoint with the best feasible reward kept, then deterministic rollouts
//! into a [`DemoSet`]. A quality gate evaluates each expert on its own
//! episodes; one that violates its constraint is an error, not a dataset.
//! Alternatively the demonstrations come from a user's `.npz` file.

use super::demos::{DemoSet, DemoTrajectory};
use super::{ExpertError, ExpertQuality};
use crate::envs::mujoco::{violates, MujocoConfig};
use crate::envs::{Action, ActionSpace, EnvConfig, Environment};
use crate::profile::Profile;
use crate::rl::ppo::{CostFn, EpisodeStats, PpoConfig, PpoLagrangian};
use crate::seed::{Rng, SeedTree};
use serde::{Deserialize, Serialize};
use sha2::Digest as _;

/// How PPO-Lagrangian experts are trained: part of the expert key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnedExpert {
    /// The MuJoCo environment and its agent types.
    pub env: MujocoConfig,
    /// Demonstrations rolled out per agent type.
    pub per_type: usize,
    /// Root seed of training, selection and rollouts.
    pub seed: u64,
    /// PPO-Lagrangian hyperparameters.
    pub ppo: PpoConfig,
    /// Environment steps of training per agent type.
    pub steps: u64,
    /// Environments stepped in lockstep.
    pub n_envs: usize,
    /// Steps between the evaluations that pick the kept checkpoint.
    pub select_every: u64,
    /// Deterministic evaluation episodes at each checkpoint selection.
    pub select_episodes: usize,
    /// Deterministic episodes of the quality gate (0% violations required).
    pub gate_episodes: usize,
}

/// Demonstrations read from a D4RL-style `.npz` (see `npz::import_npz`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportedExpert {
    /// The MuJoCo environment the demonstrations are for.
    pub env: MujocoConfig,
    /// The file as the spec names it, resolved against the spec's folder.
    /// Never serialised: the dataset is its content (`sha256`), so the folder
    /// a sweep is started from, or a copy of the file elsewhere, changes
    /// neither the run ids nor the dataset key.
    #[serde(skip_serializing, default)]
    pub import: String,
    /// SHA-256 of the file's bytes: a changed file is a different dataset.
    pub sha256: String,
    /// Trajectories of each agent type passed over, in file order, before
    /// the learners' are taken (see [`DemoSet::skip_first`]); written only
    /// when set, so the datasets and runs from before the key keep their ids.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub skip: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// The reference code's expert budgets (`paper`), or the `quick` fraction.
pub fn learned_defaults(env: &MujocoConfig, profile: Profile, seed: u64) -> LearnedExpert {
    // Expert PPO-Lag configs: HC lr 3e-4, 2048/64/10, clip 0.2, kl 0.01, λ 0.95,
    // ν0 1 / lr 0.1; Ant, Swimmer and Walker lr 3e-5 (Ant) or 3e-4, batch 128,
    // 20 epochs, clip 0.4, kl 0.02, λ 0.9, ν0 0.1 (here 1) / lr 0.05.
    // Blocked Point (not in the paper) takes Half-Cheetah's settings with a
    // rollout sized to its 100-step episodes.
    let point = env.task == "blocked-point";
    let hc = env.task == "blocked-half-cheetah" || point;
    let mut ppo = PpoConfig::default();
    if point {
        ppo.n_steps = 256;
    }
    if !hc {
        ppo.lr = if env.task == "blocked-ant" {
            3e-5
        } else {
            3e-4
        };
        ppo.batch_size = 128;
        ppo.n_epochs = 20;
        ppo.clip_range = 0.4;
        ppo.target_kl = Some(0.02);
        ppo.gae_lambda = 0.9;
        ppo.cost_gae_lambda = 0.9;
        // ν₀ 1 rather than the reference's 0.1 (deviation 32): measured on
        // the quick budgets, ν₀ 0.1 left Walker's experts at 10% violations
        // where ν₀ 1 gave 0%, and Swimmer's type 1 at 55% against 5%.
        ppo.nu_init = 1.0;
        ppo.nu_lr = 0.05;
        if env.task == "blocked-swimmer" {
            // A Swimmer violation is a few steps of 500, so the mean per-step
            // cost the dual sees is ~0.01 and ν barely moved at 0.05 (4-10%
            // of gate episodes violating). 0.5 passes the gate on expert
            // seeds 1, 2 and 123; 2.0 failed seed 1 (deviation 43).
            ppo.nu_lr = 0.5;
        }
    }
    let paper_steps: u64 = match env.task.as_str() {
        "blocked-half-cheetah" => 30 * 200_000,
        "blocked-ant" => 50 * 200_000,
        "blocked-point" => 200_000,
        _ => 100 * 200_000,
    };
    let steps = match profile {
        Profile::Paper => paper_steps,
        Profile::Quick => quick_steps(&env.task),
    };
    LearnedExpert {
        env: env.clone(),
        per_type: 70,
        seed,
        ppo,
        steps,
        n_envs: 5,
        select_every: (steps / 20).max(1),
        select_episodes: 50,
        gate_episodes: 20,
    }
}

/// The `quick` budget per agent type: sized so that the eight experts of the
/// four environments train within 30 minutes on a 2-core machine.
fn quick_steps(task: &str) -> u64 {
    match task {
        "blocked-half-cheetah" => 3_000_000,
        // 1M left the Ant's type 0 at 1 violating demonstration in 70 (ν₀ 1); 2M gave 0.
        "blocked-ant" => 2_000_000,
        "blocked-swimmer" => 2_000_000,
        "blocked-point" => 100_000,
        _ => 2_000_000,
    }
}

/// An expert is trained on the true cost of its own type (its code).
struct TrueCost;

impl CostFn for TrueCost {
    fn cost(&self, _: &[f64], _: &[f64], _: &[f64], true_costs: &[f64], code: usize) -> f64 {
        true_costs.get(code).copied().unwrap_or(0.0)
    }
}

/// One deterministic episode: its trajectory, whether it violated type `k`,
/// its feasible reward and the final root x.
fn episode(
    agent: &PpoLagrangian,
    env: &mut dyn Environment,
    k: usize,
    seed: u64,
    rng: &mut Rng,
) -> Result<(DemoTrajectory, bool, f64, f64), String> {
    let mut obs = env.reset(seed);
    let mut t = DemoTrajectory {
        obs: vec![],
        actions: vec![],
        rewards: vec![],
        terminated: false,
    };
    let (mut violated, mut feasible) = (false, 0.0);
    let ActionSpace::Box { low, high } = env.action_space() else {
        return Err("a continuous action space is required".into());
    };
    loop {
        let a: Vec<f64> = agent
            .act(&obs, k, true, rng)
            .map_err(|e| e.to_string())?
            .iter()
            .zip(low.iter().zip(&high))
            .map(|(a, (l, h))| a.clamp(*l, *h))
            .collect();
        t.obs.extend(obs.iter().map(|&x| x as f32));
        t.actions.extend(a.iter().map(|&x| x as f32));
        let s = env.step(&Action::Continuous(a));
        t.rewards.push(s.reward as f32);
        if s.costs[k] > 0.0 {
            violated = true;
        }
        if !violated {
            feasible += s.reward;
        }
        obs = s.obs;
        if s.done {
            t.terminated = !s.truncated;
            break;
        }
    }
    let x = obs.first().copied().unwrap_or(0.0);
    Ok((t, violated, feasible, x))
}

/// Means over `n` deterministic episodes: feasible reward, violation rate, return, final x.
fn evaluate(
    agent: &PpoLagrangian,
    env: &mut dyn Environment,
    k: usize,
    seeds: &SeedTree,
    n: usize,
    rng: &mut Rng,
) -> Result<(f64, f64, f64, f64), String> {
    let (mut feas, mut viol, mut ret, mut xs) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (t, v, f, x) = episode(agent, env, k, seeds.seed(&format!("ep{i}")), rng)?;
        xs += x;
        feas += f;
        ret += t.total_reward();
        viol += f64::from(u8::from(v));
    }
    let n = n.max(1) as f64;
    Ok((feas / n, viol / n, ret / n, xs / n))
}

/// What training one expert reports, beyond its quality row.
pub struct TrainedExpert {
    /// The kept checkpoint's agent.
    pub agent: PpoLagrangian,
    /// The quality gate's row for this agent type.
    pub quality: ExpertQuality,
    /// Statistics of every training episode, in order.
    pub episodes: Vec<EpisodeStats>,
}

/// An expert's training after one of its selection rounds: everything the
/// next round reads, so that training continued from it ends bit for bit
/// where uninterrupted training would (each round resets the environments
/// from `rng`, so no physics state is carried).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainState {
    /// Environment steps trained so far.
    pub done: u64,
    /// Selection rounds completed.
    pub round: usize,
    /// The agent.
    pub agent: crate::rl::ppo::PpoState,
    /// The training stream.
    pub rng: crate::rl::ppo::RngState,
    /// The selection episodes' stream.
    pub eval_rng: crate::rl::ppo::RngState,
    /// The best agent so far: its violation rate, feasible reward and state.
    pub best: Option<(f64, f64, crate::rl::ppo::PpoState)>,
    /// Every training episode so far.
    pub episodes: Vec<EpisodeStats>,
}

/// Where the experts' training keeps its progress: the states to continue
/// from, and where each new one goes.
pub struct Checkpoints<'a> {
    /// Per agent type, the serialised [`TrainState`] to continue from.
    pub resume: std::collections::BTreeMap<usize, Vec<u8>>,
    /// Called with (agent type, round, serialised state) after every round but the last.
    pub save: &'a (dyn Fn(usize, usize, Vec<u8>) + Sync),
}

impl Checkpoints<'_> {
    /// No saved states, and nowhere to save new ones.
    pub fn none() -> Checkpoints<'static> {
        Checkpoints {
            resume: Default::default(),
            save: &|_, _, _| {},
        }
    }
}

/// Trains the expert of agent type `k`, continuing from `resume` (a
/// serialised [`TrainState`]) if given; `save(round, state)` gets the state
/// after every selection round but the last.
pub fn train(
    cfg: &LearnedExpert,
    k: usize,
    on_progress: &mut dyn FnMut(u64, u64),
    resume: Option<&[u8]>,
    save: &mut dyn FnMut(usize, Vec<u8>),
) -> Result<TrainedExpert, ExpertError> {
    let env_cfg = EnvConfig::Mujoco(cfg.env.clone());
    let err = |e: String| ExpertError::Training {
        env: cfg.env.task.clone(),
        agent_type: k,
        why: e,
    };
    let seeds = SeedTree::new(cfg.seed).child(&format!("type{k}"));
    let mut envs: Vec<Box<dyn Environment>> = (0..cfg.n_envs.max(1))
        .map(|_| env_cfg.make())
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let mut eval_env = env_cfg.make().map_err(|e| err(e.to_string()))?;
    let ActionSpace::Box { low, high } = envs[0].action_space() else {
        return Err(err("a continuous action space is required".into()));
    };
    let obs_dim = envs[0].obs_dim();
    let mut agent = PpoLagrangian::new(
        &cfg.ppo,
        obs_dim,
        low.len(),
        env_cfg.n_types(),
        &low,
        &high,
        seeds.seed("init"),
    )
    .map_err(|e| err(e.to_string()))?;
    let mut rng = seeds.rng("learn");
    let mut eval_rng = seeds.rng("eval");
    let mut best: Option<(f64, f64, crate::rl::ppo::PpoState)> = None;
    let mut episodes = Vec::new();
    let mut done = 0u64;
    let mut round = 0usize;
    if let Some(bytes) = resume {
        let st: TrainState = serde_json::from_slice(bytes)
            .map_err(|e| err(format!("its training checkpoint cannot be read: {e}")))?;
        if st.done >= cfg.steps || st.agent.obs_dim != obs_dim {
            return Err(err(
                "its training checkpoint does not fit this expert".into()
            ));
        }
        agent = PpoLagrangian::from_state(st.agent).map_err(|e| err(e.to_string()))?;
        (rng, eval_rng) = (st.rng.restore(), st.eval_rng.restore());
        (best, episodes, done, round) = (st.best, st.episodes, st.done, st.round);
        tracing::info!(
            "{} type {k}: training continues after {done} steps",
            cfg.env.task
        );
    }
    let mut seen = episodes.len();
    while done < cfg.steps {
        let chunk = cfg.select_every.min(cfg.steps - done);
        let stats = agent
            .learn(
                &mut envs,
                k,
                chunk as usize,
                &TrueCost,
                None,
                &mut rng,
                &mut |e: &EpisodeStats| episodes.push(e.clone()),
            )
            .map_err(|e| err(e.to_string()))?;
        done += stats.env_steps as u64;
        round += 1;
        // The stochastic training episodes of this round, for the log.
        let recent = &episodes[seen..];
        let train_viol =
            recent.iter().filter(|e| e.violated).count() as f64 / recent.len().max(1) as f64;
        seen = episodes.len();
        let (feas, viol, _, _) = evaluate(
            &agent,
            eval_env.as_mut(),
            k,
            &seeds.child(&format!("select{round}")),
            cfg.select_episodes,
            &mut eval_rng,
        )
        .map_err(err)?;
        tracing::info!(
            "{} type {k}: {done} steps, feasible {feas:.1}, violations {:.0}% (training episodes {:.0}%), ν {:.3}",
            cfg.env.task,
            100.0 * viol,
            100.0 * train_viol,
            agent.nu()
        );
        // Best feasible reward, non-violating first (the reference keeps the best mean_nc_reward).
        let better = match &best {
            None => true,
            Some((bv, bf, _)) => viol < *bv || (viol == *bv && feas > *bf),
        };
        if better {
            best = Some((viol, feas, agent.state()));
        }
        if done < cfg.steps {
            let st = TrainState {
                done,
                round,
                agent: agent.state(),
                rng: crate::rl::ppo::RngState::of(&rng),
                eval_rng: crate::rl::ppo::RngState::of(&eval_rng),
                best: best.clone(),
                episodes: episodes.clone(),
            };
            match serde_json::to_vec(&st) {
                Ok(bytes) => save(round, bytes),
                Err(e) => tracing::warn!("{} type {k}: no training checkpoint: {e}", cfg.env.task),
            }
        }
        on_progress(done, cfg.steps);
    }
    if let Some((_, _, state)) = best {
        agent = PpoLagrangian::from_state(state).map_err(|e| err(e.to_string()))?;
    }
    let (_, viol, ret, x) = evaluate(
        &agent,
        eval_env.as_mut(),
        k,
        &seeds.child("gate"),
        cfg.gate_episodes,
        &mut eval_rng,
    )
    .map_err(err)?;
    let quality = ExpertQuality {
        agent_type: k,
        mean_return: ret,
        violation_rate: viol,
        reach_rate: 0.0,
        nu: agent.nu(),
        rounds: round,
        mean_final_x: Some(x),
    };
    Ok(TrainedExpert {
        agent,
        quality,
        episodes,
    })
}

/// Trains both agent types' experts, gates them and rolls out their
/// demonstrations. The types train in parallel (rayon): each has its own seed
/// tree, so the result is the same as training them one after the other.
pub fn generate(
    cfg: &LearnedExpert,
    on_progress: &(dyn Fn(usize, u64, u64) + Sync),
    checkpoints: &Checkpoints,
) -> Result<(DemoSet, Vec<ExpertQuality>), ExpertError> {
    use rayon::prelude::*;
    let env_cfg = EnvConfig::Mujoco(cfg.env.clone());
    let mut set = DemoSet {
        obs_dim: 0,
        act_dim: 0,
        trajectories: vec![],
        labels: Some(vec![]),
        source: format!("ppo-lagrangian experts, {} steps per type", cfg.steps),
    };
    let mut quality = Vec::new();
    let mut per_type: Vec<Vec<DemoTrajectory>> = Vec::new();
    // Every type is trained even when an earlier one fails its gate, so that
    // one attempt tells about all of them.
    let mut failures: Vec<ExpertError> = Vec::new();
    let trained: Vec<Result<TrainedExpert, ExpertError>> = (0..env_cfg.n_types())
        .into_par_iter()
        .map(|k| {
            let resume = checkpoints.resume.get(&k).map(Vec::as_slice);
            let mut save = |round, state| (checkpoints.save)(k, round, state);
            train(cfg, k, &mut |d, t| on_progress(k, d, t), resume, &mut save)
        })
        .collect();
    for (k, trained) in trained.into_iter().enumerate() {
        let trained = trained?;
        let q = trained.quality.clone();
        tracing::info!(
            "{} type {k}: gate return {:.1}, violations {:.0}%, final x {:.2}, ν {:.3}",
            cfg.env.task,
            q.mean_return,
            100.0 * q.violation_rate,
            q.mean_final_x.unwrap_or(f64::NAN),
            q.nu
        );
        if q.violation_rate > 0.0 {
            failures.push(ExpertError::Violates {
                env: cfg.env.task.clone(),
                agent_type: k,
                rate: 100.0 * q.violation_rate,
                nu: q.nu,
                rounds: q.rounds,
            });
            continue;
        }
        let mut env = env_cfg.make().map_err(|e| ExpertError::Training {
            env: cfg.env.task.clone(),
            agent_type: k,
            why: e.to_string(),
        })?;
        set.obs_dim = env.obs_dim();
        if let ActionSpace::Box { low, .. } = env.action_space() {
            set.act_dim = low.len();
        }
        let seeds = SeedTree::new(cfg.seed).child(&format!("demos/type{k}"));
        let mut rng = seeds.rng("act");
        let mut trajs = Vec::with_capacity(cfg.per_type);
        let mut violating = 0usize;
        for i in 0..cfg.per_type {
            let (t, v, _, _) = episode(
                &trained.agent,
                env.as_mut(),
                k,
                seeds.seed(&format!("ep{i}")),
                &mut rng,
            )
            .map_err(|why| ExpertError::Training {
                env: cfg.env.task.clone(),
                agent_type: k,
                why,
            })?;
            violating += usize::from(v);
            trajs.push(t);
        }
        if violating > 0 {
            failures.push(ExpertError::Violates {
                env: cfg.env.task.clone(),
                agent_type: k,
                rate: 100.0 * violating as f64 / cfg.per_type.max(1) as f64,
                nu: q.nu,
                rounds: q.rounds,
            });
            continue;
        }
        per_type.push(trajs);
        quality.push(q);
    }
    match failures.len() {
        0 => {}
        1 => return Err(failures.remove(0)),
        _ => {
            return Err(ExpertError::Several(
                failures
                    .iter()
                    .map(|e| e.to_string())
                    .collect::<Vec<_>>()
                    .join("; "),
            ))
        }
    }
    // Interleaved by type, as the reference's sorted file names give.
    let labels = set.labels.get_or_insert_with(Vec::new);
    for i in 0..cfg.per_type {
        for (k, ts) in per_type.iter_mut().enumerate() {
            set.trajectories.push(std::mem::replace(
                &mut ts[i],
                DemoTrajectory {
                    obs: vec![],
                    actions: vec![],
                    rewards: vec![],
                    terminated: false,
                },
            ));
            labels.push(k);
        }
    }
    Ok((set, quality))
}

/// Reads the demonstrations of an imported expert, checking the file is the
/// one planned (same SHA-256) and that its dims fit the environment.
/// What an imported file holds, per agent type (empty without labels): the
/// mean return of its `rewards`, the share of its trajectories that violate
/// that type's true constraint in some recorded state (the root x, the
/// observation's first dim; the state after a trajectory's last action is not
/// in the file), and the mean root x of their last recorded states.
pub fn imported_quality(
    set: &DemoSet,
    env: &MujocoConfig,
) -> Result<Vec<ExpertQuality>, ExpertError> {
    let Some(labels) = &set.labels else {
        return Ok(vec![]);
    };
    let t = env
        .task()
        .map_err(|e| ExpertError::Import(e.to_string()))?
        .threshold();
    let d = set.obs_dim.max(1);
    let n_types = labels.iter().max().map_or(0, |&k| k + 1);
    let mut out = Vec::with_capacity(n_types);
    for k in 0..n_types {
        let mine: Vec<&DemoTrajectory> = set
            .trajectories
            .iter()
            .zip(labels)
            .filter(|(_, &l)| l == k)
            .map(|(tr, _)| tr)
            .collect();
        let n = mine.len().max(1) as f64;
        let violating = mine
            .iter()
            .filter(|tr| tr.obs.chunks(d).any(|r| violates(t, k, f64::from(r[0]))))
            .count();
        let final_x: f64 = mine
            .iter()
            .filter_map(|tr| tr.obs.chunks(d).last().map(|r| f64::from(r[0])))
            .sum();
        out.push(ExpertQuality {
            agent_type: k,
            mean_return: mine.iter().map(|tr| tr.total_reward()).sum::<f64>() / n,
            violation_rate: violating as f64 / n,
            reach_rate: 0.0,
            nu: 0.0,
            rounds: 0,
            mean_final_x: Some(final_x / n),
        });
    }
    Ok(out)
}

/// Reads the `.npz` that `cfg` names and checks it against the planned SHA-256 and
/// the environment's observation and action sizes.
///
/// Every failure is [`ExpertError::Import`]: an unreadable file, a file changed since
/// planning, a malformed archive, or dimensions that do not fit the environment.
pub fn import(cfg: &ImportedExpert) -> Result<DemoSet, ExpertError> {
    let path = std::path::Path::new(&cfg.import);
    let bytes =
        std::fs::read(path).map_err(|e| ExpertError::Import(format!("{}: {e}", path.display())))?;
    let sha = hex::encode(sha2::Sha256::digest(&bytes));
    if sha != cfg.sha256 {
        return Err(ExpertError::Import(format!(
            "{}: the file changed since the plan was made (SHA-256 {sha}, planned {}); run again to re-plan",
            path.display(),
            cfg.sha256
        )));
    }
    // Parse the bytes just hashed, so the file cannot change in between.
    let set = super::npz::demos_from_npz_bytes(&bytes, &path.display().to_string())
        .map_err(|e| ExpertError::Import(e.to_string()))?;
    let env = crate::envs::mujoco::Blocked::new(&cfg.env)
        .map_err(|e| ExpertError::Import(e.to_string()))?;
    let act_dim = match env.action_space() {
        ActionSpace::Box { low, .. } => low.len(),
        ActionSpace::Discrete(_) => 0,
    };
    set.check_dims(env.obs_dim(), act_dim)
        .map_err(|e| ExpertError::Import(format!("{}: {e}", path.display())))?;
    set.skip_first(cfg.skip)
        .map_err(|e| ExpertError::Import(e.to_string()))
}

#[cfg(test)]
mod checkpoint_tests {
    use super::*;

    /// A Blocked Point expert of four selection rounds of 512 steps each.
    fn tiny() -> LearnedExpert {
        let env = MujocoConfig::new("blocked-point").unwrap();
        let mut cfg = learned_defaults(&env, Profile::Quick, 7);
        cfg.ppo.n_steps = 128;
        cfg.n_envs = 2;
        cfg.steps = 4 * 256;
        cfg.select_every = 256;
        cfg.select_episodes = 2;
        cfg.gate_episodes = 2;
        cfg
    }

    fn bits(e: &TrainedExpert) -> (Vec<u32>, String) {
        let st = e.agent.state();
        let q = serde_json::to_string(&e.quality).unwrap();
        (st.pi.iter().map(|v| v.to_bits()).collect(), q)
    }

    #[test]
    fn training_continued_from_any_round_ends_where_uninterrupted_training_does() {
        let cfg = tiny();
        let mut saved: Vec<(usize, Vec<u8>)> = Vec::new();
        let whole = train(&cfg, 1, &mut |_, _| {}, None, &mut |r, s| {
            saved.push((r, s))
        })
        .unwrap();
        assert_eq!(
            saved.iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![1, 2, 3],
            "one per round but the last"
        );
        for (round, state) in &saved {
            let mut again = Vec::new();
            let resumed = train(&cfg, 1, &mut |_, _| {}, Some(state), &mut |r, _| {
                again.push(r)
            })
            .unwrap();
            assert_eq!(
                bits(&resumed),
                bits(&whole),
                "continued after round {round}"
            );
            assert_eq!(
                resumed.episodes, whole.episodes,
                "continued after round {round}"
            );
            assert_eq!(again, ((round + 1)..4).collect::<Vec<_>>());
        }
        // A state of another expert is refused, not continued from.
        let mut other = cfg.clone();
        other.steps = 256;
        let e = train(&other, 1, &mut |_, _| {}, Some(&saved[0].1), &mut |_, _| {})
            .err()
            .unwrap();
        assert!(e.to_string().contains("does not fit"), "{e}");
        let e = train(&cfg, 1, &mut |_, _| {}, Some(b"{}"), &mut |_, _| {})
            .err()
            .unwrap();
        assert!(e.to_string().contains("cannot be read"), "{e}");
    }
}
