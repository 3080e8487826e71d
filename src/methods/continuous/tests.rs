//! The continuous loop run end to end on short Half-Cheetah runs: resumption,
//! identification settings, unlabelled demonstrations, refused checkpoints.

use super::*;
use crate::envs::mujoco::MujocoConfig;
use crate::envs::{Action, EnvConfig};
use crate::experts::demos::DemoSet;
use crate::experts::demos::DemoTrajectory;
use crate::experts::Mixture;
use crate::methods::params::IdentifierInputs;
use crate::methods::{MethodConfig, RunOutput};
use crate::seed::SeedTree;
use rand::RngCore as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Six 15-step random-action demonstrations of Half-Cheetah, three per type.
fn mixture() -> Mixture {
    mixture_with(true)
}

/// [`mixture`], with or without its `agent_type` labels.
fn mixture_with(labelled: bool) -> Mixture {
    let cfg = EnvConfig::Mujoco(MujocoConfig {
        task: "blocked-half-cheetah".into(),
        horizon: 15,
        contact_forces: true,
    });
    let mut env = cfg.make().unwrap();
    let mut rng = crate::seed::SeedTree::new(3).rng("demos");
    let mut trajectories = Vec::new();
    for i in 0..6u64 {
        let mut obs = env.reset(i);
        let mut t = DemoTrajectory {
            obs: vec![],
            actions: vec![],
            rewards: vec![],
            terminated: false,
        };
        for _ in 0..15 {
            let a: Vec<f64> = (0..6)
                .map(|_| (rng.next_u32() as f64 / u32::MAX as f64) * 2.0 - 1.0)
                .collect();
            t.obs.extend(obs.iter().map(|&v| v as f32));
            t.actions.extend(a.iter().map(|&v| v as f32));
            let st = env.step(&Action::Continuous(a));
            t.rewards.push(st.reward as f32);
            obs = st.obs;
        }
        trajectories.push(t);
    }
    let set = DemoSet {
        obs_dim: 18,
        act_dim: 6,
        trajectories,
        labels: labelled.then(|| vec![0, 1, 0, 1, 0, 1]),
        source: "test".into(),
    };
    Mixture::select_demos(&set, 6, 2, &mut SeedTree::new(1).rng("mixture")).unwrap()
}

fn method(name: &str, iterations: u32) -> MethodConfig {
    let env = MujocoConfig {
        task: "blocked-half-cheetah".into(),
        horizon: 15,
        contact_forces: true,
    };
    let m = crate::methods::lookup(name).unwrap();
    let mut params = m
        .defaults(crate::profile::Profile::Quick, &EnvConfig::Mujoco(env))
        .unwrap();
    params.iterations = iterations;
    params.sample_rollouts = 4;
    params.constraint.epochs = 3;
    let c = params.continuous.as_mut().unwrap();
    c.forward_steps = 30;
    c.n_envs = 2;
    c.ppo.n_steps = 15;
    c.ppo.batch_size = 10;
    if let Some(d) = params.multi.as_mut().and_then(|m| m.density.as_mut()) {
        d.epochs = 2;
    }
    MethodConfig {
        name: name.into(),
        label: name.into(),
        params,
    }
}

/// A run's result and the checkpoints it wrote.
type Outcome = (Result<RunOutput, MethodError>, Vec<(u32, Vec<u8>)>);

/// Runs `m`; `stop_after` sets the cancel flag once that iteration is done.
fn run(m: &MethodConfig, resume: Option<&[u8]>, stop_after: Option<u32>) -> Outcome {
    run_on(m, &mixture(), resume, stop_after)
}

