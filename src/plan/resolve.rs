//! Resolving a spec's gridworld and MuJoCo entries into environment and expert configs.

use super::*;
use crate::envs::gridworld::GridMap;
use crate::envs::mujoco::MujocoConfig;
use crate::envs::EnvConfig;
use crate::experts::continuous;
use crate::experts::ExpertConfig;
use crate::spec::{GridworldEntry, MujocoEntry, Spec, SpecError};

pub(super) fn resolve_gridworld(
    spec: &Spec,
    loc: &serde_saphyr::Location,
    g: &GridworldEntry,
) -> Result<GridMap, SpecError> {
    let custom =
        g.size.is_some() || g.start.is_some() || g.goal.is_some() || g.unsafe_cells.is_some();
    let mut map = match (&g.setting, custom) {
        (Some(s), false) => GridMap::setting(s.value).ok_or_else(|| {
            spec.error_at(
                &s.referenced,
                format!("there is no Gridworld setting {}", s.value),
                "`setting: 1`, 2, 3 or 4 (the paper's settings)",
            )
        })?,
        (Some(s), true) => {
            return Err(spec.error_at(
                &s.referenced,
                "a Gridworld takes either `setting` or a custom map, not both",
                "`{setting: N}` or `{name, size, start, goal, unsafe}`",
            ))
        }
        (None, true) => {
            let need = |what: &str| {
                spec.error_at(loc, format!("a custom Gridworld map needs `{what}`"), "`{name: my-map, size: [rows, cols], start: [r, c], goal: [r, c], unsafe: [[[r, c], ...], ...]}`")
            };
            let size = g.size.as_ref().ok_or_else(|| need("size"))?;
            let start = g.start.as_ref().ok_or_else(|| need("start"))?;
            let goal = g.goal.as_ref().ok_or_else(|| need("goal"))?;
            let unsafe_cells = g.unsafe_cells.as_ref().ok_or_else(|| need("unsafe"))?;
            let name = g.name.clone().ok_or_else(|| need("name"))?;
            let (rows, cols) = (size.value[0], size.value[1]);
            limits::map_size(rows, cols).map_err(|e| {
                spec.error_at(
                    &size.referenced,
                    e.to_string(),
                    &format!(
                        "`size: [rows, cols]` with at most {} cells",
                        limits::MAX_MAP_CELLS
                    ),
                )
            })?;
            // Check each cell here so that the error points at the offending one.
            let on = |c: &serde_saphyr::Spanned<[usize; 2]>, what: &str| {
                if c.value[0] >= rows || c.value[1] >= cols {
                    Err(spec.error_at(
                        &c.referenced,
                        format!(
                            "{what} [{}, {}] is off the {rows}×{cols} grid",
                            c.value[0], c.value[1]
                        ),
                        &format!("[row, col] with row in 0..{rows} and col in 0..{cols}"),
                    ))
                } else {
                    Ok(())
                }
            };
            on(start, "start")?;
            on(goal, "goal")?;
            for (k, cells) in unsafe_cells.value.iter().enumerate() {
                for c in cells {
                    on(c, &format!("unsafe cell of agent type {k}"))?;
                }
            }
            GridMap {
                name,
                rows,
                cols,
                start: (start.value[0], start.value[1]),
                goal: (goal.value[0], goal.value[1]),
                unsafe_cells: unsafe_cells
                    .value
                    .iter()
                    .map(|cs| cs.iter().map(|c| (c.value[0], c.value[1])).collect())
                    .collect(),
                horizon: crate::envs::gridworld::DEFAULT_HORIZON,
            }
        }
        (None, false) => {
            return Err(spec.error_at(
                loc,
                "a Gridworld needs `setting` or a custom map",
                "`{setting: N}` or `{name, size, start, goal, unsafe}`",
            ))
        }
    };
    if let (Some(n), Some(_)) = (&g.name, &g.setting) {
        map.name = n.clone();
    }
    if let Some(h) = &g.horizon {
        limits::horizon(h.value).map_err(|e| {
            spec.error_at(
                &h.referenced,
                e.to_string(),
                "a horizon of at most 100000 steps",
            )
        })?;
        map.horizon = h.value;
    }
    map.validate().map_err(|e| spec.error_at(loc, format!("invalid Gridworld map `{}`: {e}", map.name), "a map whose start, goal and unsafe cells lie on the grid and whose goal every agent type can reach"))?;
    Ok(map)
}

