use super::generate::{self, GenConfig};
use super::highd::{self, HighDError};
use super::*;
use crate::envs::{Action, Environment};

const REC: &str = "id,frameRate,locationId,speedLimit,numVehicles\n1,10,2,-1.00,3\n";
const META: &str = "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection\n\
1,5.00,2.0,1,4,4,Car,2\n\
2,15.00,2.5,1,4,4,Truck,2\n\
3,4.00,1.8,1,2,2,Car,1\n";
const TRACKS: &str =
    "frame,id,x,y,width,height,xVelocity,xAcceleration,precedingId,dhw,thw,laneId\n\
1,1,100.00,20.0,5.00,2.0,20.00,0.50,0,0.00,0.00,5\n\
2,1,102.00,20.0,5.00,2.0,20.05,0.50,0,0.00,0.00,5\n\
3,1,104.01,20.0,5.00,2.0,20.10,0.50,0,0.00,0.00,5\n\
4,1,106.02,20.0,5.00,2.0,20.15,0.50,0,0.00,0.00,5\n\
1,2,60.00,20.0,15.00,2.5,19.00,-1.00,1,40.00,2.11,5\n\
2,2,61.90,20.0,15.00,2.5,18.90,-1.00,1,40.10,2.12,5\n\
3,2,63.79,20.0,15.00,2.5,18.80,-1.00,1,40.22,2.14,5\n\
4,2,65.67,20.0,15.00,2.5,18.70,-1.00,1,40.35,2.16,5\n\
1,3,300.00,8.0,4.00,1.8,-30.00,0.20,0,0.00,0.00,2\n\
2,3,297.00,8.0,4.00,1.8,-30.02,0.20,0,0.00,0.00,2\n";

fn parse(rec: &str, meta: &str, tracks: &str) -> Result<highd::Recording, HighDError> {
    highd::parse(
        "01",
        [
            ("01_recordingMeta.csv", rec),
            ("01_tracksMeta.csv", meta),
            ("01_tracks.csv", tracks),
        ],
    )
}

#[test]
fn a_hand_written_recording_is_read_with_positions_along_the_driving_direction() {
    let r = parse(REC, META, TRACKS).unwrap();
    assert_eq!(r.frame_rate, 10.0);
    assert_eq!(r.tracks.len(), 3);
    let (lead, truck, other) = (&r.tracks[&1], &r.tracks[&2], &r.tracks[&3]);
    assert_eq!(truck.class.0, "Truck");
    assert_eq!(truck.rows.len(), 4);
    assert_eq!(truck.at(3).unwrap().x, 63.79);
    assert_eq!(truck.at(3).unwrap().preceding_id, 1);
    assert!(truck.at(5).is_none());
    // Towards +x the box's left edge is the rear: front = x + length.
    assert_eq!(truck.front(truck.at(1).unwrap()), 75.0);
    assert_eq!(lead.rear(lead.at(1).unwrap()), 100.0);
    // Towards −x it is the front: front = −x, the rear 4 m behind it.
    assert_eq!(other.front(other.at(1).unwrap()), -300.0);
    assert_eq!(other.rear(other.at(1).unwrap()), -304.0);
    // One segment: the truck behind the car over all four frames.
    let segs = segments(&r, 4);
    assert_eq!(segs.len(), 1);
    let s = &segs[0];
    assert_eq!((s.follower, s.class.as_str(), s.len()), (2, "Truck", 4));
    assert!((s.gap(0) - 25.0).abs() < 1e-12);
    assert!((s.gap(3) - (106.02 - 80.67)).abs() < 1e-9);
    assert_eq!(s.follower_accel[0], -1.0);
    assert!(segments(&r, 5).is_empty());
}

/// (file index, find, replace, expected line, expected column, a word of the message).
type Variant = (
    usize,
    &'static str,
    &'static str,
    usize,
    &'static str,
    &'static str,
);

