//! The executor: runs every planned run that is not done, in a rayon pool,
//! reporting progress (see [`reporter`]); one writer (this thread) puts
//! results into the store. A failing run records its error and the sweep
//! goes on; Ctrl-C stops cleanly.

pub mod progress_line;
pub mod reporter;
pub mod signals;

use crate::experts::{self, ExpertConfig, ExpertData, ExpertDataset, Mixture};
use crate::methods::{self, MethodError, RunContext, RunOutput};
use crate::plan::{filter, PlannedRun, RunConfig};
use crate::seed::SeedTree;
use crate::store::{Provenance, RunState, Store, StoreError};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use reporter::{Outcome, SweepEvent};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The rayon pool could not be built; why.
    #[error("cannot build the thread pool: {0}")]
    Pool(String),
    /// A stored expert dataset does not decode, or a new one does not encode.
    #[error("expert dataset {key} in the store is unreadable: {why}")]
    BadArtifact {
        /// The dataset's key.
        key: String,
        /// What failed.
        why: String,
    },
}

/// What the plan's status column says about a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Not in the store yet.
    New,
    /// In the store, not started.
    Queued,
    /// Marked running (by this or another process).
    Running,
    /// Done under this code version.
    Done,
    /// Done under another code version (git commit).
    Stale,
    /// Ended with an error.
    Failed,
    /// Stopped before it finished (a signal, or its process died).
    Interrupted,
}

impl Status {
    /// The status as the plan's status column writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::New => "new",
            Status::Queued => "queued",
            Status::Running => "running",
            Status::Done => "done",
            Status::Stale => "stale",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// The status of a run whose stored state is `state` (`None`: not stored), for a binary
/// built at commit `commit`: a done run of another commit is stale.
pub fn status_of(state: Option<&RunState>, commit: &str) -> Status {
    match state {
        None => Status::New,
        Some(s) => match s.status.as_str() {
            "done" if s.git_commit.as_deref().is_some_and(|c| c != commit) => Status::Stale,
            "done" => Status::Done,
            "running" => Status::Running,
            "failed" => Status::Failed,
            "interrupted" => Status::Interrupted,
            _ => Status::Queued,
        },
    }
}

/// What `run` will do with a run's kept checkpoint: continue from it when
/// this very binary wrote it, else start the run again (see [`execute`]).
/// `None` when no checkpoint is kept.
pub fn checkpoint_note(state: Option<&RunState>, binary: &str) -> Option<(i64, bool)> {
    let (iteration, by) = state?.checkpoint.as_ref()?;
    Some((*iteration, by == binary))
}

/// How a sweep runs: its parallelism, the runs it selects, and its display.
#[derive(Debug, Clone)]
pub struct ExecOptions {
    /// Runs at once (threads of the pool; at least 1).
    pub jobs: usize,
    /// Run again the runs done under another code version.
    pub rerun_stale: bool,
    /// Only the runs these filters select.
    pub filters: Vec<filter::Filter>,
    /// Draw progress bars (off in tests and when stderr is not a terminal).
    pub progress: bool,
}

/// What a sweep did, in counts.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Summary {
    /// Runs the filters selected.
    pub selected: usize,
    /// Selected runs already done.
    pub already_done: usize,
    /// Selected stale runs kept because `rerun_stale` was off.
    pub stale_kept: usize,
    /// Runs finished in this sweep.
    pub done: usize,
    /// Runs that failed in this sweep: (run id, error).
    pub failed: Vec<(String, String)>,
    /// Runs interrupted or skipped after a stop.
    pub interrupted: usize,
    /// Expert datasets generated in this sweep.
    pub experts_generated: usize,
    /// Runs that continued from a stored checkpoint instead of iteration 0.
    pub resumed: usize,
    /// Wall time of the whole sweep, in seconds.
    pub wall_seconds: f64,
}

enum Event {
    Started(String),
    Progress(String, u32, u32),
    Checkpoint(String, u32, Vec<u8>, Vec<(String, f64)>),
    Finished(String, Result<RunOutput, MethodError>, f64),
    Skipped,
}

