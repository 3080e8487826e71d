//! Resolution of a `{driving: {...}}` entry: every default filled, the data
//! read and hashed at plan time, so that a bad file is located bad input
//! rather than the failure of every run that uses it.

use super::limits;
use crate::envs::driving::{self, highd, Collision, DrivingConfig};
use crate::envs::EnvConfig;
use crate::experts::driving::DrivingExpert;
use crate::experts::ExpertConfig;
use crate::spec::{DrivingEntry, Spec, SpecError};
use serde_saphyr::Spanned;

/// Demonstrations per agent type unless the spec says otherwise.
pub const DEFAULT_DEMOS_PER_TYPE: usize = 70;

fn finite_list(
    spec: &Spec,
    v: &Spanned<Vec<f64>>,
    key: &str,
    n: Option<usize>,
) -> Result<Vec<f64>, SpecError> {
    if v.value.is_empty() || v.value.iter().any(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(spec.error_at(
            &v.referenced,
            format!("`{key}` must list finite distances > 0, one per agent type"),
            "e.g. [20, 40]",
        ));
    }
    if let Some(n) = n.filter(|&n| n != v.value.len()) {
        return Err(spec.error_at(
            &v.referenced,
            format!("`{key}` has {} entries, `classes` {n}", v.value.len()),
            "one entry per agent type in both lists",
        ));
    }
    Ok(v.value.clone())
}

fn positive(spec: &Spec, v: &Spanned<usize>, key: &str, max: usize) -> Result<usize, SpecError> {
    if v.value == 0 || v.value > max {
        return Err(spec.error_at(
            &v.referenced,
            format!("`{key}` is {}, outside 1 to {max}", v.value),
            &format!("a positive integer of at most {max}"),
        ));
    }
    Ok(v.value)
}

/// Each agent type's class and minimum gap.
fn types(spec: &Spec, e: &DrivingEntry) -> Result<(Vec<String>, Vec<f64>), SpecError> {
    let classes = match &e.classes {
        Some(c) => {
            let distinct: std::collections::BTreeSet<&String> = c.value.iter().collect();
            if c.value.is_empty()
                || c.value.iter().any(|s| s.is_empty())
                || distinct.len() != c.value.len()
            {
                return Err(spec.error_at(
                    &c.referenced,
                    "`classes` must name one distinct highD class per agent type",
                    "e.g. [Car, Truck]",
                ));
            }
            c.value.clone()
        }
        None => vec!["Car".into(), "Truck".into()],
    };
    let min_gaps = match &e.min_gaps {
        Some(v) => finite_list(spec, v, "min_gaps", Some(classes.len()))?,
        None if classes.len() == 2 => vec![20.0, 40.0],
        None => {
            return Err(spec.error_at(
                &e.data.referenced,
                "with `classes` other than two, `min_gaps` must give each type's distance",
                "`min_gaps: [...]`, one per class",
            ))
        }
    };
    Ok((classes, min_gaps))
}

/// The recordings read (names of letters and digits only, so no path).
fn recordings(spec: &Spec, e: &DrivingEntry) -> Result<Vec<String>, SpecError> {
    Ok(match &e.recordings {
        Some(r) => {
            if r.value.is_empty()
                || r.value
                    .iter()
                    .any(|n| n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric()))
            {
                return Err(spec.error_at(
                    &r.referenced,
                    "`recordings` must list recording names such as \"01\"",
                    "e.g. [\"01\", \"02\"] (letters and digits only)",
                ));
            }
            r.value.clone()
        }
        None => vec!["01".into()],
    })
}

