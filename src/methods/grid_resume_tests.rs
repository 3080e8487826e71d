//! The Gridworld loops stopped after an outer iteration and resumed from
//! the checkpoint they wrote: the multi-modal loop (with the flow and with
//! the classifier), the single-constraint loop, and its per-type diagnostic
//! each give exactly the numbers of a run that never stopped.

use crate::envs::gridworld::GridMap;
use crate::envs::EnvConfig;
use crate::experts::{generate, ExactExpert, Mixture};
use crate::methods::{MethodConfig, MethodError, RunContext, RunOutput};
use crate::seed::SeedTree;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

fn env() -> EnvConfig {
    EnvConfig::Gridworld(GridMap::setting(1).unwrap())
}

/// Twenty demonstrations of setting 1, ten per type.
fn mixture() -> Mixture {
    let mut cfg = ExactExpert::for_env(env(), 5);
    cfg.per_type = 10;
    let ds = generate(&cfg).unwrap();
    Mixture::select(&ds, 20, &mut SeedTree::new(5).rng("select")).unwrap()
}

fn method(name: &str, per_type: bool) -> MethodConfig {
    let m = crate::methods::lookup(name).unwrap();
    let mut params = m.defaults(crate::profile::Profile::Quick, &env()).unwrap();
    params.iterations = 3;
    params.sample_rollouts = 6;
    params.constraint.epochs = 3;
    params.per_type = per_type;
    if let Some(d) = params.multi.as_mut().and_then(|m| m.density.as_mut()) {
        d.epochs = 2;
    }
    if let Some(c) = params.multi.as_mut().and_then(|m| m.classifier.as_mut()) {
        c.epochs = 2;
    }
    MethodConfig {
        name: name.into(),
        label: name.into(),
        params,
    }
}

/// A run's result and the checkpoints it wrote, with their metrics.
type Outcome = (
    Result<RunOutput, MethodError>,
    Vec<(u32, Vec<u8>, Vec<(String, f64)>)>,
);

/// Runs `m`; `stop_after` sets the cancel flag once that iteration is done.
fn run(
    m: &MethodConfig,
    experts: &Mixture,
    resume: Option<&[u8]>,
    stop_after: Option<u32>,
) -> Outcome {
    let env = env();
    let cancel = AtomicBool::new(false);
    let saved = Mutex::new(Vec::new());
    let progress = |i: u32, _: u32| {
        if Some(i) == stop_after {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    let checkpoint =
        |i: u32, b: Vec<u8>, latest: Vec<(String, f64)>| saved.lock().unwrap().push((i, b, latest));
    let ctx = RunContext {
        env: &env,
        method: m,
        seeds: SeedTree::new(11).child("method"),
        experts,
        eval_episodes: 3,
        eval_deterministic: false,
        progress: &progress,
        cancel: &cancel,
        resume,
        checkpoint: &checkpoint,
    };
    let out = crate::methods::lookup(&m.name).unwrap().run(&ctx);
    (out, saved.into_inner().unwrap())
}

#[test]
fn interrupted_gridworld_runs_resume_to_identical_results() {
    let experts = mixture();
    for (name, per_type) in [
        ("mmicrl", false),
        ("infogail-icrl", false),
        ("meicrl", false),
        ("b2cl", true),
    ] {
        let m = method(name, per_type);
        let (whole, saved) = run(&m, &experts, None, None);
        let whole = whole.unwrap();
        // A checkpoint after each iteration but the last (of every type's
        // fit in turn with `per_type`), with that iteration's metrics.
        let expected: Vec<u32> = if per_type {
            (1..6).collect()
        } else {
            vec![1, 2]
        };
        let at: Vec<u32> = saved.iter().map(|(i, _, _)| *i).collect();
        assert_eq!(at, expected, "{name}");
        for (i, _, latest) in &saved {
            assert!(!latest.is_empty(), "{name}: no metrics with checkpoint {i}");
        }
        // Stopped after iteration 1: the same checkpoint, then interrupted.
        let (stopped, saved1) = run(&m, &experts, None, Some(1));
        assert!(matches!(stopped, Err(MethodError::Interrupted)), "{name}");
        assert_eq!(saved1.len(), 1, "{name}");
        assert_eq!(saved1[0].1, saved[0].1, "{name}: checkpoints differ");
        // Resumed from every checkpoint: the uninterrupted run's numbers.
        for (k, (i, bytes, _)) in saved.iter().enumerate() {
            let (resumed, later) = run(&m, &experts, Some(bytes), None);
            let resumed = resumed.unwrap();
            let rest: Vec<u32> = later.iter().map(|(j, _, _)| *j).collect();
            assert_eq!(rest, at[k + 1..], "{name}: after {i}");
            for ((_, a, _), (_, b, _)) in later.iter().zip(&saved[k + 1..]) {
                assert_eq!(a, b, "{name}: later checkpoints differ after {i}");
            }
            assert_eq!(resumed.metrics, whole.metrics, "{name}: after {i}");
            assert_eq!(resumed.evaluations, whole.evaluations, "{name}: after {i}");
            assert_eq!(resumed.artifacts, whole.artifacts, "{name}: after {i}");
        }
    }
}

#[test]
fn a_checkpoint_of_another_method_is_refused() {
    let experts = mixture();
    let (_, multi) = run(&method("mmicrl", false), &experts, None, None);
    let (_, single) = run(&method("meicrl", false), &experts, None, None);
    let (r, _) = run(&method("meicrl", false), &experts, Some(&multi[0].1), None);
    assert!(matches!(r, Err(MethodError::Other(e)) if e.starts_with("checkpoint")));
    let (r, _) = run(&method("mmicrl", false), &experts, Some(&single[0].1), None);
    assert!(matches!(r, Err(MethodError::Other(e)) if e.starts_with("checkpoint")));
    let (r, _) = run(
        &method("infogail-icrl", false),
        &experts,
        Some(&multi[0].1),
        None,
    );
    assert!(matches!(r, Err(MethodError::Other(e)) if e.starts_with("checkpoint")));
}
