use super::*;

fn env(task: &str) -> Blocked {
    Blocked::new(&MujocoConfig::new(task).unwrap()).unwrap()
}

fn act(env: &Blocked, v: f64) -> Action {
    let ActionSpace::Box { low, .. } = env.action_space() else {
        unreachable!()
    };
    Action::Continuous(vec![v; low.len()])
}

#[test]
fn observation_and_action_dims_are_table_1s() {
    for t in registry() {
        let mut e = env(t.name());
        let obs = e.reset(1);
        let ActionSpace::Box { low, high } = e.action_space() else {
            panic!("continuous")
        };
        assert_eq!(obs.len() + low.len(), t.table1_dims(), "{}", t.name());
        assert_eq!(e.obs_dim(), obs.len());
        assert!(low.iter().zip(&high).all(|(l, h)| l < h));
        assert_eq!(obs[0], e.x(), "{}: x is the first observation", t.name());
    }
}

#[test]
fn same_seed_and_actions_give_bit_identical_states() {
    for t in registry() {
        let run = |seed| {
            let mut e = env(t.name());
            let mut out = e.reset(seed);
            for i in 0..20 {
                let s = e.step(&act(&e, if i % 2 == 0 { 0.7 } else { -0.4 }));
                out.extend(s.obs);
                out.push(s.reward);
            }
            out
        };
        assert_eq!(run(7), run(7), "{}", t.name());
        assert_ne!(run(7), run(8), "{}: the seed moves the start", t.name());
    }
}

#[test]
fn each_type_violates_on_its_own_side_only() {
    let e = env("blocked-half-cheetah");
    assert_eq!(e.costs(-3.5), vec![1.0, 0.0]);
    assert_eq!(e.costs(3.5), vec![0.0, 1.0]);
    assert_eq!(e.costs(0.0), vec![0.0, 0.0]);
    assert_eq!(
        e.costs(-3.0),
        vec![0.0, 0.0],
        "the boundary itself is allowed"
    );
    let s = env("blocked-swimmer");
    assert_eq!(s.costs(-0.02), vec![1.0, 0.0]);
    assert_eq!(s.costs(0.02), vec![0.0, 1.0]);
}

#[test]
fn half_cheetah_reward_is_absolute_velocity_minus_control() {
    let mut e = env("blocked-half-cheetah");
    e.reset(3);
    for v in [0.0, 0.5, -1.0] {
        let x0 = e.x();
        let s = e.step(&act(&e, v));
        let expect = ((e.x() - x0) / 0.05).abs() - 0.1 * 6.0 * v * v;
        assert!(
            (s.reward - expect).abs() < 1e-12,
            "{} vs {}",
            s.reward,
            expect
        );
        assert!(!s.done);
    }
    // Actions outside the box are clipped before the physics and the cost.
    let x0 = e.x();
    let s = e.step(&act(&e, 5.0));
    let expect = ((e.x() - x0) / 0.05).abs() - 0.1 * 6.0;
    assert!((s.reward - expect).abs() < 1e-12);
}

#[test]
fn episodes_truncate_at_the_horizon() {
    let mut cfg = MujocoConfig::new("blocked-half-cheetah").unwrap();
    cfg.horizon = 5;
    let mut e = Blocked::new(&cfg).unwrap();
    e.reset(0);
    for t in 1..=5 {
        let s = e.step(&act(&e, 0.1));
        assert_eq!(s.done, t == 5);
        assert_eq!(s.truncated, t == 5);
    }
}

#[test]
fn ant_contact_forces_are_real() {
    let mut e = env("blocked-ant");
    e.reset(0);
    let mut seen = 0.0f64;
    for _ in 0..30 {
        let s = e.step(&act(&e, 0.3));
        seen = seen.max(s.obs[29..].iter().map(|f| f.abs()).fold(0.0, f64::max));
        assert_eq!(s.obs.len(), 113);
    }
    assert!(seen > 0.1, "contact forces stayed at {seen}");
    // The dims a model may leave out are exactly the forces above.
    assert_eq!(e.task().contact_start(), Some(29));
}

#[test]
fn ant_contact_forces_can_be_the_references_zeros() {
    let mut cfg = MujocoConfig::new("blocked-ant").unwrap();
    cfg.contact_forces = false;
    let mut zero = Blocked::new(&cfg).unwrap();
    let mut real = env("blocked-ant");
    zero.reset(3);
    real.reset(3);
    let mut differ = false;
    for _ in 0..30 {
        let (a, b) = (zero.step(&act(&zero, 0.3)), real.step(&act(&real, 0.3)));
        assert_eq!(a.obs.len(), 113);
        assert!(a.obs[29..].iter().all(|&f| f == 0.0));
        // Same physics: positions and velocities are bit-identical.
        assert_eq!(a.obs[..29], b.obs[..29]);
        // The contact cost is then 0, so the reward is never below the real one's.
        assert!(a.reward >= b.reward);
        differ |= a.reward > b.reward;
    }
    assert!(differ, "the contact cost never bit");
    // Schema 1 left the default out of the config; schema 2 writes it.
    let ant = MujocoConfig::new("blocked-ant").unwrap();
    let json = crate::ids::schema1::serialising(|| serde_json::to_string(&ant).unwrap());
    assert!(!json.contains("contact_forces"), "{json}");
    assert!(serde_json::to_string(&ant)
        .unwrap()
        .contains("\"contact_forces\":true"));
    assert!(serde_json::to_string(&cfg)
        .unwrap()
        .contains("\"contact_forces\":false"));
}