/// The expert dataset of `cfg` from the store, if it was made before (under
/// its key, or under the key that run-config schema 1 gave it). Grid
/// datasets are JSON; demonstration sets are `.npz` bytes (exportable as they
/// are) with their quality rows under a second key.
pub fn stored_experts(store: &Store, cfg: &ExpertConfig) -> Result<Option<ExpertData>, ExecError> {
    match stored_experts_at(store, cfg, &cfg.key())? {
        Some(d) => Ok(Some(d)),
        None => stored_experts_at(store, cfg, &cfg.schema1_key()),
    }
}

/// The dataset of `cfg` stored under `key`, with its quality rows.
fn stored_experts_at(
    store: &Store,
    cfg: &ExpertConfig,
    key: &str,
) -> Result<Option<ExpertData>, ExecError> {
    let key = key.to_string();
    let bad = |why: String| ExecError::BadArtifact {
        key: key.clone(),
        why,
    };
    let Some(bytes) = store.keyed_artifact(&key)? else {
        return Ok(None);
    };
    if let ExpertConfig::Exact(_) = cfg {
        return serde_json::from_slice::<ExpertDataset>(&bytes)
            .map(|d| Some(ExpertData::Grid(d)))
            .map_err(|e| bad(e.to_string()));
    }
    let set = experts::demos::DemoSet::from_bytes(&bytes).map_err(|e| bad(e.to_string()))?;
    let quality = match store.keyed_artifact(&format!("{key}/quality"))? {
        Some(q) => serde_json::from_slice(&q).map_err(|e| bad(format!("quality: {e}")))?,
        None => vec![],
    };
    Ok(Some(ExpertData::Demos { set, quality }))
}

/// Stores a freshly made dataset under its config's key (one transaction each).
pub fn store_experts(store: &Store, cfg: &ExpertConfig, d: &ExpertData) -> Result<(), ExecError> {
    let key = cfg.key();
    let cfg_json = serde_json::to_string(cfg).unwrap_or_default();
    let bad = |why: String| ExecError::BadArtifact {
        key: key.clone(),
        why,
    };
    match d {
        ExpertData::Grid(g) => {
            let bytes = serde_json::to_vec(g).map_err(|e| bad(e.to_string()))?;
            store.put_keyed_artifact(&key, "expert_dataset", &bytes, &cfg_json)?;
        }
        ExpertData::Demos { set, quality } => {
            // Quality first: a dataset key never exists without its quality rows.
            let q = serde_json::to_vec(quality).map_err(|e| bad(e.to_string()))?;
            store.put_keyed_artifact(&cfg.quality_key(), "expert_quality", &q, &cfg_json)?;
            let bytes = set.to_bytes().map_err(|e| bad(e.to_string()))?;
            store.put_keyed_artifact(&key, "demo_set_npz", &bytes, &cfg_json)?;
        }
    }
    Ok(())
}

/// Copies into `to` each dataset of `needed` that `to` lacks and `from` holds
/// (its quality rows with it), so that another store's experts, a pure function
/// of their config, need not be trained again. Returns the number copied.
pub fn copy_experts(
    from: &Store,
    to: &Store,
    needed: &BTreeMap<String, ExpertConfig>,
) -> Result<usize, ExecError> {
    let mut copied = 0;
    for cfg in needed.values() {
        if stored_experts(to, cfg)?.is_some() {
            continue;
        }
        if let Some(d) = stored_experts(from, cfg)? {
            store_experts(to, cfg, &d)?;
            copied += 1;
        }
    }
    Ok(copied)
}

/// The expert datasets a sweep needs, loaded or made.
pub struct Experts {
    /// The datasets by expert key.
    pub datasets: BTreeMap<String, Arc<ExpertData>>,
    /// Keys whose generation failed, with the error (their runs fail with it).
    pub errors: BTreeMap<String, String>,
    /// Datasets generated (rather than loaded) in this call.
    pub generated: usize,
    /// Agent types whose training continued from a checkpoint in this call.
    pub continued: usize,
}

