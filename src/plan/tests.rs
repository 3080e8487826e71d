//! Tests of plan expansion: defaults, ids, and the errors that point into the spec.

use super::*;
use crate::envs::EnvConfig;
use crate::experts::continuous;
use crate::experts::ExpertConfig;
use crate::spec::{Spec, SpecError};
use std::path::Path;

fn plan(t: &str) -> Result<Plan, SpecError> {
    expand(&Spec::parse(Path::new("s.yaml"), t.to_string())?)
}

/// `spec` does not plan, with `want` in the message.
fn refused(spec: &str, want: &str) {
    let e = plan(spec).unwrap_err().to_string();
    assert!(e.contains(want), "{e}");
}

const BASE: &str = "name: t\nseeds: [1, 2]\nenvironments:\n  - gridworld: {setting: 1}\n  - gridworld: {setting: 4}\nmethods: [b2cl, meicrl]\n";

#[test]
fn expansion_is_the_cross_product_with_stable_ids() {
    let p = plan(BASE).unwrap();
    assert_eq!(p.runs.len(), 2 * 2 * 2);
    let ids: std::collections::BTreeSet<_> = p.runs.iter().map(|r| r.id.clone()).collect();
    assert_eq!(ids.len(), 8);
    assert_eq!(plan(BASE).unwrap().runs[0].id, p.runs[0].id);
    // The id does not depend on the experiment's name: same run, same id.
    assert_eq!(
        plan(&BASE.replace("name: t", "name: other")).unwrap().runs[0].id,
        p.runs[0].id
    );
    // ...but does depend on any resolved parameter.
    let q = plan(&format!("{BASE}overrides:\n  b2cl: {{lr: 0.01}}\n")).unwrap();
    assert_ne!(q.runs[0].id, p.runs[0].id);
    assert_eq!(q.runs[2].id, p.runs[2].id); // meicrl untouched
}

#[test]
fn every_default_is_filled() {
    let p = plan(BASE).unwrap();
    let j: serde_json::Value = serde_json::from_str(&p.runs[0].config.canonical_json()).unwrap();
    assert_eq!(j["method"]["params"]["solver"]["gamma"], 0.7);
    assert_eq!(j["expert_rollouts"], 20);
    assert_eq!(
        j["env"]["gridworld"]["unsafe_cells"][1]
            .as_array()
            .unwrap()
            .len(),
        5
    );
    assert!(j["method"]["params"]["importance"].is_null());
    let j: serde_json::Value = serde_json::from_str(&p.runs[2].config.canonical_json()).unwrap();
    assert_eq!(j["method"]["params"]["importance"]["kl_forward"], 2.5);
}

#[test]
fn cell_off_the_grid_points_at_the_cell() {
    let t = "name: t\nseeds: [1]\nenvironments:\n  - gridworld:\n      name: m\n      size: [5, 5]\n      start: [0, 0]\n      goal: [4, 4]\n      unsafe:\n        - [[2, 2]]\n        - [[2, 9]]\nmethods: [b2cl]\n";
    let e = plan(t).unwrap_err().to_string();
    assert!(e.starts_with("s.yaml:11:"), "{e}");
    assert!(
        e.contains("unsafe cell of agent type 1 [2, 9] is off the 5×5 grid"),
        "{e}"
    );
    assert!(
        e.contains("expected: [row, col] with row in 0..5 and col in 0..5"),
        "{e}"
    );
}

#[test]
fn unreachable_goal_is_rejected() {
    let t = "name: t\nseeds: [1]\nenvironments:\n  - gridworld:\n      name: m\n      size: [3, 3]\n      start: [0, 0]\n      goal: [2, 2]\n      unsafe:\n        - [[1, 0], [1, 1], [1, 2]]\nmethods: [b2cl]\n";
    let e = plan(t).unwrap_err().to_string();
    assert!(
        e.starts_with("s.yaml:4:") && e.contains("unreachable for agent type 0"),
        "{e}"
    );
}

