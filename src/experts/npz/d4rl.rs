//! Importing and exporting expert demonstrations in the D4RL `.npz` layout.

use super::*;
use crate::experts::demos::{DemoSet, DemoTrajectory};
use std::path::Path;

pub(super) const OBS: &str = "float array [N, obs_dim]";
pub(super) const ACT: &str = "float array [N, act_dim]";
pub(super) const REW: &str = "float array [N]";
pub(super) const FLAG: &str = "boolean array [N]";
pub(super) const TYPE: &str = "integer array [N], constant within each trajectory";
pub(super) const SOURCE: &str = "a string, as np.array(\"text\") gives";

/// Imports expert demonstrations from an `.npz` file in the D4RL layout.
///
/// Arrays (N steps, the observation before each action):
/// - `observations` float `[N, obs_dim]`, `actions` float `[N, act_dim]`: required;
///   any float or integer dtype, converted to f32, finite.
/// - `terminals`, `timeouts` boolean `[N]` (or integers / floats that are 0 or 1):
///   at least one is required. A trajectory ends after every step where either
///   is true; `terminated` is true when `terminals` is. Steps after the last flag
///   form a final trajectory with `terminated = false`.
/// - `rewards` float `[N]`: optional; **absent rewards are read as zeros** (the
///   learners do not use them; expert returns then read as 0), and the set's
///   `source` says so.
/// - `agent_type` integer `[N]` ≥ 0: optional; the true type per step, which must
///   be constant within a trajectory. It becomes the set's `labels` (evaluation only).
/// - `source`: optional 0-d string, the set's `source`; by default `npz:<file>`.
/// - `next_observations`, `infos/*`, `metadata/*` are ignored. Any other
///   array is skipped unread, and [`read_demos`] lists it so that the caller
///   can warn; an array whose name is within two edits of a known one (such
///   as `agent_types` or `observation`) is an error instead, since a
///   misspelt label or flag array would otherwise vanish silently.
///
/// Per-step arrays may also have shape [N, 1].
pub fn import_npz(path: &Path) -> Result<DemoSet, NpzError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| NpzProblem::Io(e.to_string()).in_file(&file))?;
    demos_from_npz_bytes(&bytes, &file)
}

/// [`import_npz`] from bytes in memory; `file` names them in errors and in the default source.
pub fn demos_from_npz_bytes(bytes: &[u8], file: &str) -> Result<DemoSet, NpzError> {
    read_demos(bytes, file).map(|r| r.set)
}

/// A demonstration set as read, with the arrays that were skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadDemos {
    /// The demonstrations read.
    pub set: DemoSet,
    /// Arrays the layout does not know, skipped unread (the ignored D4RL
    /// extras, `next_observations`, `infos/*`, `metadata/*`, not among them).
    pub skipped: Vec<String>,
}

/// [`demos_from_npz_bytes`], also listing the arrays it skipped.
pub fn read_demos(bytes: &[u8], file: &str) -> Result<ReadDemos, NpzError> {
    demos_from_entries(bytes, file).map_err(|p| p.in_file(file))
}

/// The known array within two edits of `name` (case-insensitive), if any.
pub(super) fn near_miss(name: &str) -> Option<&'static str> {
    let lower = name.to_ascii_lowercase();
    KNOWN
        .iter()
        .copied()
        .find(|k| edit_distance(&lower, k) <= 2)
}

