//! Imported demonstrations, checked when the plan is made: a bad file is bad
//! input (exit 2, located at the spec's `demos:` key) rather than the failure
//! of every run that uses it, and what a file does not say about itself
//! (arrays it carries that the layout does not read, dims it leaves constant
//! where the environment's vary) is said as a warning before anything runs.

use crate::envs::mujoco::{Blocked, MujocoConfig};
use crate::envs::{Action, ActionSpace, EnvConfig, Environment};
use crate::experts::continuous::ImportedExpert;
use crate::experts::demos::DemoSet;
use crate::spec::{Spec, SpecError};
use rand::Rng as _;
use serde_saphyr::Spanned;
use sha2::{Digest, Sha256};

/// What the plan needs of an imported file.
pub struct Imported {
    pub experts: ImportedExpert,
    /// The file carries `agent_type` labels.
    pub labelled: bool,
}

/// Reads and checks the file a `demos:` key names (relative to the spec).
pub fn import(
    spec: &Spec,
    d: &Spanned<String>,
    skip: Option<&Spanned<usize>>,
    env: &MujocoConfig,
) -> Result<Imported, SpecError> {
    let at = |msg: String, expected: &str| spec.error_at(&d.referenced, msg, expected);
    let base = spec.path.parent().unwrap_or(std::path::Path::new("."));
    let path = base.join(&d.value);
    let file = path.display().to_string();
    let bytes = std::fs::read(&path).map_err(|e| {
        at(
            format!("cannot read demonstrations {file}: {e}"),
            "a path to a D4RL-style .npz, relative to the spec file",
        )
    })?;
    let read = crate::experts::npz::read_demos(&bytes, &file).map_err(|e| {
        at(
            format!("demonstrations {e}"),
            "a D4RL-style .npz (see docs/mujoco.md, importing demonstrations)",
        )
    })?;
    if !read.skipped.is_empty() {
        tracing::warn!(
            "demonstrations {file}: skipping array(s) the D4RL layout does not read: {}",
            read.skipped.join(", ")
        );
    }
    let blocked = Blocked::new(env).map_err(|e| at(e.to_string(), "a MuJoCo task"))?;
    let act_dim = match blocked.action_space() {
        ActionSpace::Box { low, .. } => low.len(),
        ActionSpace::Discrete(_) => 0,
    };
    read.set
        .check_dims(blocked.obs_dim(), act_dim)
        .map_err(|e| {
            at(
                format!("demonstrations {file}: {e}"),
                &format!(
                    "observations [N, {}] and actions [N, {act_dim}], as `{}` steps",
                    blocked.obs_dim(),
                    env.task
                ),
            )
        })?;
    warn_constant_dims(&file, &read.set, env, blocked);
    check_labels(&read.set, env)
        .map_err(|(msg, expected)| at(format!("demonstrations {file}: {msg}"), &expected))?;
    let n_skip = skip.map_or(0, |k| k.value);
    let left = read.set.skip_first(n_skip).map_err(|e| {
        let expected = "fewer trajectories skipped than each agent type has in the file";
        match skip {
            Some(k) => spec.error_at(&k.referenced, e.to_string(), expected),
            None => at(e.to_string(), expected),
        }
    })?;
    check_enough(spec, &left, n_skip, env)
        .map_err(|(msg, expected)| at(format!("demonstrations {file}: {msg}"), &expected))?;
    Ok(Imported {
        labelled: read.set.labels.is_some(),
        experts: ImportedExpert {
            env: env.clone(),
            import: file,
            sha256: hex::encode(Sha256::digest(&bytes)),
            skip: n_skip,
        },
    })
}

/// The learners' selection (`expert_rollouts`, split equally over the agent
/// types where the file has labels) must fit in what the file holds after
/// `demos_skip`: otherwise every run would fail when it starts.
fn check_enough(
    spec: &Spec,
    set: &DemoSet,
    skip: usize,
    env: &MujocoConfig,
) -> Result<(), (String, String)> {
    let whole = EnvConfig::Mujoco(env.clone());
    let Ok(n) = super::expand::expert_rollouts_for(&spec.file, &whole) else {
        return Ok(());
    };
    let taken = match set.labels {
        Some(_) => set.take_balanced(n).map(|_| ()),
        None => set.take_first(n).map(|_| ()),
    };
    taken.map_err(|e| {
        (
            e.to_string(),
            format!(
                "at least {n} trajectories in the file{} (`expert_rollouts` sets how many are taken)",
                if skip > 0 { " after `demos_skip`" } else { "" }
            ),
        )
    })
}

/// The labels, where present, must name every agent type of the environment.
fn check_labels(set: &DemoSet, env: &MujocoConfig) -> Result<(), (String, String)> {
    let Some(labels) = &set.labels else {
        return Ok(());
    };
    let found: std::collections::BTreeSet<usize> = labels.iter().copied().collect();
    let whole = EnvConfig::Mujoco(env.clone());
    let want = whole.n_types();
    if found == (0..want).collect() {
        return Ok(());
    }
    let list: Vec<String> = found.iter().map(|k| k.to_string()).collect();
    Err((
        format!(
            "their agent_type labels are {{{}}}, but `{}` has {want} agent types",
            list.join(", "),
            whole.label()
        ),
        format!(
            "agent_type labels 0 to {}, each on at least one trajectory (or no agent_type array)",
            want - 1
        ),
    ))
}