/// The environment and its experts for a driving entry.
pub fn resolve(spec: &Spec, e: &DrivingEntry) -> Result<(EnvConfig, ExpertConfig), SpecError> {
    let (classes, min_gaps) = types(spec, e)?;
    let recordings = recordings(spec, e)?;
    let horizon = match &e.horizon {
        Some(h) => positive(spec, h, "horizon", limits::MAX_HORIZON)?,
        None => 100,
    };
    let frame_skip = match &e.frame_skip {
        Some(f) => positive(spec, f, "frame_skip", 1000)?,
        None => 5,
    };
    let accel = match &e.accel {
        Some(a) => {
            let [lo, hi] = a.value;
            if !(lo.is_finite() && hi.is_finite() && lo < 0.0 && hi > 0.0 && hi - lo <= 100.0) {
                return Err(spec.error_at(
                    &a.referenced,
                    format!("`accel` is [{lo}, {hi}]"),
                    "[min, max] in m/s² with min < 0 < max, e.g. [-5, 3]",
                ));
            }
            a.value
        }
        None => [-5.0, 3.0],
    };
    let comfort = match &e.comfort {
        Some(c) if !(c.value.is_finite() && c.value >= 0.0) => {
            return Err(spec.error_at(
                &c.referenced,
                format!("`comfort` is {}", c.value),
                "a finite weight ≥ 0, e.g. 0.05",
            ))
        }
        Some(c) => c.value,
        None => 0.05,
    };
    let per_type = match &e.demos_per_type {
        Some(n) => positive(spec, n, "demos_per_type", limits::MAX_EPISODES)?,
        None => DEFAULT_DEMOS_PER_TYPE,
    };
    let base = spec.path.parent().unwrap_or(std::path::Path::new("."));
    let dir = base.join(&e.data.value);
    let data_error = |err: String| {
        spec.error_at(
            &e.data.referenced,
            err,
            "a folder of highD recordings (NN_recordingMeta.csv, NN_tracksMeta.csv, NN_tracks.csv), relative to the spec file; `make driving-data` writes the default one",
        )
    };
    let sha256 = driving::data_hash(&dir, &recordings).map_err(|x| data_error(x.to_string()))?;
    let cfg = DrivingConfig {
        name: e.name.clone().unwrap_or_else(|| "driving".into()),
        data: dir.display().to_string(),
        recordings,
        sha256,
        classes,
        min_gaps,
        horizon,
        frame_skip,
        accel,
        comfort,
        // `absorb` is the default (docs/deviations.md item 59); `end` is
        // written as the key's absence, as in the runs from before the key.
        collision: match e.collision.unwrap_or(Collision::Absorb) {
            Collision::End => None,
            c => Some(c),
        },
    };
    check_data(&cfg).map_err(data_error)?;
    let experts = ExpertConfig::Driving(DrivingExpert {
        driving: cfg.clone(),
        per_type,
    });
    Ok((EnvConfig::Driving(cfg), experts))
}

/// Reads every recording and checks that each class has a segment long
/// enough for one episode.
fn check_data(cfg: &DrivingConfig) -> Result<(), String> {
    let dir = std::path::Path::new(&cfg.data);
    let mut counts = vec![0usize; cfg.classes.len()];
    let mut rate: Option<(String, f64)> = None;
    for r in &cfg.recordings {
        let rec = highd::read(dir, r).map_err(|e| e.to_string())?;
        match &rate {
            Some((first, f)) if *f != rec.frame_rate => {
                return Err(format!(
                    "recording {r} has {} frames per second, recording {first} {f}: all recordings need the same frame rate",
                    rec.frame_rate
                ))
            }
            _ => rate = Some((r.clone(), rec.frame_rate)),
        }
        for s in driving::segments(&rec, cfg.frames_needed()) {
            if let Some(k) = cfg.classes.iter().position(|c| *c == s.class) {
                counts[k] += 1;
            }
        }
    }
    for (k, c) in cfg.classes.iter().enumerate() {
        if counts[k] == 0 {
            return Err(format!(
                "{}: no `{c}` (agent type {k}) follows another vehicle for {} frames ({} steps of {} frames); a shorter `horizon` or `frame_skip` may find some",
                cfg.data,
                cfg.frames_needed(),
                cfg.horizon,
                cfg.frame_skip
            ));
        }
    }
    Ok(())
}
