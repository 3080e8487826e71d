//! `per_type: true`, a diagnostic of the single-constraint methods on the
//! Gridworld: one constraint per true agent type, each learned by the method
//! from that type's demonstrations alone, and evaluated for that type only.
//!
//! The demonstrations are selected by their hidden labels, which a learner
//! never sees otherwise. The run says what the method achieves on one type's
//! data once the mixture is taken away: in the decomposition of a multi-modal
//! run's failure it stands between "identification" and "the single-type
//! constraint inference itself".

use super::kit::loss::ConstraintLoss;
use super::kit::output::{json, ModelArtifact, TrajectoriesArtifact};
use super::single::{fit, ConstraintMapArtifact};
use super::{MethodError, RunContext, RunOutput};
use crate::envs::gridworld::GridMap;
use crate::experts::Trajectory;

/// One [`fit`] per true type on that type's demonstrations, each from its own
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
    for k in 0..n_types {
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
        let f = fit(ctx, map, loss, &mine, &seeds, Some(k), &progress)?;
        out.metrics.extend(f.out.metrics);
        out.evaluations.extend(f.out.evaluations);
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
        // Off, the key is absent from the config, so older run ids stand.
        let params =
            |p: &crate::plan::Plan| serde_json::to_string(&p.runs[0].config.method.params).unwrap();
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
