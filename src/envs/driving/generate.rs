//! The default driving data, free of any licence: a seeded simulation of
//! leader–follower pairs on a one-lane road, written as one highD recording
//! and read back by the same importer ([`super::highd`]).
//!
//! Each pair drives alone in its lane for [`GenConfig::pair_seconds`], the
//! pairs one after the other. The **leader** tracks a target speed drawn
//! uniformly from [`GenConfig::speed_range`] and redrawn with probability
//! dt / [`GenConfig::target_seconds`] each frame: its acceleration is
//! κ (v_target − v) plus Gaussian noise σ ξ, clipped to [−2, 1.5] m/s². The
//! **follower** drives by the Intelligent Driver Model (Treiber et al. 2000),
//! a = a_max [1 − (v/v₀)⁴ − (s*/s)²], s* = s₀ + vT + vΔv / (2√(a_max b)),
//! with s the bumper-to-bumper gap; its jam distance s₀ is its type's
//! minimum gap plus [`GenConfig::margin`] (by default −10 m: it would follow
//! closer than it may), and where the IDM would leave a gap below the minimum
//! gap plus [`GenConfig::hold`] after the frame it brakes just enough to keep
//! that (a floor of −8 m/s²), so the constraint binds. Type k's followers have class `classes[k]` and
//! length `lengths[k]`. Odd pairs drive towards −x (highD's upper lanes,
//! `drivingDirection` 1), even ones towards +x.

use super::highd::{self, HighDError};
use crate::seed::{standard_normal, SeedTree};
use rand::Rng as _;
use std::fmt::Write as _;
use std::path::Path;

/// The default [`GenConfig::margin`]: followers would keep 10 m less than they may.
pub const MARGIN: f64 = -10.0;
/// The default [`GenConfig::hold`].
pub const HOLD: f64 = 0.5;

/// The generator's settings; [`GenConfig::default`] is `make driving-data`'s.
#[derive(Debug, Clone, PartialEq)]
pub struct GenConfig {
    /// Root seed of the simulation.
    pub seed: u64,
    /// Leader–follower pairs per follower type.
    pub pairs_per_type: usize,
    /// Seconds each pair drives.
    pub pair_seconds: f64,
    /// Frames per second of the written recording.
    pub frame_rate: f64,
    /// Follower class per type (highD's `class`).
    pub classes: Vec<String>,
    /// Minimum gap per type, metres.
    pub min_gaps: Vec<f64>,
    /// Follower length per type, metres.
    pub lengths: Vec<f64>,
    /// IDM jam distance above the minimum gap (negative: below it).
    pub margin: f64,
    /// The buffer above the minimum gap that the follower's brake keeps.
    pub hold: f64,
    /// IDM desired speed v₀, time headway T, a_max and comfortable braking b.
    pub idm: [f64; 4],
    /// Range, in m/s, that the leader's initial and target speeds are drawn from.
    pub speed_range: (f64, f64),
    /// Mean seconds between redraws of the leader's target speed.
    pub target_seconds: f64,
    /// Leader speed-tracking gain κ and noise σ (m/s²).
    pub leader_gain: f64,
    /// Standard deviation σ of the leader's acceleration noise, in m/s².
    pub leader_noise: f64,
}

impl Default for GenConfig {
    fn default() -> Self {
        GenConfig {
            seed: 0,
            pairs_per_type: 24,
            pair_seconds: 24.0,
            frame_rate: 25.0,
            classes: vec!["Car".into(), "Truck".into()],
            min_gaps: vec![20.0, 40.0],
            lengths: vec![4.5, 16.0],
            margin: MARGIN,
            hold: HOLD,
            idm: [50.0, 0.3, 1.5, 3.0],
            speed_range: (20.0, 33.0),
            target_seconds: 6.0,
            leader_gain: 0.4,
            leader_noise: 0.6,
        }
    }
}

/// One simulated vehicle: its frames' front position, speed and acceleration
/// along the driving direction.
struct Sim {
    front: Vec<f64>,
    speed: Vec<f64>,
    accel: Vec<f64>,
}

