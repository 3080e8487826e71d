//! Algorithm 2, written once: the outer loop that every method runs, over an
//! environment family's [`Phases`].
//!
//! Per outer iteration:
//! 1. (PPO-Lagrangian) the forward phase: each code's policy trains under its
//!    learned cost and its augmented reward;
//! 2. nominal episodes from the policies, codes alternating;
//! 3. (multi-modal) the identifier trains on the nominal pairs and their
//!    codes, and one round of identification splits the experts among the
//!    codes (the true labels under `known_types`, mislabelled ones in the
//!    robustness test's first round);
//! 4. φ per code on its experts against its nominal steps;
//! 5. each code's augmentation of the reward (the contrastive score or the
//!    log-posterior; none for a baseline);
//! 6. (exact tabular solver) the forward phase, under this iteration's costs;
//! 7. each true type judged with the code matched to it.
//!
//! The single-constraint baselines are the same loop with one code and no
//! identification. After every iteration but the last the engine writes one
//! checkpoint, the engine's [`Shared`] state beside the family's own; a run
//! resumed from it gives the numbers of a run never stopped.
//!
//! The families are the Gridworld's (`methods::multi` with identification,
//! `methods::single` without: the exact tabular solver) and the continuous
//! one (`methods::continuous`: PPO-Lagrangian on MuJoCo and driving).

mod phases;
mod shared;

pub use phases::{Identify, Phases};
pub use shared::Shared;

use super::kit::identify::identification_round;
use super::kit::output::push_iteration;
use super::{MethodError, Metric, RunContext};
use serde::{Deserialize, Serialize};

/// One iteration's metrics, (name, value).
pub type Metrics = Vec<(String, f64)>;

/// Where a loop reports and what it resumes from.
pub struct Hooks<'a> {
    /// Called with (iterations done, iterations) after each iteration.
    pub progress: &'a dyn Fn(u32, u32),
    /// A checkpoint this run wrote earlier.
    pub resume: Option<&'a [u8]>,
    /// Takes (iteration, state, that iteration's metrics) after each
    /// iteration but the last; an error stops the run.
    pub checkpoint: Box<CheckpointFn<'a>>,
}

/// A checkpoint sink that may refuse.
pub type CheckpointFn<'a> = dyn Fn(u32, Vec<u8>, Metrics) -> Result<(), MethodError> + 'a;

impl<'a> Hooks<'a> {
    /// The run's own: its progress callback, its checkpoint and its sink.
    pub fn of(ctx: &'a RunContext<'a>) -> Hooks<'a> {
        Hooks {
            progress: ctx.progress,
            resume: ctx.resume,
            checkpoint: Box::new(move |iter, bytes, metrics| {
                (ctx.checkpoint)(iter, bytes, metrics);
                Ok(())
            }),
        }
    }
}

/// A checkpoint as written: the engine's state and the family's.
#[derive(Serialize)]
struct Written<'a, S> {
    shared: &'a Shared,
    domain: S,
}

/// A checkpoint as read back.
#[derive(Deserialize)]
struct Read<S> {
    shared: Shared,
    domain: S,
}

/// The error of a checkpoint that cannot be read or does not fit the run.
pub fn bad_checkpoint(e: &dyn std::fmt::Display) -> MethodError {
    MethodError::Other(format!("checkpoint: {e}"))
}

/// Iteration `iter`'s metrics, as the checkpoint sink takes them.
pub fn latest(metrics: &[Metric], iter: u32) -> Metrics {
    metrics
        .iter()
        .filter(|m| m.iteration == iter)
        .map(|m| (m.name.clone(), m.value))
        .collect()
}