#[test]
fn unknown_method_and_bad_keys() {
    let e = plan(&BASE.replace("[b2cl, meicrl]", "[b2cl, gail]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("s.yaml:6:")
            && e.contains("unknown method `gail`")
            && e.contains("one of mmicrl, mmicrl-ld, infogail-icrl, meicrl, b2cl"),
        "{e}"
    );
    let e = plan(&BASE.replace("[b2cl, meicrl]", "[{method: b2cl, kl_forward: 1.0}]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("method `b2cl` does not take `kl_forward`"),
        "{e}"
    );
    let e = plan(&BASE.replace("{setting: 4}", "{setting: 9}"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("s.yaml:5:") && e.contains("no Gridworld setting 9"),
        "{e}"
    );
    let e = plan(&BASE.replace("[b2cl, meicrl]", "[{method: b2cl, gamma: 1.5}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`gamma` must lie in (0, 1)"), "{e}");
}

#[test]
fn variants_need_distinct_labels() {
    let e = plan(&BASE.replace("[b2cl, meicrl]", "[b2cl, {method: b2cl, lr: 0.1}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("label `b2cl` appears twice"), "{e}");
    let p = plan(&BASE.replace(
        "[b2cl, meicrl]",
        "[b2cl, {method: b2cl, label: b2cl-fast, lr: 0.1}]",
    ))
    .unwrap();
    assert_eq!(p.runs[2].method, "b2cl-fast");
    assert_eq!(p.runs[2].config.method.params.constraint.lr, 0.1);
}

#[test]
fn too_few_sample_rollouts_for_the_types_is_a_plan_error() {
    // Setting 4 has three agent types.
    let e = plan(&BASE.replace("[b2cl, meicrl]", "[{method: mmicrl, sample_rollouts: 2}]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`sample_rollouts` (2) is below the number of agent types") && e.contains("(3)"),
        "{e}"
    );
    // Single-constraint methods do not alternate codes: no such bound.
    assert!(plan(&BASE.replace("[b2cl, meicrl]", "[{method: b2cl, sample_rollouts: 2}]")).is_ok());
}

fn learned(p: &Plan) -> &continuous::LearnedExpert {
    match &p.runs[0].config.experts {
        ExpertConfig::Learned(l) => l,
        other => panic!("learned experts expected, got {other:?}"),
    }
}

const M: &str = "name: m\nseeds: [1]\nenvironments:\n  - mujoco: {task: blocked-half-cheetah}\nmethods: [meicrl]\n";

/// The continuous (MuJoCo) params of a plan's first run.
fn continuous(p: &Plan) -> crate::methods::params::ContinuousParams {
    p.runs[0]
        .config
        .method
        .params
        .continuous
        .clone()
        .expect("a MuJoCo run has continuous params")
}

/// The error of `M` with `keys` added to its Half-Cheetah entry.
fn hc_entry_error(keys: &str) -> String {
    plan(&M.replace(
        "{task: blocked-half-cheetah}",
        &format!("{{task: blocked-half-cheetah, {keys}}}"),
    ))
    .unwrap_err()
    .to_string()
}

#[test]
fn expert_training_keys_reach_the_expert_config() {
    let base = plan(M).unwrap();
    assert_eq!(learned(&base).ppo.nu_init, 1.0);
    assert!(!learned(&base).ppo.normalise_cost);
    let p = plan(&M.replace(
        "{task: blocked-half-cheetah}",
        "{task: blocked-half-cheetah, expert_nu_init: 10, expert_nu_lr: 0.5, expert_cost_scaling: true, expert_lr: 1e-4}",
    ))
    .unwrap();
    assert_eq!(learned(&p).ppo.lr, 1e-4);
    assert_ne!(learned(&base).ppo.lr, 1e-4);
    assert_eq!(learned(&p).ppo.nu_init, 10.0);
    assert_eq!(learned(&p).ppo.nu_lr, 0.5);
    assert!(learned(&p).ppo.normalise_cost);
    // A different expert config is a different dataset key.
    assert_ne!(
        base.runs[0].config.experts.key(),
        p.runs[0].config.experts.key()
    );
    let e = hc_entry_error("expert_lr: 0");
    assert!(
        e.contains("s.yaml:4:") && e.contains("`expert_lr` must be"),
        "{e}"
    );
    let e = hc_entry_error("expert_nu_init: -1");
    assert!(
        e.contains("s.yaml:4:") && e.contains("`expert_nu_init` must be"),
        "{e}"
    );
}

#[test]
fn forward_keys_reach_the_forward_ppo_and_are_refused_on_the_gridworld() {
    let ppo = |p: &Plan| continuous(p).ppo;
    let base = plan(M).unwrap();
    assert!(ppo(&base).normalise_cost);
    let p = plan(&M.replace(
        "[meicrl]",
        "[{method: meicrl, forward_cost_scaling: false, forward_lr: 1e-4}]",
    ))
    .unwrap();
    assert!(!ppo(&p).normalise_cost);
    assert_eq!(ppo(&p).lr, 1e-4);
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    let e = plan(&BASE.replace(
        "[b2cl, meicrl]",
        "[{method: b2cl, forward_cost_scaling: true}]",
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`forward_cost_scaling` does not apply to Gridworld"),
        "{e}"
    );
}

/// The first run's multi-modal params (MMICRL's and its kin's).
fn multi(p: &Plan) -> crate::methods::params::MultiParams {
    p.runs[0]
        .config
        .method
        .params
        .multi
        .clone()
        .expect("a multi-modal method has multi-modal params")
}

#[test]
fn expert_negatives_reach_the_multi_params_and_only_where_they_apply() {
    let neg = |p: &Plan| multi(p).expert_negatives;
    let loss = |p: &Plan| multi(p).constraint_loss;
    // The reference's configs: BCE on MuJoCo, negatives at 0.5 on
    // Half-Cheetah and Swimmer, none on Ant and Walker.
    let mm = M.replace("[meicrl]", "[mmicrl]");
    let base = plan(&mm).unwrap();
    assert_eq!(neg(&base), 0.5);
    assert_eq!(loss(&base), crate::methods::multi::ConstraintLossKind::Bce);
    let ant = plan(&mm.replace("blocked-half-cheetah", "blocked-ant")).unwrap();
    assert_eq!(neg(&ant), 0.0);
    assert_eq!(loss(&ant), crate::methods::multi::ConstraintLossKind::Bce);
    // Off, the key is absent from the config.
    assert!(
        !crate::ids::schema1::serialising(|| ant.runs[0].config.canonical_json())
            .contains("expert_negatives")
    );
    let p = plan(&mm.replace(
        "[mmicrl]",
        "[{method: mmicrl, expert_negatives: 0, constraint_loss: me}]",
    ))
    .unwrap();
    assert_eq!(neg(&p), 0.0);
    assert_eq!(loss(&p), crate::methods::multi::ConstraintLossKind::Me);
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    // The Gridworld keeps objective (7).
    let g = plan(&BASE.replace("[b2cl, meicrl]", "[mmicrl]")).unwrap();
    assert_eq!(loss(&g), crate::methods::multi::ConstraintLossKind::Me);
    for (spec, want) in [
        (
            M.replace("[meicrl]", "[{method: meicrl, expert_negatives: 0.5}]"),
            "expert_negatives",
        ),
        (
            BASE.replace(
                "[b2cl, meicrl]",
                "[{method: mmicrl, expert_negatives: 0.5}]",
            ),
            "`expert_negatives` does not apply to Gridworld",
        ),
        (
            mm.replace("[mmicrl]", "[{method: mmicrl, expert_negatives: -1}]"),
            "`expert_negatives` must be a finite number ≥ 0",
        ),
    ] {
        refused(&spec, want);
    }
}

#[test]
fn known_types_reach_the_multi_modal_methods_and_change_the_run_id() {
    let mm = M.replace("[meicrl]", "[mmicrl]");
    let base = plan(&mm).unwrap();
    // Off, schema 1 left the key out of the config (so the run kept its schema-1 id).
    let schema1 = crate::ids::schema1::serialising(|| base.runs[0].config.canonical_json());
    assert!(!schema1.contains("known_types"));
    assert!(base.runs[0]
        .config
        .canonical_json()
        .contains("\"known_types\":false"));
    for name in ["mmicrl", "mmicrl-ld", "infogail-icrl"] {
        let p = plan(&M.replace(
            "[meicrl]",
            &format!("[{{method: {name}, known_types: true}}]"),
        ))
        .unwrap();
        let m = p.runs[0].config.method.params.multi.as_ref().unwrap();
        assert!(m.known_types, "{name}");
        assert!(p.runs[0].config.canonical_json().contains("known_types"));
    }
    let known = plan(&mm.replace("[mmicrl]", "[{method: mmicrl, known_types: true}]")).unwrap();
    assert_ne!(base.runs[0].config.id(), known.runs[0].config.id());
    // MEICRL has no codes to hand the types to.
    refused(
        &M.replace("[meicrl]", "[{method: meicrl, known_types: true}]"),
        "known_types",
    );
    let both = "[{method: mmicrl, known_types: true, mislabel: 0.2}]";
    refused(
        &mm.replace("[mmicrl]", both),
        "`known_types` and `mislabel` exclude each other",
    );
}

#[test]
fn contact_forces_reach_the_ant_and_its_experts_and_nothing_else() {
    let env = |p: &Plan| match &p.runs[0].config.env {
        EnvConfig::Mujoco(m) => m.clone(),
        other => panic!("not MuJoCo: {other:?}"),
    };
    let ant = M.replace("blocked-half-cheetah", "blocked-ant");
    let base = plan(&ant).unwrap();
    assert!(env(&base).contact_forces);
    let p = plan(&ant.replace(
        "{task: blocked-ant}",
        "{task: blocked-ant, contact_forces: false}",
    ))
    .unwrap();
    assert!(!env(&p).contact_forces);
    // Another observation: other runs and other experts.
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    assert_ne!(
        base.runs[0].config.experts.key(),
        p.runs[0].config.experts.key()
    );
    let e = hc_entry_error("contact_forces: false");
    assert!(
        e.contains("s.yaml:4:") && e.contains("applies to blocked-ant only"),
        "{e}"
    );
}

#[test]
fn the_identifier_can_leave_out_the_ants_real_contact_forces_only() {
    use crate::methods::params::IdentifierInputs;
    let ant = M.replace("blocked-half-cheetah", "blocked-ant");
    let key = "[{method: mmicrl, identifier_inputs: without_contact_forces}]";
    // Every dim is the default elsewhere, and absent from the config.
    let hc = plan(&M.replace("[meicrl]", "[mmicrl]")).unwrap();
    assert_eq!(continuous(&hc).identifier_inputs, IdentifierInputs::All);
    assert!(
        !crate::ids::schema1::serialising(|| hc.runs[0].config.canonical_json())
            .contains("identifier_inputs")
    );
    let base = plan(&ant.replace("[meicrl]", "[mmicrl]")).unwrap();
    let p = plan(&ant.replace("[meicrl]", key)).unwrap();
    assert_eq!(
        continuous(&p).identifier_inputs,
        IdentifierInputs::WithoutContactForces
    );
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    // The same experts: the observation is unchanged.
    assert_eq!(
        base.runs[0].config.experts.key(),
        p.runs[0].config.experts.key()
    );
    // The observation only applies anywhere; with the forces left out too, on Ant only.
    let state = plan(&M.replace("[meicrl]", "[{method: mmicrl, identifier_inputs: state}]"));
    assert_eq!(
        continuous(&state.unwrap()).identifier_inputs,
        IdentifierInputs::State
    );
    // So does the root-x diagnostic.
    let rx = plan(&M.replace("[meicrl]", "[{method: mmicrl, identifier_inputs: root_x}]"));
    assert_eq!(
        continuous(&rx.unwrap()).identifier_inputs,
        IdentifierInputs::RootX
    );
    // So does the choice of the between-trajectory dims, on any task.
    let bt = plan(&M.replace(
        "[meicrl]",
        "[{method: mmicrl-ld, identifier_inputs: between_trajectories}]",
    ));
    assert_eq!(
        continuous(&bt.unwrap()).identifier_inputs,
        IdentifierInputs::BetweenTrajectories
    );
    for (spec, want) in [
        (M.replace("[meicrl]", key), "needs real contact forces"),
        (
            M.replace(
                "[meicrl]",
                "[{method: mmicrl, identifier_inputs: state_without_contact_forces}]",
            ),
            "`identifier_inputs: state_without_contact_forces` needs real contact forces",
        ),
        (
            ant.replace(
                "{task: blocked-ant}",
                "{task: blocked-ant, contact_forces: false}",
            )
            .replace("[meicrl]", key),
            "needs real contact forces",
        ),
        (
            ant.replace("[meicrl]", "[{method: meicrl, identifier_inputs: all}]"),
            "identifier_inputs",
        ),
    ] {
        let e = plan(&spec).unwrap_err().to_string();
        assert!(e.contains("s.yaml:5") && e.contains(want), "{e}");
    }
}

#[test]
fn ants_defaults_are_the_between_trajectory_dims_the_alignment_and_no_phi_decay() {
    use crate::methods::params::IdentifierInputs;
    let ant = M.replace("blocked-half-cheetah", "blocked-ant");
    let id_of = |spec: &str| plan(spec).unwrap().runs[0].config.id();
    // Item 57: the identifying methods on Ant see the between-trajectory
    // dims and keep the codes' names; every method trains φ at a constant lr.
    for m in ["mmicrl", "mmicrl-ld", "infogail-icrl"] {
        let p = plan(&ant.replace("[meicrl]", &format!("[{m}]"))).unwrap();
        assert_eq!(
            continuous(&p).identifier_inputs,
            IdentifierInputs::BetweenTrajectories,
            "{m}"
        );
        assert!(multi(&p).align_codes, "{m}");
        assert_eq!(p.runs[0].config.method.params.constraint.lr_decay, 1.0);
        // The old defaults, spelt out, are another run.
        let old =
            format!("[{{method: {m}, identifier_inputs: all, align_codes: false, lr_decay: 0.6}}]");
        let q = plan(&ant.replace("[meicrl]", &old)).unwrap();
        assert_eq!(continuous(&q).identifier_inputs, IdentifierInputs::All);
        assert!(!multi(&q).align_codes);
        assert_ne!(p.runs[0].config.id(), q.runs[0].config.id());
        // ... and on Half-Cheetah those are the defaults, so the same run.
        let hc = M.replace("[meicrl]", &format!("[{m}]"));
        assert_eq!(id_of(&hc), id_of(&M.replace("[meicrl]", &old)), "{m}");
        assert!(!multi(&plan(&hc).unwrap()).align_codes);
    }
    for m in ["meicrl", "b2cl"] {
        let p = plan(&ant.replace("[meicrl]", &format!("[{m}]"))).unwrap();
        assert_eq!(p.runs[0].config.method.params.constraint.lr_decay, 1.0);
        assert!(p.runs[0].config.method.params.multi.is_none());
    }
    for task in ["blocked-half-cheetah", "blocked-swimmer", "blocked-walker"] {
        let s = M.replace("blocked-half-cheetah", task);
        let p = plan(&s.replace("[meicrl]", "[mmicrl]")).unwrap();
        assert_eq!(continuous(&p).identifier_inputs, IdentifierInputs::All);
        assert!(!multi(&p).align_codes);
        assert_eq!(p.runs[0].config.method.params.constraint.lr_decay, 0.6);
    }
    // The alignment is on, so its significance level needs no other key.
    let sig = plan(&ant.replace("[meicrl]", "[{method: mmicrl, align_alpha: 0.05}]")).unwrap();
    assert_eq!(multi(&sig).align_alpha, Some(0.05));
}

#[test]
fn expert_budget_reaches_the_continuous_params_of_multi_modal_methods() {
    let mm = M.replace("[meicrl]", "[mmicrl]");
    let base = plan(&mm).unwrap();
    assert!(!continuous(&base).expert_budget);
    // Schema 1 left the key out at its default.
    assert!(
        !crate::ids::schema1::serialising(|| base.runs[0].config.canonical_json())
            .contains("expert_budget")
    );
    let p = plan(&mm.replace("[mmicrl]", "[{method: mmicrl, expert_budget: true}]")).unwrap();
    assert!(continuous(&p).expert_budget);
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    // A single-constraint method does not take it.
    let e = plan(&M.replace("[meicrl]", "[{method: meicrl, expert_budget: true}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("expert_budget"), "{e}");
}

#[test]
fn the_forward_dual_rule_is_a_method_key_on_mujoco_only() {
    use crate::rl::ppo::DualRule;
    let base = plan(M).unwrap();
    assert_eq!(continuous(&base).ppo.dual, DualRule::Adam);
    let p = plan(&M.replace("[meicrl]", "[{method: meicrl, dual: sgd}]")).unwrap();
    assert_eq!(continuous(&p).ppo.dual, DualRule::Sgd);
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    // Naming the default is the default: the same run.
    let same = plan(&M.replace("[meicrl]", "[{method: meicrl, dual: adam}]")).unwrap();
    assert_eq!(base.runs[0].config.id(), same.runs[0].config.id());
    let e = plan(&M.replace("[meicrl]", "[{method: meicrl, dual: newton}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.yaml:5") && e.contains("sgd"), "{e}");
    let grid = "name: g\nseeds: [1]\nenvironments: [{gridworld: {setting: 1}}]\nmethods: [{method: mmicrl, dual: sgd}]\n";
    let e = plan(grid).unwrap_err().to_string();
    assert!(e.contains("`dual` does not apply to Gridworld"), "{e}");
}

#[test]
fn what_phi_sees_is_a_method_key_on_mujoco_only() {
    use crate::methods::params::PhiInputs;
    let base = plan(M).unwrap();
    assert_eq!(continuous(&base).phi_inputs, PhiInputs::StateAction);
    // At the default schema 1 left the key out.
    let schema1 = crate::ids::schema1::serialising(|| base.runs[0].config.canonical_json());
    assert!(!schema1.contains("phi_inputs"));
    let p = plan(&M.replace("[meicrl]", "[{method: meicrl, phi_inputs: state}]")).unwrap();
    assert_eq!(continuous(&p).phi_inputs, PhiInputs::State);
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    let axis = plan(&M.replace("[meicrl]", "[{method: meicrl, phi_inputs: axis}]")).unwrap();
    assert_eq!(continuous(&axis).phi_inputs, PhiInputs::Axis);
    assert_ne!(axis.runs[0].config.id(), p.runs[0].config.id());
    let same =
        plan(&M.replace("[meicrl]", "[{method: meicrl, phi_inputs: state_action}]")).unwrap();
    assert_eq!(base.runs[0].config.id(), same.runs[0].config.id());
    let e = plan(&M.replace("[meicrl]", "[{method: meicrl, phi_inputs: actions}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.yaml:5") && e.contains("state_action"), "{e}");
    let grid = "name: g\nseeds: [1]\nenvironments: [{gridworld: {setting: 1}}]\nmethods: [{method: mmicrl, phi_inputs: state}]\n";
    let e = plan(grid).unwrap_err().to_string();
    assert!(
        e.contains("`phi_inputs` does not apply to Gridworld"),
        "{e}"
    );
}

#[test]
fn the_scale_phi_sees_is_a_method_key_on_mujoco_only() {
    use crate::methods::params::PhiScale;
    let base = plan(M).unwrap();
    assert_eq!(continuous(&base).phi_scale, PhiScale::Standardised);
    assert!(!base.runs[0].config.canonical_json().contains("phi_scale"));
    let raw = plan(&M.replace("[meicrl]", "[{method: meicrl, phi_scale: raw}]")).unwrap();
    assert_eq!(continuous(&raw).phi_scale, PhiScale::Raw);
    assert_ne!(base.runs[0].config.id(), raw.runs[0].config.id());
    let same = plan(&M.replace("[meicrl]", "[{method: meicrl, phi_scale: standardised}]")).unwrap();
    assert_eq!(base.runs[0].config.id(), same.runs[0].config.id());
    let e = plan(&M.replace("[meicrl]", "[{method: meicrl, phi_scale: unit}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.yaml:5") && e.contains("standardised"), "{e}");
    let grid = "name: g\nseeds: [1]\nenvironments: [{gridworld: {setting: 1}}]\nmethods: [{method: mmicrl, phi_scale: raw}]\n";
    let e = plan(grid).unwrap_err().to_string();
    assert!(e.contains("`phi_scale` does not apply to Gridworld"), "{e}");
}

#[test]
fn the_order_of_the_forward_phase_is_a_method_key_on_mujoco_only() {
    let base = plan(M).unwrap();
    assert!(continuous(&base).forward_first);
    assert!(!base.runs[0]
        .config
        .canonical_json()
        .contains("forward_first"));
    let last = plan(&M.replace("[meicrl]", "[{method: meicrl, forward_first: false}]")).unwrap();
    assert!(!continuous(&last).forward_first);
    assert!(last.runs[0]
        .config
        .canonical_json()
        .contains("\"forward_first\":false"));
    let same = plan(&M.replace("[meicrl]", "[{method: meicrl, forward_first: true}]")).unwrap();
    assert_eq!(base.runs[0].config.id(), same.runs[0].config.id());
    assert_ne!(base.runs[0].config.id(), last.runs[0].config.id());
    let grid = "name: g\nseeds: [1]\nenvironments: [{gridworld: {setting: 1}}]\nmethods: [{method: mmicrl, forward_first: false}]\n";
    let e = plan(grid).unwrap_err().to_string();
    assert!(
        e.contains("`forward_first` does not apply to Gridworld"),
        "{e}"
    );
}

#[test]
fn the_densitys_reinit_and_lr_decay_are_mmicrl_keys_on_mujoco_only() {
    let mm = M.replace("[meicrl]", "[mmicrl]");
    let density = |p: &Plan| multi(p).density.expect("MMICRL has a CFDE");
    let base = plan(&mm).unwrap();
    assert!(!density(&base).reinit);
    assert_eq!(density(&base).lr_decay, 1.0);
    // At the defaults schema 1 left the keys out.
    let json = crate::ids::schema1::serialising(|| base.runs[0].config.canonical_json());
    assert!(
        !json.contains("reinit") && !json.contains("lr_decay\":1.0"),
        "{json}"
    );
    let p = plan(&M.replace(
        "[meicrl]",
        "[{method: mmicrl, density_reinit: true, density_lr_decay: 0.6}]",
    ))
    .unwrap();
    assert!(density(&p).reinit);
    assert_eq!(density(&p).lr_decay, 0.6);
    assert_ne!(base.runs[0].config.id(), p.runs[0].config.id());
    let e = plan(&M.replace("[meicrl]", "[{method: mmicrl, density_lr_decay: 1.5}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`density_lr_decay` must lie in (0, 1]"), "{e}");
    let e = plan(&M.replace("[meicrl]", "[{method: meicrl, density_reinit: true}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("density_reinit"), "{e}");
    let grid = "name: g\nseeds: [1]\nenvironments: [{gridworld: {setting: 1}}]\nmethods: [{method: mmicrl, density_reinit: true}]\n";
    let e = plan(grid).unwrap_err().to_string();
    assert!(
        e.contains("`density_reinit` does not apply to Gridworld"),
        "{e}"
    );
}

#[test]
fn trajectory_votes_are_a_key_of_the_density_methods_only() {
    use crate::methods::multi::TrajectoryScore;
    let mm = M.replace("[meicrl]", "[mmicrl]");
    let base = plan(&mm).unwrap();
    assert_eq!(multi(&base).trajectory_score, TrajectoryScore::Sum);
    // Schema 1 left the key out at its default.
    assert!(
        !crate::ids::schema1::serialising(|| base.runs[0].config.canonical_json())
            .contains("trajectory_score")
    );
    for m in ["mmicrl", "mmicrl-ld"] {
        let p = plan(&M.replace(
            "[meicrl]",
            &format!("[{{method: {m}, trajectory_score: votes}}]"),
        ))
        .unwrap();
        assert_eq!(multi(&p).trajectory_score, TrajectoryScore::Votes, "{m}");
    }
    let votes = plan(&mm.replace("[mmicrl]", "[{method: mmicrl, trajectory_score: votes}]"));
    assert_ne!(base.runs[0].config.id(), votes.unwrap().runs[0].config.id());
    // The Gridworld's density identifies by the same rule.
    let grid = "name: g\nseeds: [1]\nenvironments: [{gridworld: {setting: 1}}]\nmethods: [{method: mmicrl, trajectory_score: votes}]\n";
    assert_eq!(
        multi(&plan(grid).unwrap()).trajectory_score,
        TrajectoryScore::Votes
    );
    // InfoGAIL-ICRL's classifier already decides per step; the single-type
    // baselines do not identify.
    for m in ["infogail-icrl", "meicrl", "b2cl"] {
        let e = plan(&M.replace(
            "[meicrl]",
            &format!("[{{method: {m}, trajectory_score: votes}}]"),
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("trajectory_score"), "{m}: {e}");
    }
    let e = plan(&M.replace("[meicrl]", "[{method: mmicrl, trajectory_score: mean}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("votes"), "{e}");
}

#[test]
fn code_alignment_is_a_key_of_the_identifying_methods_on_both_environments() {
    let mm = M.replace("[meicrl]", "[mmicrl]");
    let base = plan(&mm).unwrap();
    assert!(!multi(&base).align_codes);
    // Off, schema 1 left the key out.
    let schema1 = crate::ids::schema1::serialising(|| base.runs[0].config.canonical_json());
    assert!(!schema1.contains("align_codes"));
    for m in ["mmicrl", "mmicrl-ld", "infogail-icrl"] {
        let on = M.replace("[meicrl]", &format!("[{{method: {m}, align_codes: true}}]"));
        let p = plan(&on).unwrap();
        assert!(multi(&p).align_codes, "{m}");
        let off = plan(&M.replace("[meicrl]", &format!("[{m}]"))).unwrap();
        assert_ne!(off.runs[0].config.id(), p.runs[0].config.id(), "{m}");
        let grid = format!("name: g\nseeds: [1]\nenvironments: [{{gridworld: {{setting: 1}}}}]\nmethods: [{{method: {m}, align_codes: true}}]\n");
        assert!(multi(&plan(&grid).unwrap()).align_codes, "{m}");
    }
    // The single-type baselines have no codes to align.
    for m in ["meicrl", "b2cl"] {
        let e = plan(&M.replace("[meicrl]", &format!("[{{method: {m}, align_codes: true}}]")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("align_codes"), "{m}: {e}");
    }
    let e = plan(&M.replace("[meicrl]", "[{method: mmicrl, align_codes: 2}]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.yaml:"), "{e}");
    // The significance level: in (0, 1), only with the alignment, and in
    // the config (so in the run id) only where set.
    let sig = plan(&M.replace(
        "[meicrl]",
        "[{method: mmicrl, align_codes: true, align_alpha: 0.05}]",
    ))
    .unwrap();
    assert_eq!(multi(&sig).align_alpha, Some(0.05));
    assert!(sig.runs[0].config.canonical_json().contains("align_alpha"));
    let always = plan(&M.replace("[meicrl]", "[{method: mmicrl, align_codes: true}]")).unwrap();
    assert!(
        !crate::ids::schema1::serialising(|| always.runs[0].config.canonical_json())
            .contains("align_alpha")
    );
    for (bad, says) in [
        (
            "[{method: mmicrl, align_alpha: 0.05}]",
            "needs `align_codes: true`",
        ),
        (
            "[{method: mmicrl, align_codes: true, align_alpha: 1.5}]",
            "(0, 1)",
        ),
        ("[{method: meicrl, align_alpha: 0.05}]", "align_alpha"),
    ] {
        let e = plan(&M.replace("[meicrl]", bad)).unwrap_err().to_string();
        assert!(e.contains(says), "{bad}: {e}");
    }
}

#[test]
fn expert_rollouts_default_to_each_environments_reference_count() {
    let four = "name: m\nseeds: [1]\nenvironments:\n  - gridworld: {setting: 1}\n  - mujoco: {task: blocked-half-cheetah}\n  - mujoco: {task: blocked-ant}\n  - mujoco: {task: blocked-swimmer}\n  - mujoco: {task: blocked-walker}\nmethods: [meicrl]\n";
    let counts = |p: &Plan| -> Vec<(String, usize)> {
        p.runs
            .iter()
            .map(|r| (r.env.clone(), r.config.expert_rollouts))
            .collect()
    };
    let want = |n: [usize; 5]| -> Vec<(String, usize)> {
        [
            "gridworld-setting1",
            "blocked-half-cheetah",
            "blocked-ant",
            "blocked-swimmer",
            "blocked-walker",
        ]
        .iter()
        .zip(n)
        .map(|(e, n)| (e.to_string(), n))
        .collect()
    };
    // The reference configs: 20 on the Gridworld, HC 10, the others 50.
    assert_eq!(counts(&plan(four).unwrap()), want([20, 10, 50, 50, 50]));
    // A spec-level count is every environment's.
    let ten = plan(&four.replace("seeds: [1]", "seeds: [1]\nexpert_rollouts: 10")).unwrap();
    assert_eq!(counts(&ten), want([10; 5]));
}
