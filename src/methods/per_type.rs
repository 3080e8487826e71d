//! `per_type: true`, a diagnostic of the single-constraint methods on the
//! Gridworld: one constraint per true agent type, each learned by the method
//! from that type's demonstrations alone, and evaluated for that type only.
//!
//! The demonstrations are selected by their hidden labels, which a learner
//! never sees otherwise. The run says what the method achieves on one type's
//! data once the mixture is taken away: in the decomposition of a multi-modal
//! run's failure it stands between "identification" and "the single-type
//! constraint inference itself".

use super::engine::{self, bad_checkpoint, latest, Hooks, Shared};
use super::kit::loss::ConstraintLoss;
use super::kit::output::{json, ModelArtifact, TrajectoriesArtifact};
use super::single::{ConstraintMapArtifact, Fit, Fitted};
use super::{MethodError, RunContext, RunOutput};
use crate::envs::gridworld::GridMap;
use crate::experts::Trajectory;
use serde::{Deserialize, Serialize};

/// A per-type run's checkpoint: the fits of the types before the current
/// one, and the current fit's checkpoint as the engine wrote it (none
/// between two types).
#[derive(Deserialize)]
struct PerTypeState {
    done: Vec<Fitted>,
    current: Option<String>,
}

/// [`PerTypeState`] as written, borrowing what it holds.
#[derive(Serialize)]
struct SavedPerType<'a> {
    done: &'a [Fitted],
    current: Option<&'a str>,
}

/// One [`Fit`] per true type on that type's demonstrations, each from its own
/// seed subtree (`type{k}`); the metrics and evaluations of type k come from
/// fit k, and the artifacts hold one learned map, policy and φ per type.
pub fn run<L: ConstraintLoss>(
    ctx: &RunContext,
    map: &GridMap,
    loss: &L,
) -> Result<RunOutput, MethodError> {
    let labels = ctx
        .experts
        .labels_for_evaluation()
        .ok_or_else(|| MethodError::Other("`per_type` needs labelled demonstrations".into()))?;
    let n_types = map.n_types();
    let iterations = ctx.method.params.iterations;
    let mut out = RunOutput::default();
    let (mut cost, mut nu, mut agents, mut params) = (vec![], vec![], vec![], vec![]);
    let mut oracle = None;
    let mut state: PerTypeState = match ctx.resume {
        Some(b) => serde_json::from_slice(b).map_err(|e| bad_checkpoint(&e))?,
        None => PerTypeState {
            done: Vec::new(),
            current: None,
        },
    };
    if state.done.len() >= n_types {
        return Err(bad_checkpoint(
            &"it does not match this run's configuration",
        ));
    }
    let total = iterations * n_types as u32;
    for k in state.done.len()..n_types {
        let mine: Vec<&Trajectory> = ctx
            .experts
            .trajectories
            .iter()
            .zip(labels)
            .filter(|(_, &l)| l == k)
            .map(|(t, _)| t)
            .collect();
        if mine.is_empty() {
            return Err(MethodError::Other(format!(
                "`per_type`: agent type {k} has no demonstrations"
            )));
        }
        let done = k as u32 * iterations;
        let progress = |iter: u32, of: u32| (ctx.progress)(done + iter, of * n_types as u32);
        let seeds = ctx.seeds.child(&format!("type{k}"));
        let done_fits = &state.done;
        let checkpoint = move |iter: u32, bytes: Vec<u8>, metrics| {
            let current = String::from_utf8(bytes).map_err(|e| bad_checkpoint(&e))?;
            let bytes = serde_json::to_vec(&SavedPerType {
                done: done_fits,
                current: Some(&current),
            })
            .map_err(|e| bad_checkpoint(&e))?;
            (ctx.checkpoint)(done + iter, bytes, metrics);
            Ok(())
        };
        let current = state.current.take();
        let hooks = Hooks {
            progress: &progress,
            resume: current.as_deref().map(str::as_bytes),
            checkpoint: Box::new(checkpoint),
        };
        let phases = Fit::new(ctx, map, loss, &mine, &seeds, Some(k))?;
        let shared = Shared::new(&seeds, mine.len(), 1, n_types);
        let f = engine::run(ctx, phases, shared, iterations, hooks)?;
        state.done.push(f);
        let at = done + iterations;
        if at < total {
            // Between two types: the finished fits, and none under way.
            let bytes = serde_json::to_vec(&SavedPerType {
                done: &state.done,
                current: None,
            })
            .map_err(|e| bad_checkpoint(&e))?;
            let last = state.done.last().map(|f| latest(&f.metrics, iterations));
            (ctx.checkpoint)(at, bytes, last.unwrap_or_default());
        }
    }
    for f in state.done {
        out.metrics.extend(f.metrics);
        out.evaluations.extend(f.evaluations);
        oracle = oracle.or(f.oracle);
        cost.push(f.cost);
        nu.push(f.nu);
        agents.push(f.trajectories);
        params.push(ModelArtifact {
            spec: f.spec,
            params: f.params,
        });
    }
    out.artifacts.push(json(
        "constraint_map",
        "constraint_map",
        &ConstraintMapArtifact {
            rows: map.rows,
            cols: map.cols,
            cost,
            nu,
            agent_for_type: (0..n_types).map(Some).collect(),
            map,
            oracle,
        },
    )?);
    out.artifacts.push(json(
        "trajectories",
        "trajectories",
        &TrajectoriesArtifact { agents },
    )?);
    out.artifacts.push(json("phi", "model_weights", &params)?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use crate::spec::Spec;
    use std::path::Path;

    fn plan(methods: &str, env: &str) -> Result<crate::plan::Plan, String> {
        let text = format!("name: t\nseeds: [1]\nenvironments:\n  - {env}\nmethods: {methods}\n");
        let spec = Spec::parse(Path::new("t.yaml"), text).map_err(|e| e.to_string())?;
        crate::plan::expand(&spec).map_err(|e| e.to_string())
    }

    #[test]
    fn per_type_is_a_key_of_the_single_constraint_methods_on_the_gridworld() {
        let grid = "gridworld: {setting: 1}";
        let base = plan("[meicrl]", grid).unwrap();
        // Off, schema 1 left the key out of the config.
        let params = |p: &crate::plan::Plan| {
            crate::ids::schema1::serialising(|| {
                serde_json::to_string(&p.runs[0].config.method.params).unwrap()
            })
        };
        assert!(!params(&base).contains("per_type"));
        for m in ["meicrl", "b2cl"] {
            let p = plan(&format!("[{{method: {m}, per_type: true}}]"), grid).unwrap();
            assert!(p.runs[0].config.method.params.per_type, "{m}");
            assert!(params(&p).contains("\"per_type\":true"));
        }
        let on = plan("[{method: meicrl, per_type: true}]", grid).unwrap();
        assert_ne!(base.runs[0].config.id(), on.runs[0].config.id());
        let e = plan("[{method: mmicrl, per_type: true}]", grid).unwrap_err();
        assert!(e.contains("per_type"), "{e}");
        let mujoco = "mujoco: {task: blocked-half-cheetah}";
        let e = plan("[{method: meicrl, per_type: true}]", mujoco).unwrap_err();
        assert!(e.contains("`per_type` does not apply"), "{e}");
    }
}