/// Levenshtein distance over chars (a byte that is not UTF-8 reads as one
/// replacement char, one edit).
pub(super) fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, &ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Encodes a demonstration set as an uncompressed D4RL-layout `.npz` (the
/// inverse of [`demos_from_npz_bytes`] for a valid set): `observations`,
/// `actions`, `rewards` (f32), `terminals`, `timeouts` (bool; each trajectory's
/// last step has exactly one of them set), `agent_type` (int64, when labels
/// exist) and `source` (a string).
pub fn demos_to_npz(set: &DemoSet) -> Vec<u8> {
    let n: usize = set.trajectories.iter().map(DemoTrajectory::len).sum();
    let mut obs = Vec::with_capacity(n * set.obs_dim);
    let mut act = Vec::with_capacity(n * set.act_dim);
    let mut rew = Vec::with_capacity(n);
    let mut term = Vec::with_capacity(n);
    let mut tout = Vec::with_capacity(n);
    let mut types = Vec::with_capacity(n);
    for (i, t) in set.trajectories.iter().enumerate() {
        obs.extend_from_slice(&t.obs);
        act.extend_from_slice(&t.actions);
        rew.extend_from_slice(&t.rewards);
        let len = t.len();
        for s in 0..len {
            let last = s + 1 == len;
            term.push(last && t.terminated);
            tout.push(last && !t.terminated);
        }
        if let Some(labels) = &set.labels {
            let l = labels
                .get(i)
                .map_or(-1, |&l| i64::try_from(l).unwrap_or(i64::MAX));
            types.extend(std::iter::repeat_n(l, len));
        }
    }
    let mut arrays = vec![
        ("observations", NpyArray::f32(vec![n, set.obs_dim], obs)),
        ("actions", NpyArray::f32(vec![n, set.act_dim], act)),
        ("rewards", NpyArray::f32(vec![n], rew)),
        ("terminals", NpyArray::bool(vec![n], term)),
        ("timeouts", NpyArray::bool(vec![n], tout)),
    ];
    if set.labels.is_some() {
        arrays.push(("agent_type", NpyArray::i64(vec![n], types)));
    }
    arrays.push(("source", NpyArray::string(&set.source)));
    write_npz(&arrays)
}

pub(super) fn is_ignored(name: &str) -> bool {
    name == "next_observations" || name.starts_with("infos/") || name.starts_with("metadata/")
}

pub(super) const KNOWN: [&str; 7] = [
    "observations",
    "actions",
    "rewards",
    "terminals",
    "timeouts",
    "agent_type",
    "source",
];

pub(super) fn demos_from_entries(bytes: &[u8], file: &str) -> Result<ReadDemos, NpzProblem> {
    // Only the known arrays are inflated; the others are listed, unread.
    let entries = npz_entries_where(bytes, &|name| {
        name.strip_suffix(".npy")
            .is_some_and(|n| KNOWN.contains(&n))
    })?;
    let found: Vec<String> = entries.iter().map(|(n, _)| n.clone()).collect();
    let has = |name: &str| found.iter().any(|n| n == name);
    let missing = |array: &str, expected: &str| NpzProblem::Missing {
        array: array.to_string(),
        expected: expected.to_string(),
        found: found.clone(),
    };
    // Missing required arrays first (their message lists what the file holds), then strays.
    if !has("observations") {
        return Err(missing("observations", OBS));
    }
    if !has("actions") {
        return Err(missing("actions", ACT));
    }
    if !has("terminals") && !has("timeouts") {
        return Err(NpzProblem::MissingFlags {
            found: found.clone(),
        });
    }
    let skipped: Vec<String> = found
        .iter()
        .filter(|n| !KNOWN.contains(&n.as_str()) && !is_ignored(n))
        .cloned()
        .collect();
    if let Some((n, near)) = skipped.iter().find_map(|n| near_miss(n).map(|k| (n, k))) {
        return Err(NpzProblem::Unknown {
            array: n.clone(),
            near: near.to_string(),
        });
    }
    let get = |name: &str| -> Result<Option<NpyArray>, NpzProblem> {
        entries
            .iter()
            .find(|(n, _)| n == name)
            .map(|(n, d)| NpyArray::from_npy_bytes(d, n))
            .transpose()
    };

    let obs = get("observations")?.ok_or_else(|| missing("observations", OBS))?;
    let (n, obs_dim) = matrix_shape(&obs, "observations", OBS)?;
    if n == 0 {
        return Err(NpzProblem::NoSteps);
    }
    let obs = floats(&obs, "observations", OBS, obs_dim)?;
    let act = get("actions")?.ok_or_else(|| missing("actions", ACT))?;
    let (rows, act_dim) = matrix_shape(&act, "actions", ACT)?;
    same_rows("actions", rows, n)?;
    let act = floats(&act, "actions", ACT, act_dim)?;

    let mut source_note = "";
    let rewards = match get("rewards")? {
        Some(r) => {
            same_rows("rewards", vector_len(&r, "rewards", REW)?, n)?;
            floats(&r, "rewards", REW, 1)?
        }
        None => {
            source_note = " (no rewards array: rewards read as zero)";
            vec![0.0; n]
        }
    };
    let mut flag_arrays = Vec::new();
    for name in ["terminals", "timeouts"] {
        if let Some(a) = get(name)? {
            same_rows(name, vector_len(&a, name, FLAG)?, n)?;
            flag_arrays.push((name, flags(&a, name)?));
        }
    }
    if flag_arrays.is_empty() {
        return Err(NpzProblem::MissingFlags { found });
    }
    let term_at = |i: usize| {
        flag_arrays
            .iter()
            .any(|(name, f)| *name == "terminals" && f[i])
    };
    let end_at = |i: usize| flag_arrays.iter().any(|(_, f)| f[i]);
    let types = match get("agent_type")? {
        Some(a) => {
            same_rows("agent_type", vector_len(&a, "agent_type", TYPE)?, n)?;
            Some(integers(&a, "agent_type")?)
        }
        None => None,
    };
    let source = match get("source")? {
        Some(NpyArray {
            data: NpyData::Str(s),
            ..
        }) => s,
        Some(a) => {
            return Err(NpzProblem::WrongKind {
                array: "source".into(),
                descr: a.descr(),
                expected: SOURCE.into(),
            })
        }
        None => format!("npz:{file}{source_note}"),
    };

    let mut trajectories = Vec::new();
    let mut labels = Vec::new();
    let mut start = 0;
    for i in 0..n {
        if let Some(ty) = &types {
            if i > start && ty[i] != ty[start] {
                return Err(NpzProblem::TypeChanges {
                    row: i,
                    start,
                    from: ty[start],
                    to: ty[i],
                });
            }
        }
        let last = i + 1 == n;
        if end_at(i) || last {
            trajectories.push(DemoTrajectory {
                obs: obs[start * obs_dim..(i + 1) * obs_dim].to_vec(),
                actions: act[start * act_dim..(i + 1) * act_dim].to_vec(),
                rewards: rewards[start..=i].to_vec(),
                terminated: term_at(i),
            });
            if let Some(ty) = &types {
                labels.push(ty[start]);
            }
            start = i + 1;
        }
    }
    let set = DemoSet {
        obs_dim,
        act_dim,
        trajectories,
        labels: types.map(|_| labels),
        source,
    };
    Ok(ReadDemos { set, skipped })
}
