//! Car-following segments cut from highD recordings: each a maximal run of
//! frames in which one vehicle (the follower) keeps the same `precedingId`
//! (the leader), both visible, as positions along the driving direction.

use super::highd::{self, Recording};
use super::{DrivingConfig, DrivingError};
use sha2::Digest as _;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

/// One car-following segment, per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// The recording and follower it comes from.
    pub recording: String,
    /// The follower's highD vehicle id.
    pub follower: u32,
    /// The follower's highD class.
    pub class: String,
    /// The leader's rear-bumper position along the driving direction, in metres.
    pub leader_rear: Vec<f64>,
    /// The leader's speed, in m/s.
    pub leader_speed: Vec<f64>,
    /// The follower's front-bumper position along the driving direction, in metres.
    pub follower_front: Vec<f64>,
    /// The follower's speed, in m/s.
    pub follower_speed: Vec<f64>,
    /// The follower's acceleration along its driving direction (highD's xAcceleration).
    pub follower_accel: Vec<f64>,
}

impl Segment {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.leader_rear.len()
    }
    /// Whether the segment has no frames.
    pub fn is_empty(&self) -> bool {
        self.leader_rear.is_empty()
    }
    /// The data's gap at `frame`.
    pub fn gap(&self, frame: usize) -> f64 {
        self.leader_rear[frame] - self.follower_front[frame]
    }
}

/// Every segment of at least the frames an episode needs, in (recording,
/// follower, frame) order.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenes {
    /// Frames per second of the recordings (the first recording's).
    pub frame_rate: f64,
    /// The segments, in (recording, follower, frame) order.
    pub segments: Vec<Segment>,
}

/// SHA-256 over the files of `recordings` in `dir` (each file's name and bytes).
pub fn data_hash(dir: &Path, recordings: &[String]) -> Result<String, highd::HighDError> {
    let mut h = sha2::Sha256::new();
    for r in recordings {
        for f in highd::files(dir, r) {
            let text = highd::read_text(&f)?;
            h.update(
                f.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            );
            h.update((text.len() as u64).to_le_bytes());
            h.update(text.as_bytes());
        }
    }
    Ok(hex::encode(h.finalize()))
}

/// The segments of one recording with at least `min_frames` frames.
pub fn segments(rec: &Recording, min_frames: usize) -> Vec<Segment> {
    let mut out = Vec::new();
    for t in rec.tracks.values() {
        let mut i = 0;
        while i < t.rows.len() {
            let p = t.rows[i].preceding_id;
            let Some(leader) = rec.tracks.get(&p).filter(|_| p != 0) else {
                i += 1;
                continue;
            };
            let mut seg = Segment {
                recording: rec.name.clone(),
                follower: t.id,
                class: t.class.0.clone(),
                leader_rear: vec![],
                leader_speed: vec![],
                follower_front: vec![],
                follower_speed: vec![],
                follower_accel: vec![],
            };
            while i < t.rows.len() && t.rows[i].preceding_id == p {
                let r = &t.rows[i];
                let Some(l) = leader
                    .at(r.frame)
                    .filter(|_| leader.driving_direction == t.driving_direction)
                else {
                    break;
                };
                seg.leader_rear.push(leader.rear(l));
                seg.leader_speed.push(l.x_velocity.abs());
                seg.follower_front.push(t.front(r));
                seg.follower_speed.push(r.x_velocity.abs());
                seg.follower_accel.push(t.sign() * r.x_acceleration);
                i += 1;
            }
            if seg.is_empty() {
                i += 1;
            } else if seg.len() >= min_frames {
                out.push(seg);
            }
        }
    }
    out
}

/// Reads the config's recordings (checking their hash) into scenes.
pub fn read(cfg: &DrivingConfig) -> Result<Scenes, DrivingError> {
    let dir = Path::new(&cfg.data);
    let found = data_hash(dir, &cfg.recordings)?;
    if found != cfg.sha256 {
        return Err(DrivingError::Changed {
            data: cfg.data.clone(),
            found,
            planned: cfg.sha256.clone(),
        });
    }
    let mut frame_rate = None;
    let mut all = Vec::new();
    for r in &cfg.recordings {
        let rec = highd::read(dir, r)?;
        frame_rate.get_or_insert(rec.frame_rate);
        all.extend(segments(&rec, cfg.frames_needed()));
    }
    if all.is_empty() {
        return Err(DrivingError::NoSegments {
            data: cfg.data.clone(),
            frames: cfg.frames_needed(),
            horizon: cfg.horizon,
            skip: cfg.frame_skip,
        });
    }
    Ok(Scenes {
        frame_rate: frame_rate.unwrap_or(25.0),
        segments: all,
    })
}

/// [`read`] once per process and (data, hash, segment length): every
/// environment of a run, and every run, shares the scenes.
pub fn load(cfg: &DrivingConfig) -> Result<Arc<Scenes>, DrivingError> {
    type Cache = Mutex<BTreeMap<(String, String, usize), Arc<Scenes>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (cfg.data.clone(), cfg.sha256.clone(), cfg.frames_needed());
    let cache = CACHE.get_or_init(Default::default);
    if let Some(s) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return Ok(s.clone());
    }
    let scenes = Arc::new(read(cfg)?);
    cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(key, scenes.clone());
    Ok(scenes)
}