#[test]
fn ten_malformed_variants_each_give_their_located_error() {
    let variants: [Variant; 10] = [
        // A number that is not one.
        (2, "63.79,20.0", "63.7x,20.0", 8, "x", "finite number"),
        // A missing column.
        (2, ",dhw,", ",dhx,", 1, "dhw", "no column"),
        // A row with one field too few.
        (
            2,
            "4,2,65.67,20.0,15.00,2.5,18.70,-1.00,1,40.35,2.16,5",
            "4,2,65.67,20.0,15.00,2.5,18.70,-1.00,1,40.35,5",
            9,
            "",
            "fields",
        ),
        // A gap in a vehicle's frames.
        (
            2,
            "3,2,63.79",
            "5,2,63.79",
            8,
            "frame",
            "follows its frame 2",
        ),
        // A vehicle missing from tracksMeta.
        (
            2,
            "2,3,297.00",
            "2,9,297.00",
            11,
            "id",
            "not in the recording",
        ),
        // A preceding vehicle that does not exist.
        (
            2,
            "18.90,-1.00,1,40.10",
            "18.90,-1.00,7,40.10",
            7,
            "precedingId",
            "vehicle 7",
        ),
        // A negative headway.
        (
            2,
            "18.80,-1.00,1,40.22",
            "18.80,-1.00,1,-40.22",
            8,
            "dhw",
            "≥ 0",
        ),
        // A driving direction highD does not have.
        (1, "Truck,2", "Truck,3", 3, "drivingDirection", "1 (towards"),
        // A class that is not a name.
        (1, "Car,1", "C-r,1", 4, "class", "class name"),
        // A frame rate of zero.
        (0, "1,10,2", "1,0,2", 2, "frameRate", "frames per second"),
    ];
    let files = ["01_recordingMeta.csv", "01_tracksMeta.csv", "01_tracks.csv"];
    for (i, (file, find, replace, line, column, word)) in variants.into_iter().enumerate() {
        let mut texts = [REC.to_string(), META.to_string(), TRACKS.to_string()];
        assert!(texts[file].contains(find), "variant {i}: `{find}`");
        texts[file] = texts[file].replacen(find, replace, 1);
        let err = parse(&texts[0], &texts[1], &texts[2]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with(files[file]), "variant {i}: {msg}");
        assert!(msg.contains(&format!("line {line}")), "variant {i}: {msg}");
        assert!(
            msg.contains(&format!("`{column}`")) || column.is_empty(),
            "variant {i}: {msg}"
        );
        assert!(msg.contains(word), "variant {i}: {msg}");
    }
}

