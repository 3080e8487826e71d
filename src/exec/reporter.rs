//! Progress of a sweep: the events the executor reports, and the two ways of
//! showing them: terminal bars, or one plain log line per iteration and run.

use super::progress_line;
use crate::plan::PlannedRun;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::time::Instant;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// It finished and its results are stored.
    Done,
    /// It was stopped before it finished.
    Interrupted,
    /// It ended with an error.
    Failed,
}

impl Outcome {
    /// The outcome as the store's status writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Done => "done",
            Outcome::Interrupted => "interrupted",
            Outcome::Failed => "failed",
        }
    }
}

/// What happens during a sweep, in the order the executor sees it.
#[derive(Debug, Clone, Copy)]
pub enum SweepEvent<'a> {
    /// A run started.
    Started(&'a PlannedRun),
    /// A run's latest metrics, as stored with its checkpoint.
    Metrics(&'a PlannedRun, &'a [(String, f64)]),
    /// A run finished iteration `i` of `n`.
    Progress {
        /// The run.
        run: &'a PlannedRun,
        /// Iterations done.
        i: u32,
        /// Iterations in all.
        n: u32,
    },
    /// A run ended after `wall` seconds: the `ended`-th of the sweep's `total`.
    Ended {
        /// The run.
        run: &'a PlannedRun,
        /// How it ended.
        outcome: Outcome,
        /// Runs of the sweep ended so far, this one included.
        ended: usize,
        /// Runs the sweep will run.
        total: usize,
        /// The run's wall time, in seconds.
        wall: f64,
    },
    /// A run failed with this error, now in the store.
    Failed {
        /// The run.
        run: &'a PlannedRun,
        /// The error message.
        error: &'a str,
    },
    /// One more run of the sweep is over (ended, or skipped after a stop).
    Advanced,
    /// The sweep is over.
    Finished,
}

/// Shows a sweep's progress.
pub trait Reporter {
    /// Shows one event.
    fn report(&mut self, event: SweepEvent<'_>);
}

/// Bars when `bars` (stderr is a terminal), else plain lines.
pub fn reporter(bars: bool, runs: usize) -> Box<dyn Reporter> {
    if bars {
        Box::new(Bars::new(runs))
    } else {
        Box::new(Lines::default())
    }
}

/// indicatif bars: one for the sweep, one per running run; failures printed above them.
pub struct Bars {
    mp: MultiProgress,
    sweep: ProgressBar,
    run_style: ProgressStyle,
    runs: BTreeMap<String, ProgressBar>,
}

impl Bars {
    /// Bars for a sweep of `runs` runs.
    pub fn new(runs: usize) -> Bars {
        let mp = MultiProgress::new();
        let sweep = mp.add(ProgressBar::new(runs as u64));
        sweep.set_style(
            ProgressStyle::with_template(
                "{prefix:>8} [{bar:30}] {pos}/{len} runs, {elapsed} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        sweep.set_prefix("sweep");
        let run_style =
            ProgressStyle::with_template("{prefix:>8} {msg:40} [{bar:20}] it {pos}/{len}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
        Bars {
            mp,
            sweep,
            run_style,
            runs: BTreeMap::new(),
        }
    }
}

impl Reporter for Bars {
    fn report(&mut self, event: SweepEvent<'_>) {
        match event {
            SweepEvent::Started(r) => {
                let b = self
                    .mp
                    .add(ProgressBar::new(r.config.method.params.iterations as u64));
                b.set_style(self.run_style.clone());
                b.set_prefix(r.id[..8].to_string());
                b.set_message(format!("{} {} seed {}", r.env, r.method, r.seed));
                self.runs.insert(r.id.clone(), b);
            }
            SweepEvent::Metrics(..) => {}
            SweepEvent::Progress { run, i, n } => {
                if let Some(b) = self.runs.get(&run.id) {
                    b.set_length(n as u64);
                    b.set_position(i as u64);
                }
            }
            SweepEvent::Ended { run, .. } => {
                if let Some(b) = self.runs.remove(&run.id) {
                    b.finish_and_clear();
                    self.mp.remove(&b);
                }
            }
            SweepEvent::Failed { run: r, error } => {
                let _ = self.mp.println(format!(
                    "run {} ({} {} seed {}) failed: {error}",
                    &r.id[..8],
                    r.env,
                    r.method,
                    r.seed
                ));
            }
            SweepEvent::Advanced => self.sweep.inc(1),
            SweepEvent::Finished => self.sweep.finish_and_clear(),
        }
    }
}

/// One log line per iteration and per ended run, for a stderr that is not a terminal.
#[derive(Default)]
pub struct Lines {
    started_at: BTreeMap<String, Instant>,
    latest_metrics: BTreeMap<String, Vec<(String, f64)>>,
}

impl Reporter for Lines {
    fn report(&mut self, event: SweepEvent<'_>) {
        match event {
            SweepEvent::Started(r) => {
                self.started_at.insert(r.id.clone(), Instant::now());
            }
            SweepEvent::Metrics(r, latest) => {
                self.latest_metrics.insert(r.id.clone(), latest.to_vec());
            }
            SweepEvent::Progress { run, i, n } => {
                let secs = self
                    .started_at
                    .get(&run.id)
                    .map_or(0.0, |t| t.elapsed().as_secs_f64());
                let latest = self
                    .latest_metrics
                    .get(&run.id)
                    .map_or(&[][..], Vec::as_slice);
                let line = progress_line::iteration(run, i, n, secs, latest);
                tracing::info!("{line}");
            }
            SweepEvent::Ended {
                run,
                outcome,
                ended,
                total,
                wall,
            } => {
                self.latest_metrics.remove(&run.id);
                let line = progress_line::finished(run, outcome.as_str(), ended, total, wall);
                tracing::info!("{line}");
            }
            SweepEvent::Failed { .. } | SweepEvent::Advanced | SweepEvent::Finished => {}
        }
    }
}