fn run_on(
    m: &MethodConfig,
    experts: &Mixture,
    resume: Option<&[u8]>,
    stop_after: Option<u32>,
) -> Outcome {
    let env = EnvConfig::Mujoco(MujocoConfig {
        task: "blocked-half-cheetah".into(),
        horizon: 15,
        contact_forces: true,
    });
    let cancel = AtomicBool::new(false);
    let saved = Mutex::new(Vec::new());
    let progress = |i: u32, _: u32| {
        if Some(i) == stop_after {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    let checkpoint = |i: u32, b: Vec<u8>, _: Vec<(String, f64)>| saved.lock().unwrap().push((i, b));
    let ctx = RunContext {
        env: &env,
        method: m,
        seeds: SeedTree::new(11).child("method"),
        experts,
        eval_episodes: 2,
        eval_deterministic: true,
        progress: &progress,
        cancel: &cancel,
        resume,
        checkpoint: &checkpoint,
    };
    let out = crate::methods::lookup(&m.name).unwrap().run(&ctx);
    (out, saved.into_inner().unwrap())
}

#[test]
fn interrupted_run_resumes_to_identical_results() {
    for name in ["mmicrl", "infogail-icrl", "meicrl"] {
        let m = method(name, 3);
        let (whole, saved) = run(&m, None, None);
        let whole = whole.unwrap();
        // A checkpoint after each iteration but the last.
        assert_eq!(
            saved.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
            vec![1, 2],
            "{name}"
        );
        // Stopped after iteration 1, then resumed from its checkpoint.
        let (stopped, saved1) = run(&m, None, Some(1));
        assert!(matches!(stopped, Err(MethodError::Interrupted)), "{name}");
        assert_eq!(saved1.len(), 1, "{name}");
        assert_eq!(saved1[0].1, saved[0].1, "{name}: checkpoints differ");
        let (resumed, saved2) = run(&m, Some(&saved1[0].1), None);
        let resumed = resumed.unwrap();
        assert_eq!(saved2.iter().map(|(i, _)| *i).collect::<Vec<_>>(), vec![2]);
        assert_eq!(resumed.metrics, whole.metrics, "{name}");
        assert_eq!(resumed.evaluations, whole.evaluations, "{name}");
        assert_eq!(resumed.artifacts, whole.artifacts, "{name}");
        assert!(whole.metrics.iter().any(|x| x.iteration == 1), "{name}");
    }
}

#[test]
fn aligned_codes_name_each_split_as_the_last_one_and_resume_exactly() {
    let mut m = method("mmicrl", 4);
    m.params.multi.as_mut().unwrap().align_codes = true;
    m.params.continuous.as_mut().unwrap().identifier_inputs = IdentifierInputs::BetweenTrajectories;
    let (whole, saved) = run(&m, None, None);
    let whole = whole.unwrap();
    let its = |name: &str| -> Vec<u32> {
        whole
            .metrics
            .iter()
            .filter(|x| x.name == name)
            .map(|x| x.iteration)
            .collect()
    };
    // Renaming is decided from round 2 on; the kept dims are every round's.
    assert_eq!(its("ident/renamed"), [2, 3, 4]);
    assert_eq!(its("ident/prev_agreement"), [2, 3, 4]);
    assert_eq!(its("ident/inputs_kept"), [1, 2, 3, 4]);
    let art = whole
        .artifacts
        .iter()
        .find(|a| a.name == "identification")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&art.bytes).unwrap();
    let codes: Vec<Vec<usize>> = serde_json::from_value(v["codes"].clone()).unwrap();
    assert_eq!(codes.len(), 4);
    // Each round's split, as named, agrees with the round before it on at
    // least half the trajectories: the other naming would agree less.
    for r in 1..codes.len() {
        let same = codes[r]
            .iter()
            .zip(&codes[r - 1])
            .filter(|(a, b)| a == b)
            .count();
        assert!(2 * same >= codes[r].len(), "round {}: {codes:?}", r + 1);
    }
    let (resumed, _) = run(&m, Some(&saved[1].1), None);
    let resumed = resumed.unwrap();
    assert_eq!(resumed.metrics, whole.metrics);
    assert_eq!(resumed.artifacts, whole.artifacts);
}

#[test]
fn a_reinitialised_decaying_density_changes_later_rounds_only_and_resumes_exactly() {
    let base = method("mmicrl", 3);
    let mut m = base.clone();
    let d = m.params.multi.as_mut().unwrap().density.as_mut().unwrap();
    d.reinit = true;
    d.lr_decay = 0.6;
    let (whole, saved) = run(&m, None, None);
    let whole = whole.unwrap();
    let (plain, _) = run(&base, None, None);
    let plain = plain.unwrap();
    let nll = |o: &RunOutput, it: u32| -> f64 {
        o.metrics
            .iter()
            .find(|x| x.iteration == it && x.name == "density/nll")
            .unwrap()
            .value
    };
    // Round 1 is the same computation (fresh model, lr × 0.6⁰); from
    // round 2 on the model is a fresh one at a lower lr.
    assert_eq!(nll(&whole, 1), nll(&plain, 1));
    assert_ne!(nll(&whole, 2), nll(&plain, 2));
    // Stopped after round 1, resumed: the same run (the fresh model of
    // round 2 comes from the seeds, not from the checkpoint).
    let (stopped, saved1) = run(&m, None, Some(1));
    assert!(matches!(stopped, Err(MethodError::Interrupted)));
    assert_eq!(saved1[0].1, saved[0].1);
    let (resumed, _) = run(&m, Some(&saved1[0].1), None);
    let resumed = resumed.unwrap();
    assert_eq!(resumed.metrics, whole.metrics);
    assert_eq!(resumed.evaluations, whole.evaluations);
}

#[test]
fn what_the_identifier_sees_changes_its_fit_and_not_the_first_forward_phase() {
    let base = method("mmicrl", 1);
    let mut m = base.clone();
    m.params.continuous.as_mut().unwrap().identifier_inputs = IdentifierInputs::State;
    let (all, _) = run(&base, None, None);
    let (state, _) = run(&m, None, None);
    let (all, state) = (all.unwrap(), state.unwrap());
    let metric = |o: &RunOutput, name: &str| -> f64 {
        o.metrics
            .iter()
            .find(|x| x.iteration == 1 && x.name == name)
            .unwrap()
            .value
    };
    // Round 1's forward phase has no augmentation and φ is untouched
    // by the key: the same policies, costs and nominal data.
    for name in [
        "solver/mean_cost/code0",
        "solver/mean_cost/code1",
        "train/nominal_steps",
    ] {
        assert_eq!(metric(&all, name), metric(&state, name), "{name}");
    }
    // The CFDE fits those data without the action dims: another fit.
    assert_ne!(metric(&all, "density/nll"), metric(&state, "density/nll"));
}

#[test]
fn known_types_give_every_round_the_true_labels() {
    let ident = |known: bool| -> Vec<f64> {
        let mut m = method("mmicrl", 3);
        m.params.multi.as_mut().unwrap().known_types = known;
        let (out, _) = run(&m, None, None);
        let out = out.unwrap();
        let acc = |name: &str| -> Vec<f64> {
            out.metrics
                .iter()
                .filter(|x| x.name == name)
                .map(|x| x.value)
                .collect()
        };
        let steps = acc("recovery/ident_step_accuracy");
        assert_eq!(steps.len(), 3);
        if known {
            assert_eq!(steps, [1.0; 3]);
        }
        acc("recovery/ident_accuracy")
    };
    assert_eq!(ident(true), [1.0; 3]);
    // The random-action demonstrations of the two types are alike, so the
    // density (two epochs) does not recover the types by itself: the flag
    // is what makes the identification exact.
    let learned = ident(false);
    assert!(learned.iter().any(|&a| a < 1.0), "{learned:?}");
}

#[test]
fn unlabelled_demonstrations_match_codes_to_types_by_the_true_constraints() {
    let unlabelled = mixture_with(false);
    assert_eq!(unlabelled.labels_for_evaluation(), None);
    for name in ["mmicrl", "meicrl"] {
        let (out, _) = run_on(&method(name, 2), &unlabelled, None, None);
        let out = out.unwrap();
        // No identification accuracy without labels, but both types evaluated.
        assert!(
            !out.metrics
                .iter()
                .any(|x| x.name.starts_with("recovery/ident")),
            "{name}"
        );
        for k in 0..2 {
            let n = format!("eval/violation_rate/type{k}");
            assert_eq!(
                out.metrics.iter().filter(|x| x.name == n).count(),
                2,
                "{name}"
            );
            assert_eq!(
                out.evaluations
                    .iter()
                    .filter(|(_, e)| e.agent_type == k)
                    .count(),
                2,
                "{name}"
            );
        }
        // Each type's evaluated episodes are its matched code's, judged by
        // its own constraint, and the codes differ between the types.
        let agents: Vec<usize> = (0..2)
            .map(|k| {
                out.evaluations
                    .iter()
                    .find(|(_, e)| e.agent_type == k)
                    .unwrap()
                    .1
                    .agent
            })
            .collect();
        if name == "mmicrl" {
            assert_ne!(agents[0], agents[1]);
        } else {
            assert_eq!(agents, [0, 0]);
        }
        // Identical on a rerun.
        let (again, _) = run_on(&method(name, 2), &unlabelled, None, None);
        assert_eq!(again.unwrap().metrics, out.metrics, "{name}");
    }
    let mut m = method("mmicrl", 1);
    m.params.multi.as_mut().unwrap().known_types = true;
    let e = run_on(&m, &unlabelled, None, None)
        .0
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("need demonstrations with agent_type labels"),
        "{e}"
    );
}