/// Loads every dataset of `needed` from the store, generating (in the pool,
/// in parallel) and storing the missing ones. A dataset that fails its
/// quality gate is reported, not stored.
pub fn ensure_experts(
    store: &Store,
    needed: &BTreeMap<String, ExpertConfig>,
    pool: &rayon::ThreadPool,
    progress: bool,
) -> Result<Experts, ExecError> {
    let mut out = Experts {
        datasets: BTreeMap::new(),
        errors: BTreeMap::new(),
        generated: 0,
        continued: 0,
    };
    let mut missing = Vec::new();
    for (key, cfg) in needed {
        match stored_experts(store, cfg)? {
            Some(d) => {
                out.datasets.insert(key.clone(), Arc::new(d));
            }
            None => missing.push((key.clone(), cfg.clone())),
        }
    }
    if missing.is_empty() {
        return Ok(out);
    }
    tracing::info!("generating {} expert dataset(s)", missing.len());
    let mp = if progress {
        MultiProgress::new()
    } else {
        MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
    };
    let style = ProgressStyle::with_template(
        "{prefix:>8} {msg:32} [{bar:24}] {pos}/{len} steps, {elapsed} (eta {eta})",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    // Each dataset goes into the store as soon as it is made (this thread is
    // the one writer), so an interrupted experts phase keeps the finished ones;
    // a learned expert's training saves its state after every selection round,
    // and continues from the state this binary saved.
    let binary = binary_identity();
    let mut resumes = BTreeMap::new();
    for (key, cfg) in &missing {
        if let ExpertConfig::Learned(_) = cfg {
            let saved = store.expert_checkpoints(key, &binary)?;
            for (k, (round, _)) in &saved {
                tracing::info!(
                    "experts of {} type {k}: continuing after round {round}",
                    cfg.env().label()
                );
            }
            out.continued += saved.len();
            resumes.insert(
                key.clone(),
                saved.into_iter().map(|(k, (_, s))| (k, s)).collect(),
            );
        }
    }
    let (tx, rx) = mpsc::channel::<ExpertMsg>();
    let mut first_err: Option<ExecError> = None;
    std::thread::scope(|scope| {
        scope.spawn(|| {
            pool.install(|| {
                use rayon::prelude::*;
                missing.into_par_iter().for_each_with(tx, |tx, (k, c)| {
                    let sender = std::sync::Mutex::new(tx.clone());
                    let save = |t: usize, round: usize, state: Vec<u8>| {
                        if let Ok(s) = sender.lock() {
                            let _ = s.send(ExpertMsg::Checkpoint(k.clone(), t, round, state));
                        }
                    };
                    let checkpoints = experts::continuous::Checkpoints {
                        resume: resumes.get(&k).cloned().unwrap_or_default(),
                        save: &save,
                    };
                    let bar = mp.add(ProgressBar::new(1));
                    bar.set_style(style.clone());
                    bar.set_prefix("experts");
                    bar.set_message(c.env().label().to_string());
                    // Types train in parallel: the bar shows their sum.
                    let per_type = std::sync::Mutex::new(BTreeMap::<usize, (u64, u64)>::new());
                    let progress = |k, done, total| {
                        if let Ok(mut m) = per_type.lock() {
                            m.insert(k, (done, total));
                            bar.set_length(m.values().map(|v| v.1).sum());
                            bar.set_position(m.values().map(|v| v.0).sum());
                        }
                    };
                    let d = experts::generate_any(&c, &progress, &checkpoints);
                    bar.finish_and_clear();
                    // The receiver lives until every sender is gone.
                    let _ = tx.send(ExpertMsg::Made(Box::new((k, c, d))));
                });
            })
        });
        for msg in rx {
            if first_err.is_some() {
                continue;
            }
            let (key, cfg, d) = match msg {
                ExpertMsg::Checkpoint(key, t, round, state) => {
                    if let Err(e) = store.put_expert_checkpoint(&key, t, round, &binary, &state) {
                        first_err = Some(e.into());
                    }
                    continue;
                }
                ExpertMsg::Made(made) => *made,
            };
            match d {
                Ok(d) => {
                    if let Err(e) = store_experts(store, &cfg, &d)
                        .and_then(|()| Ok(store.delete_expert_checkpoints(&key)?))
                    {
                        first_err = Some(e);
                        continue;
                    }
                    for q in d.quality() {
                        tracing::info!(
                            "expert {} type {}: return {:.3}, violations {:.0}%, reach {:.0}%",
                            cfg.env().label(),
                            q.agent_type,
                            q.mean_return,
                            100.0 * q.violation_rate,
                            100.0 * q.reach_rate
                        );
                    }
                    out.generated += 1;
                    out.datasets.insert(key, Arc::new(d));
                }
                Err(e) => {
                    tracing::error!("experts of {}: {e}", cfg.env().label());
                    out.errors.insert(key, e.to_string());
                }
            }
        }
    });
    if let Some(e) = first_err {
        return Err(e);
    }
    Ok(out)
}

/// What the expert workers send the store's writer.
enum ExpertMsg {
    /// A training checkpoint: dataset key, agent type, round, state.
    Checkpoint(String, usize, usize, Vec<u8>),
    /// A dataset made (or its failure).
    Made(
        Box<(
            String,
            ExpertConfig,
            Result<ExpertData, experts::ExpertError>,
        )>,
    ),
}

/// Runs one run: a pure function of its config and the expert dataset.
pub fn run_one(
    config: &RunConfig,
    data: &ExpertData,
    progress: &(dyn Fn(u32, u32) + Sync),
    cancel: &AtomicBool,
    resume: Option<&[u8]>,
    checkpoint: &methods::CheckpointSink<'_>,
) -> Result<RunOutput, MethodError> {
    let seeds = SeedTree::new(config.seed);
    let mut rng = seeds.rng("mixture");
    let mixture = match data {
        ExpertData::Grid(d) => Mixture::select(d, config.expert_rollouts, &mut rng)
            .map_err(|e| MethodError::Other(e.to_string()))?,
        ExpertData::Demos { set, .. } => {
            Mixture::select_demos(set, config.expert_rollouts, config.env.n_types(), &mut rng)
                .map_err(|e| MethodError::Other(e.to_string()))?
        }
    };
    let method = methods::lookup(&config.method.name)
        .ok_or_else(|| MethodError::Other(format!("unknown method `{}`", config.method.name)))?;
    let ctx = RunContext {
        env: &config.env,
        method: &config.method,
        seeds: seeds.child("method"),
        experts: &mixture,
        eval_episodes: config.eval.episodes_per_type,
        eval_deterministic: config.eval.deterministic,
        progress,
        cancel,
        resume,
        checkpoint,
    };
    method.run(&ctx)
}

/// Runs every selected run that is not done (nor stale, unless
/// `rerun_stale`), experts first; results go into the store as they come.
pub fn execute(
    store: &Store,
    runs: &[PlannedRun],
    opts: &ExecOptions,
    cancel: Arc<AtomicBool>,
) -> Result<Summary, ExecError> {
    let start = Instant::now();
    let _lock = store.lock_for_runs()?;
    let abandoned = store.recover_abandoned()?;
    if abandoned > 0 {
        tracing::warn!(
            "{abandoned} run(s) were left running by a process that stopped; they will run again"
        );
    }
    let prov = Provenance::current();
    let mut summary = Summary::default();
    let todo = select_todo(store, runs, opts, &prov, &mut summary)?;
    if todo.is_empty() {
        summary.wall_seconds = start.elapsed().as_secs_f64();
        return Ok(summary);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| ExecError::Pool(e.to_string()))?;

    // Experts first: each distinct dataset generated once, in parallel, then shared.
    let mut needed: BTreeMap<String, ExpertConfig> = BTreeMap::new();
    for r in &todo {
        needed
            .entry(r.config.experts.key())
            .or_insert_with(|| r.config.experts.clone());
    }
    let made = ensure_experts(store, &needed, &pool, opts.progress)?;
    summary.experts_generated = made.generated;
    let (datasets, expert_errors) = (made.datasets, made.errors);

    let mut sweep = Sweep {
        store,
        prov: &prov,
        binary: binary_identity(),
        by_id: todo.iter().map(|r| (r.id.as_str(), *r)).collect(),
        reporter: reporter::reporter(opts.progress, todo.len()),
        ended: 0,
        total: todo.len(),
        summary,
    };
    let resumes = read_resumes(store, &todo, &sweep.binary)?;
    sweep.summary.resumed = resumes.len();

    std::thread::scope(|scope| -> Result<(), ExecError> {
        let (tx, rx) = mpsc::channel::<Event>();
        let work = Work {
            datasets: &datasets,
            expert_errors: &expert_errors,
            resumes: &resumes,
            cancel: &cancel,
        };
        let todo_ref = &todo;
        let pool = &pool;
        scope.spawn(move || {
            pool.scope(|s| {
                for r in todo_ref.iter() {
                    let tx = tx.clone();
                    s.spawn(move |_| work.attempt(r, &tx));
                }
            });
            drop(tx);
        });
        for ev in rx {
            sweep.record(ev)?;
        }
        Ok(())
    })?;
    sweep.reporter.report(SweepEvent::Finished);
    let mut summary = sweep.summary;
    summary.wall_seconds = start.elapsed().as_secs_f64();
    Ok(summary)
}

/// The runs to do, in order, counting the selected, done and kept-stale ones.
fn select_todo<'r>(
    store: &Store,
    runs: &'r [PlannedRun],
    opts: &ExecOptions,
    prov: &Provenance,
    summary: &mut Summary,
) -> Result<Vec<&'r PlannedRun>, ExecError> {
    let states = store.run_states()?;
    let mut todo: Vec<&PlannedRun> = Vec::new();
    for r in runs
        .iter()
        .filter(|r| filter::any_matches(&opts.filters, r))
    {
        summary.selected += 1;
        match status_of(states.get(&r.id), &prov.git_commit) {
            Status::Done => summary.already_done += 1,
            Status::Stale if !opts.rerun_stale => summary.stale_kept += 1,
            _ => todo.push(r),
        }
    }
    Ok(todo)
}