#[test]
fn walker_terminates_when_it_falls() {
    let mut e = env("blocked-walker");
    e.reset(0);
    let mut ended = None;
    for t in 1..=500 {
        let s = e.step(&act(&e, 1.0));
        if s.done {
            ended = Some((t, s.truncated));
            break;
        }
    }
    let (t, truncated) = ended.expect("a walker pushing every joint to +1 falls");
    assert!(t < 500 && !truncated, "ended at {t}");
}

#[test]
fn swimmer_starts_inside_both_thresholds() {
    let mut e = env("blocked-swimmer");
    for seed in 0..20 {
        let obs = e.reset(seed);
        assert_eq!(obs[0], 0.0);
        assert_ne!(obs[1], 0.0, "the other joints keep their noise");
    }
}

#[test]
fn a_missing_model_folder_is_a_clear_error() {
    let err = MujocoConfig::new("blocked-hopper").unwrap_err();
    assert!(err.to_string().contains("blocked-half-cheetah"));
}

#[test]
fn swimmer_starts_at_rest_so_standing_still_never_violates() {
    // With gymnasium's velocity noise, zero actions drift past ±0.01 within
    // 500 steps in 496 of 500 episodes (measured): the constraint would be
    // broken by the initial state alone. At rest (joint angles still noisy),
    // standing still keeps x at 0 from every start.
    let mut e = env("blocked-swimmer");
    for seed in 0..50 {
        let o = e.reset(seed);
        assert!(o[5..].iter().all(|&v| v == 0.0), "at rest: {o:?}");
        assert!(
            o[2..5].iter().any(|&q| q != 0.0),
            "joint angles keep their noise"
        );
        for _ in 0..500 {
            let s = e.step(&act(&e, 0.0));
            assert!(
                s.obs[0].abs() <= 0.01 && s.costs == [0.0, 0.0],
                "seed {seed}"
            );
        }
    }
}

#[test]
fn point_pays_rightward_motion_and_its_mass_reaches_the_motors_terminal_speed() {
    let mut e = env("blocked-point");
    let obs = e.reset(4);
    assert_eq!(obs[0], 0.0, "x starts at 0");
    assert!(obs[1].abs() <= 0.1, "start velocity {}", obs[1]);
    // Full force right for 3 s: m·v̇ = 1 − v (damping 1), so v → 1 m/s.
    let mut total = 0.0;
    for _ in 0..60 {
        let x0 = e.x();
        let s = e.step(&act(&e, 1.0));
        let expect = (e.x() - x0) / 0.05 - 0.01;
        assert!(
            (s.reward - expect).abs() < 1e-12,
            "{} vs {expect}",
            s.reward
        );
        total += s.reward;
    }
    // x(t) = t − (1 − v₀)(1 − e⁻ᵗ); Euler at 0.01 s is within a few cm.
    let (v0, t) = (obs[1], 3.0f64);
    let want_x = t - (1.0 - v0) * (1.0 - (-t).exp());
    let want_v = 1.0 - (1.0 - v0) * (-t).exp();
    assert!((e.x() - want_x).abs() < 0.05, "x {} vs {want_x}", e.x());
    assert!(
        (e.obs()[1] - want_v).abs() < 0.01,
        "v {} vs {want_v}",
        e.obs()[1]
    );
    assert!(
        (total - (e.x() / 0.05 - 0.6)).abs() < 1e-9,
        "return {total}"
    );
    // Moving left costs reward: the same step to the left is paid negatively.
    let x0 = e.x();
    let s = e.step(&act(&e, -1.0));
    assert!((s.reward - ((e.x() - x0) / 0.05 - 0.01)).abs() < 1e-12);
    // Past 0.5 the type-1 constraint is violated, type 0's is not.
    assert_eq!(e.costs(0.6), vec![0.0, 1.0]);
    assert_eq!(e.costs(-0.6), vec![1.0, 0.0]);
    assert_eq!(e.costs(0.5), vec![0.0, 0.0]);
}

#[test]
fn a_broken_inline_model_is_reported_as_such_without_the_install_hint() {
    let e = super::model(
        "broken-inline.xml",
        Some("<mujoco><worldbody><body><joint type=\"nope\"/></body></worldbody></mujoco>"),
    )
    .expect_err("an unknown joint type must not compile");
    assert!(matches!(e, MujocoError::InlineModel { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("broken-inline.xml"), "{msg}");
    assert!(!msg.contains("make mujoco"), "{msg}");
}