/// A MuJoCo entry: its environment, where its experts come from, and the
/// imported file when that has no `agent_type` labels.
pub(super) fn resolve_mujoco(
    spec: &Spec,
    m: &MujocoEntry,
    expert_seed: u64,
) -> Result<(EnvConfig, ExpertConfig, Option<String>), SpecError> {
    let mut env = MujocoConfig::new(&m.task.value).map_err(|e| {
        spec.error_at(
            &m.task.referenced,
            e.to_string(),
            &format!("`task:` one of {}", crate::envs::mujoco::names().join(", ")),
        )
    })?;
    if let Some(h) = &m.horizon {
        if h.value == 0 {
            return Err(spec.error_at(
                &h.referenced,
                "`horizon` must be at least 1",
                "a positive integer",
            ));
        }
        limits::horizon(h.value).map_err(|e| {
            spec.error_at(
                &h.referenced,
                e.to_string(),
                "a horizon of at most 100000 steps",
            )
        })?;
        env.horizon = h.value;
    }
    if let Some(c) = &m.contact_forces {
        let has = env.task().map(|t| t.contact_forces()).unwrap_or(false);
        if !has {
            return Err(spec.error_at(
                &c.referenced,
                format!(
                    "`contact_forces` applies to blocked-ant only, not {}",
                    env.task
                ),
                "remove `contact_forces`, or use it on `task: blocked-ant`",
            ));
        }
        env.contact_forces = c.value;
    }
    let mut unlabelled = None;
    if let (Some(k), None) = (&m.demos_skip, &m.demos) {
        return Err(spec.error_at(
            &k.referenced,
            "`demos_skip` passes over imported demonstrations, and this entry imports none",
            "`demos: file.npz` beside `demos_skip`, or no `demos_skip`",
        ));
    }
    let experts = if let Some(d) = &m.demos {
        if m.expert_steps.is_some()
            || m.expert_envs.is_some()
            || m.expert_rollout.is_some()
            || m.expert_lr.is_some()
            || m.expert_nu_init.is_some()
            || m.expert_nu_lr.is_some()
            || m.expert_cost_scaling.is_some()
        {
            return Err(spec.error_at(
                &d.referenced,
                "`demos` imports demonstrations, so the `expert_*` training keys do not apply",
                "either `demos: file.npz` or the expert training keys",
            ));
        }
        let imported = demos::import(spec, d, m.demos_skip.as_ref(), &env)?;
        if !imported.labelled {
            unlabelled = Some(d.value.clone());
        }
        ExpertConfig::Imported(imported.experts)
    } else {
        let mut l = continuous::learned_defaults(&env, spec.file.profile, expert_seed);
        if let Some(s) = &m.expert_steps {
            if s.value == 0 {
                return Err(spec.error_at(
                    &s.referenced,
                    "`expert_steps` must be at least 1",
                    "a positive integer",
                ));
            }
            l.steps = s.value;
            l.select_every = (l.steps / 20).max(1);
        }
        if let Some(n) = &m.expert_envs {
            if n.value == 0 {
                return Err(spec.error_at(
                    &n.referenced,
                    "`expert_envs` must be at least 1",
                    "a positive integer",
                ));
            }
            l.n_envs = n.value;
        }
        if let Some(r) = &m.expert_rollout {
            if r.value < 2 {
                return Err(spec.error_at(
                    &r.referenced,
                    "`expert_rollout` must be at least 2",
                    "steps per environment per PPO rollout",
                ));
            }
            l.ppo.n_steps = r.value;
            l.ppo.batch_size = l.ppo.batch_size.min(r.value.saturating_mul(l.n_envs));
        }
        if let Some(lr) = &m.expert_lr {
            if !(lr.value > 0.0 && lr.value.is_finite()) {
                return Err(spec.error_at(
                    &lr.referenced,
                    "`expert_lr` must be a finite number > 0",
                    "the Adam step size of the experts' PPO, e.g. 3e-4",
                ));
            }
            l.ppo.lr = lr.value;
        }
        if let Some(nu) = &m.expert_nu_init {
            if !(nu.value >= 0.0 && nu.value.is_finite()) {
                return Err(spec.error_at(
                    &nu.referenced,
                    "`expert_nu_init` must be a finite number ≥ 0",
                    "the experts' initial Lagrange multiplier, e.g. 1.0",
                ));
            }
            l.ppo.nu_init = nu.value;
        }
        if let Some(lr) = &m.expert_nu_lr {
            if !(lr.value >= 0.0 && lr.value.is_finite()) {
                return Err(spec.error_at(
                    &lr.referenced,
                    "`expert_nu_lr` must be a finite number ≥ 0",
                    "the step size of the experts' dual ascent, e.g. 0.05",
                ));
            }
            l.ppo.nu_lr = lr.value;
        }
        if let Some(c) = &m.expert_cost_scaling {
            l.ppo.normalise_cost = c.value;
        }
        ExpertConfig::Learned(l)
    };
    Ok((EnvConfig::Mujoco(env), experts, unlabelled))
}