/// Checkpoints of earlier attempts, read here (the store stays on this
/// thread); only this very binary's are used, since a run is a pure
/// function of its config, its seed and the code.
fn read_resumes(
    store: &Store,
    todo: &[&PlannedRun],
    binary: &str,
) -> Result<BTreeMap<String, Vec<u8>>, ExecError> {
    let mut resumes: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    for r in todo {
        if let Some(c) = store.checkpoint(&r.id)? {
            if c.binary == binary {
                tracing::info!("run {} resumes after iteration {}", &r.id[..8], c.iteration);
                resumes.insert(r.id.clone(), c.state);
            } else {
                tracing::warn!(
                    "run {}: its checkpoint (iteration {}) was written by another build; it starts again from iteration 0",
                    &r.id[..8],
                    c.iteration
                );
            }
        }
    }
    Ok(resumes)
}

/// What a worker needs to attempt a run.
#[derive(Clone, Copy)]
struct Work<'a> {
    datasets: &'a BTreeMap<String, Arc<ExpertData>>,
    expert_errors: &'a BTreeMap<String, String>,
    resumes: &'a BTreeMap<String, Vec<u8>>,
    cancel: &'a AtomicBool,
}

impl Work<'_> {
    /// Runs one run on a worker thread, sending its events to the writer.
    fn attempt(&self, r: &PlannedRun, tx: &mpsc::Sender<Event>) {
        if self.cancel.load(Ordering::SeqCst) {
            let _ = tx.send(Event::Skipped);
            return;
        }
        let key = r.config.experts.key();
        let _ = tx.send(Event::Started(r.id.clone()));
        let t0 = Instant::now();
        let res = match (self.datasets.get(&key), self.expert_errors.get(&key)) {
            (Some(d), _) => self.run_with(r, d, tx),
            (None, Some(e)) => Err(MethodError::Other(format!("expert generation failed: {e}"))),
            (None, None) => Err(MethodError::Other("no expert dataset".into())),
        };
        let _ = tx.send(Event::Finished(
            r.id.clone(),
            res,
            t0.elapsed().as_secs_f64(),
        ));
    }

    /// [`run_one`] with its progress and checkpoints sent to the writer; a
    /// panic inside a method is that run's failure, not the sweep's.
    fn run_with(
        &self,
        r: &PlannedRun,
        d: &ExpertData,
        tx: &mpsc::Sender<Event>,
    ) -> Result<RunOutput, MethodError> {
        let id = r.id.clone();
        let txp = std::sync::Mutex::new(tx.clone());
        let progress = move |i: u32, n: u32| {
            if let Ok(t) = txp.lock() {
                let _ = t.send(Event::Progress(id.clone(), i, n));
            }
        };
        let id = r.id.clone();
        let txc = std::sync::Mutex::new(tx.clone());
        let checkpoint = move |i: u32, state: Vec<u8>, latest: Vec<(String, f64)>| {
            if let Ok(t) = txc.lock() {
                let _ = t.send(Event::Checkpoint(id.clone(), i, state, latest));
            }
        };
        let resume = self.resumes.get(&r.id).map(Vec::as_slice);
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_one(&r.config, d, &progress, self.cancel, resume, &checkpoint)
        })) {
            Ok(r) => r,
            Err(p) => Err(MethodError::Other(format!(
                "panicked: {}",
                panic_message(&p)
            ))),
        }
    }
}