/// The follower's IDM acceleration at gap `s`, speed `v`, leader speed `vl`.
pub fn idm(idm: [f64; 4], s0: f64, s: f64, v: f64, vl: f64) -> f64 {
    let [v0, t, a, b] = idm;
    let star = s0 + (v * t + v * (v - vl) / (2.0 * (a * b).sqrt())).max(0.0);
    a * (1.0 - (v / v0).powi(4) - (star / s.max(0.1)).powi(2))
}

/// Simulates one pair: (leader, follower) over `n` frames.
fn simulate(cfg: &GenConfig, k: usize, n: usize, tree: &SeedTree) -> (Sim, Sim) {
    let dt = 1.0 / cfg.frame_rate;
    let mut rng = tree.rng("leader");
    let (lo, hi) = cfg.speed_range;
    let mut target = rng.gen_range(lo..hi);
    let mut vl = rng.gen_range(lo..hi);
    let (d, len_f) = (cfg.min_gaps[k], cfg.lengths[k]);
    let s0 = d + cfg.margin;
    // The follower starts at its IDM equilibrium gap behind a leader of its speed.
    let mut vf = vl;
    let mut gap = s0 + vf * cfg.idm[1] + 5.0;
    let mut xl = 200.0 + gap + len_f;
    let mut xf = 200.0;
    let mut lead = Sim {
        front: vec![],
        speed: vec![],
        accel: vec![],
    };
    let mut foll = Sim {
        front: vec![],
        speed: vec![],
        accel: vec![],
    };
    let leader_length = 4.5;
    for _ in 0..n {
        if rng.gen::<f64>() < dt / cfg.target_seconds {
            target = rng.gen_range(lo..hi);
        }
        let al = (cfg.leader_gain * (target - vl) + cfg.leader_noise * standard_normal(&mut rng))
            .clamp(-2.0, 1.5);
        let mut af = idm(cfg.idm, s0, gap, vf, vl).clamp(-8.0, cfg.idm[2]);
        // The gap after the frame, leader and follower integrated alike.
        let vl1 = (vl + al * dt).max(0.0);
        let xl1 = xl + 0.5 * (vl + vl1) * dt;
        let next_gap = |a: f64| {
            let v1 = (vf + a * dt).max(0.0);
            xl1 - leader_length - (xf + 0.5 * (vf + v1) * dt)
        };
        if next_gap(af) < d + cfg.hold {
            // The acceleration that leaves exactly the minimum gap and its buffer.
            let room = xl1 - leader_length - xf - d - cfg.hold;
            af = (2.0 * (room - vf * dt) / (dt * dt)).clamp(-8.0, af);
        }
        lead.front.push(xl);
        lead.speed.push(vl);
        lead.accel.push(al);
        foll.front.push(xf);
        foll.speed.push(vf);
        foll.accel.push(af);
        let vf1 = (vf + af * dt).max(0.0);
        xf += 0.5 * (vf + vf1) * dt;
        vf = vf1;
        xl = xl1;
        vl = vl1;
        gap = xl - leader_length - xf;
    }
    (lead, foll)
}

