//! Expanding a spec into its runs: environments × method variants × seeds, with every check that points into the spec.

use super::*;
use crate::envs::EnvConfig;
use crate::experts::ExpertConfig;
use crate::methods::kit::mujoco_defaults::Task;
use crate::methods::{self, MethodConfig};
use crate::methods::{MethodParams, ParamError};
use crate::spec::{EnvEntry, Spec, SpecError};
use crate::spec::{MethodEntry, SpecFile};
use serde_saphyr::Spanned;

/// One resolved environment: its config, its experts, the demonstrations
/// file when they carry no agent types, and the expert trajectories the
/// learners get.
type ResolvedEnv = (EnvConfig, ExpertConfig, Option<String>, usize);

/// One method variant of the spec: its entry, its method and its label.
type Variant<'s> = (
    &'s Spanned<MethodEntry>,
    &'static dyn methods::Method,
    String,
);

/// Resolves a spec into its plan. Errors point into the spec file.
pub fn expand(spec: &Spec) -> Result<Plan, SpecError> {
    let f = &spec.file;
    let eval_episodes = eval_episodes(spec)?;
    let envs = environments(spec)?;
    check_overrides(spec)?;
    let variants = variants(spec)?;
    let mut runs = Vec::new();
    for (env, experts, unlabelled, expert_rollouts) in &envs {
        for (me, m, label) in &variants {
            let params = variant_params(spec, env, experts, unlabelled, me, *m, label)?;
            for &seed in &f.seeds.value {
                let config = RunConfig {
                    schema: CONFIG_SCHEMA,
                    env: env.clone(),
                    method: MethodConfig {
                        name: m.name().to_string(),
                        label: label.clone(),
                        params: params.clone(),
                    },
                    seed,
                    experts: experts.clone(),
                    expert_rollouts: *expert_rollouts,
                    eval: EvalConfig {
                        episodes_per_type: eval_episodes,
                        deterministic: true,
                    },
                };
                runs.push(PlannedRun {
                    id: config.id(),
                    env: env.label().to_string(),
                    method: label.clone(),
                    seed,
                    config,
                });
            }
        }
    }
    Ok(Plan {
        experiment: f.name.value.clone(),
        spec_hash: hash_text(&spec.text),
        runs,
    })
}

/// The spec's count of expert trajectories for every environment, else each
/// environment's own default: the reference config's on MuJoCo (HC 10, the
/// others 50).
pub(super) fn expert_rollouts_for(f: &SpecFile, env: &EnvConfig) -> Result<usize, ParamError> {
    Ok(match (&f.expert_rollouts, env) {
        (Some(s), _) => s.value,
        (None, EnvConfig::Gridworld(_)) => DEFAULT_EXPERT_ROLLOUTS,
        (None, EnvConfig::Mujoco(_) | EnvConfig::Driving(_)) => {
            crate::methods::continuous::reference_expert_rollouts(Task::of(env)?)
        }
    })
}

/// The evaluation episodes per agent type, checked against the limits.
fn eval_episodes(spec: &Spec) -> Result<usize, SpecError> {
    let f = &spec.file;
    let eval_episodes = f
        .eval_episodes
        .as_ref()
        .map(|s| s.value)
        .unwrap_or(DEFAULT_EVAL_EPISODES);
    if let Some(e) = f.eval_episodes.as_ref().filter(|e| e.value == 0) {
        return Err(spec.error_at(
            &e.referenced,
            "`eval_episodes` must be at least 1",
            "a positive integer",
        ));
    }
    if let Some(e) = f
        .eval_episodes
        .as_ref()
        .filter(|e| e.value > limits::MAX_EPISODES)
    {
        return Err(spec.error_at(
            &e.referenced,
            format!(
                "`eval_episodes` is {}, above the limit of {} (see docs/failure-modes.md, resource limits)",
                e.value,
                limits::MAX_EPISODES
            ),
            "a positive integer of at most 100000",
        ));
    }
    Ok(eval_episodes)
}