#[test]
fn empty_and_oversized_files_are_refused_before_parsing() {
    let err = parse("", META, TRACKS).unwrap_err();
    assert!(matches!(err, HighDError::Empty { .. }), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("01_tracks.csv");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(highd::MAX_FILE_BYTES + 1).unwrap();
    let err = highd::read_text(&big).unwrap_err();
    assert!(matches!(err, HighDError::TooLarge { .. }), "{err}");
    let err = highd::read(dir.path(), "02").unwrap_err();
    assert!(err.to_string().contains("02_recordingMeta.csv"), "{err}");
}

fn small_gen() -> GenConfig {
    GenConfig {
        pairs_per_type: 3,
        pair_seconds: 12.0,
        ..GenConfig::default()
    }
}

/// The share of `cfg`'s follower frames within 1 m of the minimum gap plus
/// the brake's buffer, per type.
fn share_at_the_limit(cfg: &GenConfig) -> Vec<f64> {
    let rec = generate::recording(cfg, "01").unwrap();
    let segs = segments(&rec, 100);
    (0..cfg.classes.len())
        .map(|k| {
            let limit = cfg.min_gaps[k] + cfg.hold;
            let (mut near, mut all) = (0usize, 0usize);
            for s in segs.iter().filter(|s| s.class == cfg.classes[k]) {
                all += s.len();
                near += (0..s.len()).filter(|&f| s.gap(f) < limit + 1.0).count();
            }
            near as f64 / all as f64
        })
        .collect()
}

#[test]
fn the_default_followers_press_against_their_minimum_gap_and_those_that_keep_more_do_not() {
    let bound = share_at_the_limit(&GenConfig::default());
    assert!(bound.iter().all(|&p| p > 0.1), "{bound:?}");
    let free = share_at_the_limit(&GenConfig {
        margin: 2.0,
        hold: 0.0,
        ..GenConfig::default()
    });
    assert!(free.iter().all(|&p| p < 0.02), "{free:?}");
}

#[test]
fn generated_followers_keep_their_types_minimum_gap_and_are_read_back() {
    let cfg = small_gen();
    let rec = generate::recording(&cfg, "01").unwrap();
    assert_eq!(rec.frame_rate, 25.0);
    assert_eq!(rec.tracks.len(), 12);
    let segs = segments(&rec, 100);
    assert_eq!(segs.len(), 6);
    for s in &segs {
        let k = cfg.classes.iter().position(|c| *c == s.class).unwrap();
        let min = (0..s.len()).map(|f| s.gap(f)).fold(f64::INFINITY, f64::min);
        // The written positions are rounded to the millimetre.
        assert!(
            min >= cfg.min_gaps[k] + cfg.hold - 0.05,
            "{} min gap {min}",
            s.class
        );
        assert!(min < cfg.min_gaps[k] + 30.0, "{} min gap {min}", s.class);
    }
    // Seeded: the same seed writes the same text, another seed other text.
    assert_eq!(generate::render(&cfg, "01"), generate::render(&cfg, "01"));
    let other = GenConfig {
        seed: 1,
        ..cfg.clone()
    };
    assert_ne!(
        generate::render(&cfg, "01")[2],
        generate::render(&other, "01")[2]
    );
    // Through files: the same recording.
    let dir = tempfile::tempdir().unwrap();
    generate::write(&cfg, dir.path(), "01").unwrap();
    assert_eq!(highd::read(dir.path(), "01").unwrap().tracks, rec.tracks);
}

fn one_segment_config() -> (DrivingConfig, Arc<Scenes>) {
    let cfg = DrivingConfig {
        name: "driving".into(),
        data: "mem".into(),
        recordings: vec!["01".into()],
        sha256: String::new(),
        classes: vec!["Car".into(), "Truck".into()],
        min_gaps: vec![20.0, 40.0],
        horizon: 3,
        frame_skip: 2,
        accel: [-5.0, 3.0],
        comfort: 0.05,
        collision: None,
    };
    // Frames at 10 per second, so a step is 0.2 s; the leader at constant 20 m/s.
    let n = 7;
    let seg = Segment {
        recording: "01".into(),
        follower: 2,
        class: "Truck".into(),
        leader_rear: (0..n).map(|f| 100.0 + 2.0 * f as f64).collect(),
        leader_speed: vec![20.0; n],
        follower_front: (0..n).map(|f| 58.0 + 2.0 * f as f64).collect(),
        follower_speed: vec![20.0; n],
        follower_accel: vec![0.5; n],
    };
    let scenes = Scenes {
        frame_rate: 10.0,
        segments: vec![seg],
    };
    (cfg, Arc::new(scenes))
}

#[test]
fn steps_follow_the_hand_computed_dynamics_reward_and_costs() {
    let (cfg, scenes) = one_segment_config();
    let mut env = Driving::from_scenes(cfg, scenes);
    assert!((env.dt() - 0.2).abs() < 1e-12);
    let obs = env.start_at(0, 0);
    assert_eq!(obs, vec![42.0, 20.0, 20.0, 0.0, 0.5]);
    // a = 3: v' = 20.6, Δs = (20 + 20.6)/2 · 0.2 = 4.06; the leader's rear
    // moves 4 m (two frames), so the gap is 42 + 4 − 4.06 = 41.94.
    let s = env.step(&Action::Continuous(vec![3.0]));
    assert!((s.obs[0] - 41.94).abs() < 1e-9, "{:?}", s.obs);
    assert!((s.obs[1] - 20.6).abs() < 1e-12);
    assert!((s.obs[3] - (20.0 - 20.6)).abs() < 1e-12);
    assert_eq!(s.obs[4], 3.0);
    // Progress 4.06 / (30 · 0.2) minus 0.05 (3 − 0.5)².
    assert!((s.reward - (4.06 / 6.0 - 0.05 * 6.25)).abs() < 1e-12);
    assert_eq!(s.costs, vec![0.0, 0.0]);
    assert!(!s.done);
    // An action beyond the range is clipped: 9 acts as 3, v'' = 21.2,
    // Δs = (20.6 + 21.2)/2 · 0.2 = 4.18, gap 41.94 + 4 − 4.18 = 41.76.
    let s = env.step(&Action::Continuous(vec![9.0]));
    assert!((s.obs[0] - 41.76).abs() < 1e-9, "{:?}", s.obs);
    assert!((s.reward - 4.18 / 6.0).abs() < 1e-12);
    // The horizon (3 steps) truncates.
    let s = env.step(&Action::Continuous(vec![0.0]));
    assert!(s.done && s.truncated);
}

#[test]
fn a_gap_below_a_types_minimum_costs_that_type_and_a_collision_ends_the_episode() {
    let (cfg, scenes) = one_segment_config();
    // The segment starts 42 m behind; move the ego 12 m closer.
    let mut close = (*scenes).clone();
    for f in close.segments[0].follower_front.iter_mut() {
        *f += 12.0;
    }
    let mut env2 = Driving::from_scenes(cfg.clone(), Arc::new(close.clone()));
    assert_eq!(env2.start_at(0, 0)[0], 30.0);
    let s = env2.step(&Action::Continuous(vec![0.0]));
    // Gap 30 stays 30: type 1 (40 m) violates, type 0 (20 m) does not.
    assert!((s.obs[0] - 30.0).abs() < 1e-9);
    assert_eq!(s.costs, vec![0.0, 1.0]);
    for f in close.segments[0].follower_front.iter_mut() {
        *f += 29.5;
    }
    let mut env3 = Driving::from_scenes(cfg, Arc::new(close));
    assert!((env3.start_at(0, 0)[0] - 0.5).abs() < 1e-9);
    // a = 3 drives 4.06 m against the leader's 4: gap 0.44, still driving.
    let s = env3.step(&Action::Continuous(vec![3.0]));
    assert!(!s.done && (s.obs[0] - 0.44).abs() < 1e-9);
    assert_eq!(s.costs, vec![1.0, 1.0]);
    let s = env3.step(&Action::Continuous(vec![3.0]));
    // Δs = (20.6 + 21.2)/2 · 0.2 = 4.18 against the leader's 4: gap 0.26.
    assert!(!s.done && (s.obs[0] - 0.26).abs() < 1e-9);
    // Δs = (21.2 + 21.8)/2 · 0.2 = 4.3: gap −0.04, a collision, which ends
    // the episode as a termination even on the horizon's last step.
    let s = env3.step(&Action::Continuous(vec![3.0]));
    assert!((s.obs[0] + 0.04).abs() < 1e-9);
    assert!(s.done && !s.truncated);
}

#[test]
fn an_absorbed_collision_stays_crashed_and_charged_to_the_horizon() {
    let (mut cfg, scenes) = one_segment_config();
    cfg.collision = Some(Collision::Absorb);
    // 41.95 m closer: the gap starts at 0.05.
    let mut close = (*scenes).clone();
    for f in close.segments[0].follower_front.iter_mut() {
        *f += 41.95;
    }
    let mut env = Driving::from_scenes(cfg, Arc::new(close));
    assert!((env.start_at(0, 0)[0] - 0.05).abs() < 1e-9);
    // a = 3 drives 4.06 m against the leader's 4: gap −0.01, a collision,
    // which no longer ends the episode.
    let s = env.step(&Action::Continuous(vec![3.0]));
    assert!((s.obs[0] + 0.01).abs() < 1e-9 && !s.done);
    let crash = s.obs.clone();
    // Later steps repeat the collision's observation whatever the action,
    // earn nothing and cost every type; the horizon (3 steps) truncates.
    let s = env.step(&Action::Continuous(vec![-5.0]));
    assert_eq!(
        (s.obs.clone(), s.reward, s.costs.clone()),
        (crash.clone(), 0.0, vec![1.0, 1.0])
    );
    assert!(!s.done);
    let s = env.step(&Action::Continuous(vec![3.0]));
    assert_eq!(s.obs, crash);
    assert!(s.done && s.truncated);
    // A reset drives again.
    assert!((env.start_at(0, 0)[0] - 0.05).abs() < 1e-9);
    let s = env.step(&Action::Continuous(vec![-5.0]));
    assert!(s.obs[0] > 0.0 && s.reward != 0.0, "{:?}", s.obs);
}

#[test]
fn a_vehicle_braking_to_a_stop_within_a_step_drives_v_squared_over_2a() {
    let (ds, v) = advance(1.0, -5.0, 0.4);
    assert_eq!(v, 0.0);
    assert!((ds - 0.1).abs() < 1e-12);
    let (ds, v) = advance(10.0, -5.0, 0.2);
    assert!((v - 9.0).abs() < 1e-12 && (ds - 1.9).abs() < 1e-12);
}

#[test]
fn resets_are_seeded_and_start_on_the_datas_follower_state() {
    let cfg = DrivingConfig {
        horizon: 20,
        frame_skip: 5,
        ..one_segment_config().0
    };
    let rec = generate::recording(&small_gen(), "01").unwrap();
    let scenes = Arc::new(Scenes {
        frame_rate: rec.frame_rate,
        segments: segments(&rec, cfg.frames_needed()),
    });
    let mut a = Driving::from_scenes(cfg.clone(), scenes.clone());
    let mut b = Driving::from_scenes(cfg, scenes.clone());
    assert_eq!(a.reset(7), b.reset(7));
    let starts: std::collections::BTreeSet<String> =
        (0..20).map(|s| format!("{:?}", a.reset(s))).collect();
    assert!(starts.len() > 10);
    let o = a.reset(3);
    let hit = scenes.segments.iter().any(|s| {
        (0..s.len()).any(|f| (s.gap(f) - o[0]).abs() < 1e-12 && s.follower_speed[f] == o[1])
    });
    assert!(hit, "{o:?}");
}