/// Runs Algorithm 2 with `phases` for `iterations` outer iterations from
/// `shared` (or from the checkpoint in `hooks`), stopping at the next
/// iteration once `ctx`'s cancel flag is raised.
pub fn run<P: Phases>(
    ctx: &RunContext,
    mut phases: P,
    mut shared: Shared,
    iterations: u32,
    hooks: Hooks,
) -> Result<P::Output, MethodError> {
    if let Some(bytes) = hooks.resume {
        let saved: Read<P::State> =
            serde_json::from_slice(bytes).map_err(|e| bad_checkpoint(&e))?;
        if saved.shared.iteration >= iterations || !shared.fits(&saved.shared) {
            return Err(bad_checkpoint(
                &"it does not match this run's configuration",
            ));
        }
        phases.restore(saved.domain)?;
        shared = saved.shared;
    }
    for it in shared.iteration..iterations {
        ctx.check_cancel()?;
        let iter = it + 1;
        let mut m = Metrics::new();
        iteration(&mut phases, it, iterations, &mut shared, &mut m)?;
        push_iteration(&mut shared.metrics, iter, m);
        shared.iteration = iter;
        if iter < iterations {
            let written = Written {
                shared: &shared,
                domain: phases.saved(),
            };
            let bytes = serde_json::to_vec(&written).map_err(|e| bad_checkpoint(&e))?;
            (hooks.checkpoint)(iter, bytes, latest(&shared.metrics, iter))?;
        }
        (hooks.progress)(iter, iterations);
    }
    phases.finish(shared)
}

/// The phases of outer iteration `it` (0-based), in order; the wall time
/// of each goes to the debug log (never to the store: results stay a pure
/// function of config and seed).
fn iteration<P: Phases>(
    p: &mut P,
    it: u32,
    iterations: u32,
    shared: &mut Shared,
    m: &mut Metrics,
) -> Result<(), MethodError> {
    let mut clock = PhaseClock::start();
    let forward_first = p.forward_first();
    if forward_first {
        p.forward(it, shared, m)?;
        clock.lap("forward");
    }
    let nom = p.nominal(m)?;
    clock.lap("nominal");
    let step_codes = if p.identifies() {
        p.train_identifier(it, &nom, shared, m)?;
        clock.lap("identifier");
        let codes = identify(p, it, shared, m)?;
        clock.lap("identify");
        Some(codes)
    } else {
        None
    };
    p.fit_phis(it, &nom, step_codes.as_deref(), m)?;
    clock.lap("phi");
    p.augment(&nom, m)?;
    clock.lap("augment");
    if !forward_first {
        p.forward(it, shared, m)?;
        clock.lap("forward");
    }
    p.evaluate(it + 1, iterations, shared, m)?;
    clock.lap("eval");
    tracing::debug!("iteration {}: {}", it + 1, clock.summary());
    Ok(())
}

/// One round of identification: each expert step's code; the trajectories'
/// codes and the matching of codes to types go to `shared`.
fn identify<P: Phases>(
    p: &P,
    it: u32,
    shared: &mut Shared,
    m: &mut Metrics,
) -> Result<Vec<usize>, MethodError> {
    let id = p.identification(m)?;
    let n_types = shared.agent_for_type.len();
    let round = identification_round(
        id.mp,
        id.identifier,
        it,
        &id.scores,
        &id.experts,
        p.n_codes(),
        n_types,
        &mut shared.rounds,
        &mut shared.label_rng,
        m,
    );
    shared.tcodes = round.tcodes;
    if let Some(perm) = round.agent_for_type {
        shared.agent_for_type = perm;
    }
    Ok(round.step_codes)
}

/// Seconds spent in each phase of one outer iteration, for the debug log.
struct PhaseClock {
    last: std::time::Instant,
    laps: Vec<(&'static str, f64)>,
}

impl PhaseClock {
    fn start() -> Self {
        PhaseClock {
            last: std::time::Instant::now(),
            laps: Vec::new(),
        }
    }

    fn lap(&mut self, phase: &'static str) {
        let now = std::time::Instant::now();
        self.laps
            .push((phase, now.duration_since(self.last).as_secs_f64()));
        self.last = now;
    }

    fn summary(&self) -> String {
        self.laps
            .iter()
            .map(|(p, s)| format!("{p} {s:.1}s"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