/// Writes recording `name` (`NN`) of the generated data into `dir`.
pub fn write(cfg: &GenConfig, dir: &Path, name: &str) -> Result<(), HighDError> {
    let io = |file: &Path, e: std::io::Error| HighDError::Io {
        file: file.display().to_string(),
        why: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let [rp, mp, tp] = highd::files(dir, name);
    for (path, text) in [rp, mp, tp].into_iter().zip(render(cfg, name)) {
        std::fs::write(&path, text).map_err(|e| io(&path, e))?;
    }
    Ok(())
}

/// The generated recording's three texts: (recordingMeta, tracksMeta, tracks).
pub fn render(cfg: &GenConfig, name: &str) -> [String; 3] {
    let n = ((cfg.pair_seconds * cfg.frame_rate).round() as usize).max(1);
    let mut meta = String::from("id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,minXVelocity,maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges\n");
    let mut tracks = String::from("frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,frontSightDistance,backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,leftPrecedingId,leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,rightFollowingId,laneId\n");
    let tree = SeedTree::new(cfg.seed);
    let n_types = cfg.classes.len();
    let mut cars = 0;
    let mut trucks = 0;
    for p in 0..cfg.pairs_per_type * n_types {
        let k = p % n_types;
        let (lead, foll) = simulate(cfg, k, n, &tree.child(&format!("pair{p}")));
        let first = (p * n + 1) as u32;
        let dir = if p % 2 == 1 { 1u8 } else { 2u8 };
        let lane = if dir == 1 { 2 } else { 5 };
        let (lid, fid) = (2 * p as u32 + 1, 2 * p as u32 + 2);
        let vehicles = [
            (lid, 4.5, "Car", &lead, 0u32, fid),
            (
                fid,
                cfg.lengths[k],
                cfg.classes[k].as_str(),
                &foll,
                lid,
                0u32,
            ),
        ];
        for (id, length, class, sim, pre, fol) in vehicles {
            if class == "Truck" {
                trucks += 1;
            } else {
                cars += 1;
            }
            let mut min_dhw = f64::INFINITY;
            let mut min_thw = f64::INFINITY;
            for f in 0..n {
                let sign = if dir == 1 { -1.0 } else { 1.0 };
                // highD's x is the box's left edge: the rear towards +x, the front towards −x.
                let x = if dir == 1 {
                    -sim.front[f]
                } else {
                    sim.front[f] - length
                };
                let (dhw, thw, pv) = if pre != 0 {
                    // Front-to-front spacing, as traffic engineering defines headway.
                    let dhw = lead.front[f] - sim.front[f];
                    let thw = if sim.speed[f] > 0.0 {
                        dhw / sim.speed[f]
                    } else {
                        0.0
                    };
                    min_dhw = min_dhw.min(dhw);
                    min_thw = min_thw.min(thw);
                    (dhw, thw, sign * lead.speed[f])
                } else {
                    (0.0, 0.0, 0.0)
                };
                let _ = writeln!(
                    tracks,
                    "{},{id},{x:.3},{:.2},{length:.2},{:.2},{:.3},0.00,{:.4},0.00,0.00,0.00,{dhw:.3},{thw:.3},0.00,{pv:.3},{pre},{fol},0,0,0,0,0,0,{lane}",
                    first + f as u32,
                    if dir == 1 { 8.0 } else { 20.0 },
                    if length > 10.0 { 2.5 } else { 1.9 },
                    sign * sim.speed[f],
                    sign * sim.accel[f],
                );
            }
            let sp = &sim.speed;
            let mean = sp.iter().sum::<f64>() / n.max(1) as f64;
            let (lo, hi) = sp
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            let fin = |v: f64| if v.is_finite() { v } else { -1.0 };
            let _ = writeln!(
                meta,
                "{id},{length:.2},{:.2},{first},{},{n},{class},{dir},{:.2},{lo:.2},{hi:.2},{mean:.2},{:.2},{:.2},-1.00,0",
                if length > 10.0 { 2.5 } else { 1.9 },
                first + n as u32 - 1,
                sim.front[n - 1] - sim.front[0],
                fin(min_dhw),
                fin(min_thw),
            );
        }
    }
    let frames = cfg.pairs_per_type * n_types * n;
    let rec = format!(
        "id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings\n{},{},0,-1.00,01.2018,Mon,08:00,{:.2},0.00,0.00,{},{cars},{trucks},6.00;9.75;13.50,19.00;22.75;26.50\n",
        name.trim_start_matches('0').parse::<u32>().unwrap_or(0),
        cfg.frame_rate,
        frames as f64 / cfg.frame_rate,
        cars + trucks,
    );
    [rec, meta, tracks]
}

/// The generated recording, parsed by the importer, without any file.
pub fn recording(cfg: &GenConfig, name: &str) -> Result<highd::Recording, HighDError> {
    let [r, m, t] = render(cfg, name);
    highd::parse(
        name,
        [
            (&format!("{name}_recordingMeta.csv"), &r),
            (&format!("{name}_tracksMeta.csv"), &m),
            (&format!("{name}_tracks.csv"), &t),
        ],
    )
}