/// Every environment of the spec, resolved, with its experts; names must be
/// distinct and the expert count within range.
fn environments(spec: &Spec) -> Result<Vec<ResolvedEnv>, SpecError> {
    let f = &spec.file;
    let mut envs = Vec::new();
    let mut names = std::collections::BTreeSet::new();
    let expert_seed = f.expert_seed.unwrap_or(DEFAULT_EXPERT_SEED);
    for e in &f.environments.value {
        let (env, experts, unlabelled) = match &e.value {
            EnvEntry::Gridworld(g) => {
                let env = EnvConfig::Gridworld(resolve_gridworld(spec, &e.referenced, g)?);
                let mut x = ExpertConfig::for_env(env.clone(), expert_seed);
                if let (Some(gm), ExpertConfig::Exact(ex)) = (&g.expert_gamma, &mut x) {
                    if !(gm.value > 0.0 && gm.value < 1.0) {
                        return Err(spec.error_at(
                            &gm.referenced,
                            format!("`expert_gamma` is {}, outside (0, 1)", gm.value),
                            "a discount in (0, 1), e.g. 0.95",
                        ));
                    }
                    ex.gamma = gm.value;
                }
                (env, x, None)
            }
            EnvEntry::Mujoco(m) => resolve_mujoco(spec, m, expert_seed)?,
            EnvEntry::Driving(d) => {
                let (env, x) = driving::resolve(spec, d)?;
                (env, x, None)
            }
        };
        if !names.insert(env.label().to_string()) {
            return Err(spec.error_at(
                &e.referenced,
                format!("environment `{}` appears twice", env.label()),
                "distinct environments (give a custom map its own `name`)",
            ));
        }
        if let Some(r) = &f.expert_rollouts {
            let per = r.value.div_ceil(env.n_types());
            if r.value == 0 || per > 70 {
                return Err(spec.error_at(
                    &r.referenced,
                    format!(
                        "`expert_rollouts: {}` is out of range for `{}`",
                        r.value,
                        env.label()
                    ),
                    &format!(
                        "between 1 and {} (70 generated per agent type)",
                        70 * env.n_types()
                    ),
                ));
            }
        }
        let rollouts = expert_rollouts_for(f, &env).map_err(|err| {
            spec.error_at(
                &e.referenced,
                format!("environment `{}`: {err}", env.label()),
                "a task with presets",
            )
        })?;
        envs.push((env, experts, unlabelled, rollouts));
    }
    Ok(envs)
}

/// Every `overrides` entry names a known method and only keys it takes.
fn check_overrides(spec: &Spec) -> Result<(), SpecError> {
    let f = &spec.file;
    for (name, o) in &f.overrides {
        let Some(m) = methods::lookup(name) else {
            return Err(spec.error_at(
                &o.referenced,
                format!("`overrides` names unknown method `{name}`"),
                &format!("one of {}", methods::names().join(", ")),
            ));
        };
        check_keys(
            spec,
            &o.referenced,
            m,
            &o.value,
            &format!("overrides.{name}"),
        )?;
    }
    Ok(())
}

/// The spec's method variants, each with its method and a distinct label.
fn variants(spec: &Spec) -> Result<Vec<Variant<'_>>, SpecError> {
    let f = &spec.file;
    let mut labels = std::collections::BTreeSet::new();
    let mut variants = Vec::new();
    for me in &f.methods.value {
        let entry = &me.value;
        let Some(m) = methods::lookup(&entry.method) else {
            return Err(spec.error_at(
                &me.referenced,
                format!("unknown method `{}`", entry.method),
                &format!("one of {}", methods::names().join(", ")),
            ));
        };
        check_keys(spec, &me.referenced, m, &entry.params, &entry.method)?;
        let label = entry.label.clone().unwrap_or_else(|| entry.method.clone());
        if !labels.insert(label.clone()) {
            return Err(spec.error_at(
                &me.referenced,
                format!("method label `{label}` appears twice"),
                "distinct labels (give a variant its own `label:`)",
            ));
        }
        variants.push((me, m, label));
    }
    Ok(variants)
}