/// Steps of the environment's own probe (random actions from its reset).
const PROBE_STEPS: usize = 300;

/// Warns about the observation dims that are constant in the file but vary
/// in the environment: a learner's nominal data then differ from the
/// experts' in a dim that says nothing about the constraint (Ant's contact
/// forces, which the reference's MuJoCo 2.x left at 0, are the known case).
fn warn_constant_dims(file: &str, set: &DemoSet, env: &MujocoConfig, blocked: Blocked) {
    let constant = constant_dims(set);
    if constant.is_empty() {
        return;
    }
    let varying = varying_dims(blocked, set.obs_dim);
    let both: Vec<usize> = constant.into_iter().filter(|&j| varying[j]).collect();
    if both.is_empty() {
        return;
    }
    let contact = env
        .task()
        .ok()
        .and_then(|t| t.contact_start())
        .filter(|&s| env.contact_forces && both.iter().any(|&j| j >= s));
    let hint = match contact {
        Some(s) => format!(
            "dims from {s} on are `{}`'s contact forces, which the file leaves constant: `contact_forces: false` in the environment entry matches the file",
            env.task
        ),
        None => "the learners' nominal data will differ from the experts' there for a reason unrelated to any constraint".into(),
    };
    tracing::warn!(
        "demonstrations {file}: observation dim(s) {} are constant in the file but vary in `{}`'s own steps; {hint}",
        spans(&both),
        env.task
    );
}

/// The observation dims that take one value over every step of the set.
fn constant_dims(set: &DemoSet) -> Vec<usize> {
    let d = set.obs_dim;
    let mut first: Option<Vec<f32>> = None;
    let mut same = vec![true; d];
    for t in &set.trajectories {
        for row in t.obs.chunks(d.max(1)) {
            let f = first.get_or_insert_with(|| row.to_vec());
            for ((s, &v), &f0) in same.iter_mut().zip(row).zip(f.iter()) {
                *s &= v == f0;
            }
        }
    }
    (0..d).filter(|&j| same[j]).collect()
}

/// Which observation dims change over a short seeded random-action probe of
/// the environment (deterministic: the same every plan).
fn varying_dims(mut env: Blocked, d: usize) -> Vec<bool> {
    let (low, high) = match env.action_space() {
        ActionSpace::Box { low, high } => (low, high),
        ActionSpace::Discrete(_) => return vec![false; d],
    };
    let mut rng = crate::seed::SeedTree::new(0).rng("demos/probe");
    let first = env.reset(0);
    let mut varies = vec![false; d];
    for step in 0..PROBE_STEPS {
        let a: Vec<f64> = low
            .iter()
            .zip(&high)
            .map(|(&l, &h)| rng.gen_range(l..=h))
            .collect();
        let s = env.step(&Action::Continuous(a));
        for ((v, &x), &x0) in varies.iter_mut().zip(&s.obs).zip(&first) {
            *v |= x != x0;
        }
        if s.done {
            env.reset(step as u64 + 1);
        }
    }
    varies
}

/// `[1, 2, 3, 7]` as `1-3, 7`.
fn spans(dims: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < dims.len() {
        let mut j = i;
        while j + 1 < dims.len() && dims[j + 1] == dims[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            dims[i].to_string()
        } else {
            format!("{}-{}", dims[i], dims[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experts::demos::DemoTrajectory;

    #[test]
    fn spans_fold_runs() {
        assert_eq!(spans(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
        assert_eq!(spans(&[4]), "4");
        assert_eq!(spans(&[]), "");
    }

    #[test]
    fn constant_dims_are_those_with_one_value_in_every_step() {
        let t = |obs: Vec<f32>| DemoTrajectory {
            obs,
            actions: vec![0.0; 2],
            rewards: vec![0.0; 2],
            terminated: false,
        };
        let set = DemoSet {
            obs_dim: 3,
            act_dim: 1,
            trajectories: vec![
                t(vec![1.0, 0.0, 5.0, 2.0, 0.0, 5.0]),
                t(vec![1.0, 0.0, 5.0, 1.0, 0.0, 4.0]),
            ],
            labels: None,
            source: "x".into(),
        };
        assert_eq!(constant_dims(&set), [1]);
    }

    #[test]
    fn the_ant_probe_sees_its_contact_forces_vary_and_not_without_them() {
        let mut on = MujocoConfig::new("blocked-ant").unwrap();
        on.horizon = 1000;
        let start = on.task().unwrap().contact_start().unwrap();
        let d = Blocked::new(&on).unwrap().obs_dim();
        let varies = varying_dims(Blocked::new(&on).unwrap(), d);
        assert!(varies[0], "the root x moves");
        assert!(
            varies[start..].iter().any(|&v| v),
            "some contact force changes"
        );
        let mut off = on.clone();
        off.contact_forces = false;
        let varies = varying_dims(Blocked::new(&off).unwrap(), d);
        assert!(varies[start..].iter().all(|&v| !v), "zeros stay zeros");
    }
}