#[test]
fn a_checkpoint_of_another_configuration_is_refused() {
    let (_, saved) = run(&method("mmicrl", 2), None, None);
    let (r, _) = run(&method("meicrl", 2), Some(&saved[0].1), None);
    let e = r.unwrap_err().to_string();
    assert!(e.contains("checkpoint"), "{e}");
}

#[test]
fn leaving_out_contact_forces_needs_an_environment_that_has_them() {
    let mut m = method("mmicrl", 1);
    m.params.continuous.as_mut().unwrap().identifier_inputs =
        IdentifierInputs::WithoutContactForces;
    let e = run(&m, None, None).0.unwrap_err().to_string();
    assert!(
        e.contains("needs an environment with real contact forces"),
        "{e}"
    );
}

#[test]
fn forward_last_fits_phi_to_the_untrained_policies_and_resumes_exactly() {
    let first = method("mmicrl", 2);
    let mut last = first.clone();
    last.params.continuous.as_mut().unwrap().forward_first = false;
    // Forward first with no forward steps samples round 1's nominal data
    // from the untrained policies, which is what forward last fits to.
    let mut untrained = first.clone();
    untrained.params.continuous.as_mut().unwrap().forward_steps = 0;
    let metric = |o: &RunOutput, it: u32, name: &str| -> f64 {
        o.metrics
            .iter()
            .find(|x| x.iteration == it && x.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .value
    };
    let (f, _) = run(&first, None, None);
    let (l, saved) = run(&last, None, None);
    let (u, _) = run(&untrained, None, None);
    let (f, l, u) = (f.unwrap(), l.unwrap(), u.unwrap());
    for name in [
        "train/nominal_final_x/code0",
        "density/nll",
        "train/phi_nominal/code0",
    ] {
        assert_eq!(metric(&l, 1, name), metric(&u, 1, name), "{name}");
        assert_ne!(metric(&l, 1, name), metric(&f, 1, name), "{name}");
    }
    // Its policies are then trained under that φ, and judged after.
    assert_ne!(
        metric(&l, 1, "solver/mean_cost/code0"),
        metric(&u, 1, "solver/mean_cost/code0")
    );
    // Stopped after iteration 1 and resumed: the same run.
    let (stopped, saved1) = run(&last, None, Some(1));
    assert!(matches!(stopped, Err(MethodError::Interrupted)));
    assert_eq!(saved1[0].1, saved[0].1);
    let (resumed, _) = run(&last, Some(&saved1[0].1), None);
    assert_eq!(resumed.unwrap().metrics, l.metrics);
}
