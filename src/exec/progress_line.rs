//! Plain progress lines, one per iteration and one per finished run, for a
//! sweep whose stderr is not a terminal (a batch job's log, `nohup`, a
//! pipe), where progress bars draw nothing.

use crate::plan::PlannedRun;

/// The metrics a line shows: the evaluation's, at most this many.
const SHOWN: usize = 4;

/// `run 1a2b3c4d blocked-point mmicrl seed 1: iteration 3/10 (41.2 s), eval/violation_rate/type0=0.000 ...`
pub fn iteration(r: &PlannedRun, i: u32, n: u32, secs: f64, latest: &[(String, f64)]) -> String {
    let mut line = format!(
        "run {} {} {} seed {}: iteration {i}/{n} ({secs:.1} s)",
        &r.id[..8.min(r.id.len())],
        r.env,
        r.method,
        r.seed
    );
    let shown: Vec<String> = latest
        .iter()
        .filter(|(name, _)| name.starts_with("eval/"))
        .take(SHOWN)
        .map(|(name, v)| format!("{name}={v:.3}"))
        .collect();
    if !shown.is_empty() {
        line.push_str(", ");
        line.push_str(&shown.join(" "));
    }
    line
}

/// `run 1a2b3c4d ... done (5/12 runs, 83.0 s)`, or `failed`, `interrupted`.
pub fn finished(r: &PlannedRun, how: &str, ended: usize, total: usize, secs: f64) -> String {
    format!(
        "run {} {} {} seed {}: {how} ({ended}/{total} runs, {secs:.1} s)",
        &r.id[..8.min(r.id.len())],
        r.env,
        r.method,
        r.seed
    )
}