/// A variant's parameters on one environment: the method's defaults, then the
/// spec's overrides and the variant's own keys, validated and checked against
/// the limits and what the environment and its demonstrations provide.
fn variant_params(
    spec: &Spec,
    env: &EnvConfig,
    experts: &ExpertConfig,
    unlabelled: &Option<String>,
    me: &Spanned<MethodEntry>,
    m: &'static dyn methods::Method,
    label: &str,
) -> Result<MethodParams, SpecError> {
    let f = &spec.file;
    let located = |loc: &serde_saphyr::Location, e: ParamError| {
        spec.error_at(
            loc,
            format!("method `{label}` on `{}`: {e}", env.label()),
            "see docs/spec.md, method parameters",
        )
    };
    let mut params = m
        .defaults(f.profile, env)
        .map_err(|e| located(&me.referenced, e))?;
    if let Some(o) = f.overrides.get(m.name()) {
        params
            .apply(&o.value)
            .map_err(|e| located(&o.referenced, e))?;
    }
    params
        .apply(&me.value.params)
        .map_err(|e| located(&me.referenced, e))?;
    params.validate().map_err(|e| {
        spec.error_at(
            &me.referenced,
            format!("method `{label}`: {e}"),
            "see docs/spec.md, method parameters",
        )
    })?;
    limits::run(&params, experts).map_err(|e| {
        spec.error_at(
            &me.referenced,
            format!("method `{label}` on `{}`: {e}", env.label()),
            "sizes within the resource limits of docs/failure-modes.md",
        )
    })?;
    // Only Ant has contact forces, and only real ones can be left out.
    if let (Some(c), EnvConfig::Mujoco(mc)) = (&params.continuous, env) {
        let real = mc.contact_forces && mc.task().is_ok_and(|t| t.contact_forces());
        if c.identifier_inputs.needs_contact_forces() && !real {
            return Err(spec.error_at(
                    &me.referenced,
                    format!(
                        "method `{label}` on `{}`: `identifier_inputs: {}` needs real contact forces (blocked-ant without `contact_forces: false`)",
                        env.label(),
                        c.identifier_inputs.name()
                    ),
                    "`identifier_inputs: all`, or the key on `task: blocked-ant`",
                ));
        }
    }
    // The two diagnostics read the true types, which such a file lacks.
    if let (Some(file), Some(mp)) = (unlabelled, &params.multi) {
        for (key, set) in [
            ("known_types", mp.known_types),
            ("mislabel", mp.mislabel > 0.0),
        ] {
            if set {
                return Err(spec.error_at(
                        &me.referenced,
                        format!(
                            "method `{label}` on `{}`: `{key}` needs the true agent types, and demonstrations {file} have no `agent_type` array",
                            env.label()
                        ),
                        "demonstrations with an agent_type array, or the method without the key",
                    ));
            }
        }
    }
    // The multi-modal loop samples nominal trajectories alternating
    // codes, so every agent type needs at least one.
    if params.multi.is_some() && params.sample_rollouts < env.n_types() {
        return Err(spec.error_at(
                &me.referenced,
                format!(
                    "method `{label}`: `sample_rollouts` ({}) is below the number of agent types of `{}` ({})",
                    params.sample_rollouts,
                    env.label(),
                    env.n_types()
                ),
                "`sample_rollouts` at least the number of agent types",
            ));
    }
    Ok(params)
}

pub(super) fn check_keys(
    spec: &Spec,
    loc: &serde_saphyr::Location,
    m: &dyn methods::Method,
    p: &crate::spec::ParamsPatch,
    what: &str,
) -> Result<(), SpecError> {
    for k in p.keys() {
        if k == "method" || k == "label" {
            if what.starts_with("overrides.") {
                return Err(spec.error_at(
                    loc,
                    format!("`{what}` cannot set `{k}`"),
                    "method parameters only",
                ));
            }
            continue;
        }
        if !m.accepts().contains(&k) {
            return Err(spec.error_at(
                loc,
                format!("method `{}` does not take `{k}`", m.name()),
                &format!("one of {}", m.accepts().join(", ")),
            ));
        }
    }
    Ok(())
}