/// The writer's side of a sweep: the store, the reporter and the summary.
struct Sweep<'a> {
    store: &'a Store,
    prov: &'a Provenance,
    binary: String,
    by_id: BTreeMap<&'a str, &'a PlannedRun>,
    reporter: Box<dyn reporter::Reporter>,
    ended: usize,
    total: usize,
    summary: Summary,
}

impl Sweep<'_> {
    /// Records one event of a worker in the store, and reports it.
    fn record(&mut self, ev: Event) -> Result<(), ExecError> {
        match ev {
            Event::Started(id) => {
                self.store.mark_running(&id, self.prov)?;
                self.reporter
                    .report(SweepEvent::Started(self.by_id[id.as_str()]));
            }
            Event::Checkpoint(id, i, state, latest) => {
                self.store
                    .put_checkpoint(&id, i, &self.binary, &state, &latest)?;
                self.reporter
                    .report(SweepEvent::Metrics(self.by_id[id.as_str()], &latest));
            }
            Event::Progress(id, i, n) => {
                let run = self.by_id[id.as_str()];
                self.reporter.report(SweepEvent::Progress { run, i, n });
            }
            Event::Finished(id, res, wall) => self.finished(&id, res, wall)?,
            Event::Skipped => {
                self.summary.interrupted += 1;
                self.reporter.report(SweepEvent::Advanced);
            }
        }
        Ok(())
    }

    /// A run's end: its outcome into the store and the summary.
    fn finished(
        &mut self,
        id: &str,
        res: Result<RunOutput, MethodError>,
        wall: f64,
    ) -> Result<(), ExecError> {
        let r = self.by_id[id];
        self.ended += 1;
        let outcome = match &res {
            Ok(_) => Outcome::Done,
            Err(MethodError::Interrupted) => Outcome::Interrupted,
            Err(_) => Outcome::Failed,
        };
        self.reporter.report(SweepEvent::Ended {
            run: r,
            outcome,
            ended: self.ended,
            total: self.total,
            wall,
        });
        match res {
            Ok(out) => {
                self.store.finish_run(id, &out, wall)?;
                self.summary.done += 1;
            }
            Err(MethodError::Interrupted) => {
                let why = match signals::received() {
                    Some(s) => format!("interrupted by {}", s.as_str()),
                    None => "interrupted".to_string(),
                };
                self.store.mark_ended(id, "interrupted", &why, wall)?;
                self.summary.interrupted += 1;
            }
            Err(e) => {
                let msg = e.to_string();
                self.store.mark_ended(id, "failed", &msg, wall)?;
                self.reporter.report(SweepEvent::Failed {
                    run: r,
                    error: &msg,
                });
                self.summary.failed.push((id.to_string(), msg));
            }
        }
        self.reporter.report(SweepEvent::Advanced);
        Ok(())
    }
}

/// SHA-256 of the running executable: checkpoints are only valid for the
/// build that wrote them. Falls back to the build's git provenance.
pub fn binary_identity() -> String {
    static ID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        std::env::current_exe()
            .and_then(std::fs::read)
            .map(|b| crate::store::sha256_hex(&b))
            .unwrap_or_else(|_| {
                let p = Provenance::current();
                format!("git:{}:{}", p.git_commit, p.git_dirty)
            })
    })
    .clone()
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}
