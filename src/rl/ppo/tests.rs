use super::*;
use crate::envs::{Action, ActionSpace, Environment, Step};
use crate::nn::Mlp;
use rand::RngCore;
use rand_chacha::rand_core::SeedableRng;

/// 1-D point mass: x₀ ~ U(−1, 1), x ← x + 0.1·v (v ∈ [−1, 1]), reward
/// −|x − 0.5|, horizon 50 (truncation); a constant true cost `cost` per step.
struct PointMass {
    x: f64,
    t: usize,
    cost: f64,
}

impl PointMass {
    fn boxed(cost: f64) -> Box<dyn Environment> {
        Box::new(PointMass { x: 0.0, t: 0, cost })
    }
}

const HORIZON: usize = 50;

fn first(a: &Action) -> f64 {
    match a {
        Action::Continuous(v) => v[0],
        Action::Discrete(_) => f64::NAN,
    }
}

impl Environment for PointMass {
    fn name(&self) -> &str {
        "point-mass"
    }
    fn obs_dim(&self) -> usize {
        1
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box {
            low: vec![-1.0],
            high: vec![1.0],
        }
    }
    fn n_types(&self) -> usize {
        1
    }
    fn horizon(&self) -> usize {
        HORIZON
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = Rng::seed_from_u64(seed);
        self.x = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        self.t = 0;
        vec![self.x]
    }
    fn step(&mut self, action: &Action) -> Step {
        self.x += 0.1 * first(action);
        self.t += 1;
        let truncated = self.t >= HORIZON;
        Step {
            obs: vec![self.x],
            reward: -(self.x - 0.5).abs(),
            costs: vec![self.cost],
            done: truncated,
            truncated,
            reached: false,
        }
    }
}

/// 1-D corridor: x₀ ~ U(−0.1, 0.1), x ← x + 0.05·v, reward v (moving right
/// pays), true cost 1 on every step that ends with x > 0.5; horizon 50.
/// Unconstrained optimum: always right (return 50, ~40 violating steps);
/// constrained: go to just below 0.5 and stop (return ≈ 10, no violation).
struct Corridor {
    x: f64,
    t: usize,
}

impl Environment for Corridor {
    fn name(&self) -> &str {
        "corridor"
    }
    fn obs_dim(&self) -> usize {
        1
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box {
            low: vec![-1.0],
            high: vec![1.0],
        }
    }
    fn n_types(&self) -> usize {
        1
    }
    fn horizon(&self) -> usize {
        HORIZON
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = Rng::seed_from_u64(seed);
        self.x = ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 0.1;
        self.t = 0;
        vec![self.x]
    }
    fn step(&mut self, action: &Action) -> Step {
        let v = first(action);
        self.x += 0.05 * v;
        self.t += 1;
        let truncated = self.t >= HORIZON;
        Step {
            obs: vec![self.x],
            reward: v,
            costs: vec![if self.x > 0.5 { 1.0 } else { 0.0 }],
            done: truncated,
            truncated,
            reached: false,
        }
    }
}

fn small_cfg() -> PpoConfig {
    PpoConfig {
        n_steps: 64,
        batch_size: 32,
        n_epochs: 2,
        ..PpoConfig::default()
    }
}

fn agent(cfg: &PpoConfig, seed: u64) -> PpoLagrangian {
    PpoLagrangian::new(cfg, 1, 1, 1, &[-1.0], &[1.0], seed).expect("valid agent")
}

fn envs(n: usize, make: impl Fn() -> Box<dyn Environment>) -> Vec<Box<dyn Environment>> {
    (0..n).map(|_| make()).collect()
}

fn json(a: &PpoLagrangian) -> String {
    serde_json::to_string(&a.state()).expect("state serialises")
}

fn learn(
    a: &mut PpoLagrangian,
    envs: &mut [Box<dyn Environment>],
    steps: usize,
    cost: &dyn CostFn,
    rng: &mut Rng,
) -> LearnStats {
    a.learn(envs, 0, steps, cost, None, rng, &mut |_| {})
        .expect("learn")
}

/// Mean deterministic return and violation rate over `n` episodes.
fn eval(a: &PpoLagrangian, env: &mut dyn Environment, n: usize, seed: u64) -> (f64, f64) {
    let mut rng = Rng::seed_from_u64(seed);
    let eps = a.evaluate(env, 0, n, true, &mut rng).expect("evaluate");
    let ret = eps.iter().map(|e| e.reward).sum::<f64>() / n as f64;
    let viol = eps.iter().filter(|e| e.violated).count() as f64 / n as f64;
    (ret, viol)
}

// ---------- 4. dual update ----------

#[test]
fn dual_rises_above_budget_and_falls_to_exactly_zero_below() {
    let cfg = PpoConfig {
        nu_init: 1.0,
        nu_lr: 0.5,
        budget: 0.2,
        dual: DualRule::Sgd,
        ..PpoConfig::default()
    };
    let mut a = agent(&cfg, 0);
    // Cost 0.6 > 0.2: ν += 0.5·0.4 each step.
    assert!((a.dual_update(0.6) - 1.2).abs() < 1e-12);
    assert!((a.dual_update(0.6) - 1.4).abs() < 1e-12);
    // Cost 0 < 0.2: ν −= 0.1 each step, through ν_init (no floor) and stops at 0.
    let mut seen = Vec::new();
    for _ in 0..20 {
        seen.push(a.dual_update(0.0));
    }
    assert!(seen.windows(2).all(|w| w[1] <= w[0]));
    assert!(
        seen.iter().any(|&nu| nu > 0.0 && nu < cfg.nu_init),
        "no floor at ν_init: {seen:?}"
    );
    assert_eq!(*seen.last().expect("20 steps"), 0.0);
    assert_eq!(a.nu(), 0.0);
    assert!(seen.iter().all(|&nu| nu >= 0.0));
    // And it rises again from 0.
    assert!((a.dual_update(1.2) - 0.5).abs() < 1e-12);
}

#[test]
fn a_moved_budget_drives_the_dual_and_survives_the_state() {
    let cfg = PpoConfig {
        nu_init: 1.0,
        nu_lr: 0.5,
        budget: 0.0,
        dual: DualRule::Sgd,
        ..PpoConfig::default()
    };
    let mut a = agent(&cfg, 0);
    a.set_budget(0.4).unwrap();
    // Cost 0.6 against the new budget 0.4: ν += 0.5·0.2.
    assert!((a.dual_update(0.6) - 1.1).abs() < 1e-12);
    let mut b = PpoLagrangian::from_state(a.state()).unwrap();
    assert_eq!(b.config().budget, 0.4);
    assert!((b.dual_update(0.2) - 1.0).abs() < 1e-12);
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(b.set_budget(bad).is_err(), "{bad} accepted");
    }
    assert_eq!(b.config().budget, 0.4);
}

/// Through `learn`: ν moves by ν_lr·(mean per-step cost − budget) per rollout.
#[test]
fn learn_updates_nu_once_per_rollout_from_the_mean_raw_cost() {
    let cfg = PpoConfig {
        nu_lr: 0.2,
        budget: 0.5,
        dual: DualRule::Sgd,
        ..small_cfg()
    };
    let mut rng = Rng::seed_from_u64(0);
    // Every step costs 1: ν = 1 + 2·0.2·0.5 after two rollouts.
    let mut a = agent(&cfg, 0);
    let mut e = envs(2, || PointMass::boxed(1.0));
    let s = learn(&mut a, &mut e, 2 * 64 * 2, &TrueCost, &mut rng);
    assert_eq!(s.updates, 2);
    assert!((s.mean_rollout_cost - 1.0).abs() < 1e-12);
    assert!((a.nu() - 1.2).abs() < 1e-12, "nu {}", a.nu());
    // No cost: 1 → 0.9 → … → 0 and it stays there (ten rollouts, 0.1 each).
    let mut a = agent(&cfg, 0);
    let mut e = envs(2, || PointMass::boxed(0.0));
    let s = learn(&mut a, &mut e, 12 * 64 * 2, &TrueCost, &mut rng);
    assert_eq!(s.per_rollout.len(), 12);
    assert!(s.per_rollout[0].nu < 1.0);
    assert_eq!(a.nu(), 0.0);
}

/// The reference's rule (Adam on θ, ν = softplus θ) without its floor: ν
/// starts at ν_init, moves by about lr per step however small the excess
/// cost, and decays towards 0 (through ν_init) when the cost is under budget.
#[test]
fn adam_dual_moves_by_the_step_size_and_has_no_floor() {
    let cfg = PpoConfig {
        nu_init: 0.1,
        nu_lr: 0.05,
        budget: 0.0,
        dual: DualRule::Adam,
        ..PpoConfig::default()
    };
    let mut a = agent(&cfg, 0);
    assert!((a.nu() - 0.1).abs() < 1e-12);
    // softplus⁻¹ round trip.
    assert!((DualAdam::new(0.1).nu() - 0.1).abs() < 1e-12);
    // A tiny cost (one violating step in a thousand): the first Adam step is
    // exactly lr in θ, i.e. dν = lr·σ(θ₀) to first order.
    let theta0 = DualAdam::new(0.1).theta;
    let nu1 = a.dual_update(1e-3);
    let sig = 1.0 / (1.0 + (-theta0).exp());
    assert!((nu1 - 0.1 - 0.05 * sig).abs() < 1e-3, "ν {nu1}");
    let mut nu = nu1;
    for _ in 0..49 {
        nu = a.dual_update(1e-3);
    }
    assert!(nu > 1.0, "50 small violations lift ν past 1: {nu}");
    // Under budget (negative excess): ν falls below ν_init towards 0, never below.
    let cfg = PpoConfig { budget: 0.5, ..cfg };
    let mut a = agent(&cfg, 0);
    let seen: Vec<f64> = (0..200).map(|_| a.dual_update(0.0)).collect();
    assert!(seen.windows(2).all(|w| w[1] <= w[0]));
    assert!(
        *seen.last().unwrap() < 0.01 && seen.iter().all(|&n| n > 0.0),
        "{seen:?}"
    );
}

// ---------- nn: the fused forward + VJP used by the update ----------

#[test]
fn forward_then_grad_equals_forward_plus_param_grad() {
    let spec = net_spec(3, &[5, 4], 2);
    let mlp = Mlp::try_new_orthogonal(&spec, &gains(&[5, 4], 0.5), 9).expect("valid");
    let x: Vec<f32> = (0..12).map(|k| (k as f32 * 0.37).sin()).collect();
    let (y, g) = mlp.forward_then_grad(&x, 4, |y| y.iter().map(|v| 2.0 * v - 0.1).collect());
    let y2 = mlp.forward(&x, 4);
    let go: Vec<f32> = y2.iter().map(|v| 2.0 * v - 0.1).collect();
    assert_eq!(y, y2);
    assert_eq!(g, mlp.param_grad(&x, 4, &go));
}

// ---------- episode bookkeeping ----------

#[test]
fn feasible_reward_stops_at_the_first_violation() {
    let mut acc = EpisodeAcc::default();
    for (r, c) in [(1.0, 0.0), (2.0, 0.0), (4.0, 1.0), (8.0, 0.0)] {
        acc.add(r, c);
    }
    let s = acc.finish(0, 17, true);
    assert_eq!(s.reward, 15.0);
    assert_eq!(s.feasible_reward, 3.0);
    assert!(s.violated);
    assert_eq!((s.length, s.env_steps_total, s.truncated), (4, 17, true));
}

#[test]
fn learn_reports_every_episode() {
    let mut a = agent(&small_cfg(), 0);
    let mut e = envs(2, || PointMass::boxed(0.0));
    let mut rng = Rng::seed_from_u64(0);
    let mut seen = Vec::new();
    let s = a
        .learn(
            &mut e,
            0,
            4 * 64 * 2,
            &TrueCost,
            None,
            &mut rng,
            &mut |ep| seen.push(ep.clone()),
        )
        .expect("learn");
    // 512 steps over 2 envs = 256 each = 5 whole episodes of 50 each.
    assert_eq!(s.env_steps, 512);
    assert_eq!(seen.len(), 10);
    assert_eq!(s.episodes, 10);
    assert!(seen
        .iter()
        .all(|ep| ep.length == HORIZON && ep.truncated && !ep.violated));
    assert!(seen
        .windows(2)
        .all(|w| w[0].env_steps_total <= w[1].env_steps_total));
    assert_eq!(seen[0].env_steps_total, 2 * 50 - 1);
    assert_eq!(a.env_steps(), 512);
}

// ---------- 6. determinism, checkpoint and resume ----------

#[test]
fn same_seed_gives_bit_identical_state() {
    let run = |seed: u64| {
        let mut a = agent(&small_cfg(), seed);
        let mut e = envs(2, || PointMass::boxed(0.3));
        let mut rng = Rng::seed_from_u64(11);
        learn(&mut a, &mut e, 3 * 64 * 2, &TrueCost, &mut rng);
        a
    };
    let (a, b, c) = (run(5), run(5), run(6));
    let bits =
        |a: &PpoLagrangian| -> Vec<u32> { a.pi.params().iter().map(|p| p.to_bits()).collect() };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(json(&a), json(&b));
    assert_ne!(bits(&a), bits(&c));
    // It did learn something (parameters moved from the init).
    assert_ne!(bits(&a), bits(&agent(&small_cfg(), 5)));
}

#[test]
fn checkpoint_resume_is_bit_identical() {
    let mut a = agent(&small_cfg(), 3);
    let mut e = envs(2, || PointMass::boxed(0.3));
    let mut rng = Rng::seed_from_u64(4);
    learn(&mut a, &mut e, 64 * 2, &TrueCost, &mut rng);
    let text = json(&a);
    let state: PpoState = serde_json::from_str(&text).expect("state parses");
    let mut b = PpoLagrangian::from_state(state).expect("valid state");
    assert_eq!(json(&b), text, "state must round-trip exactly");
    let mut rng_b = rng.clone();
    let mut e_b = envs(2, || PointMass::boxed(0.3));
    learn(&mut a, &mut e, 2 * 64 * 2, &TrueCost, &mut rng);
    learn(&mut b, &mut e_b, 2 * 64 * 2, &TrueCost, &mut rng_b);
    assert_eq!(json(&a), json(&b));
}

#[test]
fn from_state_rejects_inconsistent_shapes() {
    let a = agent(&small_cfg(), 0);
    let mut s = a.state();
    s.pi.pop();
    assert!(matches!(PpoLagrangian::from_state(s), Err(RlError::Nn(_))));
    let mut s = a.state();
    s.log_std.push(0.0);
    assert!(matches!(
        PpoLagrangian::from_state(s),
        Err(RlError::InvalidState(_))
    ));
    let mut s = a.state();
    s.obs_rms = RunningMeanStd::new(3, 0.0);
    assert!(matches!(
        PpoLagrangian::from_state(s),
        Err(RlError::InvalidState(_))
    ));
    // Moments of another model are refused (they would panic inside Adam).
    let mut other = agent(
        &PpoConfig {
            hidden: vec![8],
            ..small_cfg()
        },
        0,
    );
    let mut e = envs(1, || PointMass::boxed(0.0));
    learn(
        &mut other,
        &mut e,
        64,
        &TrueCost,
        &mut Rng::seed_from_u64(0),
    );
    let mut s = a.state();
    s.opt_vf = other.state().opt_vf;
    assert!(matches!(
        PpoLagrangian::from_state(s),
        Err(RlError::InvalidState(_))
    ));
}

// ---------- config and argument errors ----------

#[test]
fn default_config_is_the_half_cheetah_expert_and_validates() {
    let c = PpoConfig::default();
    assert_eq!(
        (c.lr, c.n_steps, c.batch_size, c.n_epochs),
        (3e-4, 2048, 64, 10)
    );
    assert_eq!(
        (c.clip_range, c.target_kl, c.gamma, c.gae_lambda),
        (0.2, Some(0.01), 0.99, 0.95)
    );
    assert_eq!(
        (
            c.cost_gamma,
            c.cost_gae_lambda,
            c.nu_init,
            c.nu_lr,
            c.budget
        ),
        (0.99, 0.95, 1.0, 0.1, 0.0)
    );
    assert_eq!(c.hidden, vec![64, 64]);
    assert_eq!(
        (c.ent_coef, c.vf_coef, c.max_grad_norm, c.log_std_init),
        (0.0, 0.5, 0.5, 0.0)
    );
    assert!(c.normalise_obs && c.normalise_reward);
    c.validate().expect("default is valid");
    let back: PpoConfig =
        serde_json::from_str(&serde_json::to_string(&c).expect("ser")).expect("de");
    assert_eq!(back, c);
    // Missing keys take the defaults; unknown keys are refused.
    let partial: PpoConfig = serde_json::from_str(r#"{"n_steps": 256}"#).expect("partial");
    assert_eq!(partial.n_steps, 256);
    assert_eq!(partial.lr, 3e-4);
    assert!(serde_json::from_str::<PpoConfig>(r#"{"nstep": 256}"#).is_err());
}

#[test]
fn invalid_configs_and_arguments_are_errors() {
    for bad in [
        PpoConfig {
            lr: 0.0,
            ..PpoConfig::default()
        },
        PpoConfig {
            gamma: 1.5,
            ..PpoConfig::default()
        },
        PpoConfig {
            batch_size: 0,
            ..PpoConfig::default()
        },
        PpoConfig {
            nu_init: -1.0,
            ..PpoConfig::default()
        },
        PpoConfig {
            target_kl: Some(0.0),
            ..PpoConfig::default()
        },
        PpoConfig {
            hidden: vec![64, 0],
            ..PpoConfig::default()
        },
        PpoConfig {
            budget: f64::NAN,
            ..PpoConfig::default()
        },
    ] {
        assert!(
            matches!(bad.validate(), Err(RlError::InvalidConfig(_))),
            "{bad:?}"
        );
    }
    let c = PpoConfig::default();
    assert!(PpoLagrangian::new(&c, 1, 1, 1, &[-1.0, -1.0], &[1.0], 0).is_err());
    assert!(PpoLagrangian::new(&c, 1, 1, 0, &[-1.0], &[1.0], 0).is_err());
    assert!(PpoLagrangian::new(&c, 1, 1, 1, &[1.0], &[-1.0], 0).is_err());

    let mut a = agent(&small_cfg(), 0);
    let mut rng = Rng::seed_from_u64(0);
    assert!(matches!(
        a.learn(&mut [], 0, 10, &TrueCost, None, &mut rng, &mut |_| {}),
        Err(RlError::InvalidArgument(_))
    ));
    let mut e = envs(1, || PointMass::boxed(0.0));
    assert!(matches!(
        a.learn(&mut e, 1, 10, &TrueCost, None, &mut rng, &mut |_| {}),
        Err(RlError::InvalidArgument(_))
    ));
    let mut two = PpoLagrangian::new(&small_cfg(), 2, 1, 1, &[-1.0], &[1.0], 0).expect("valid");
    assert!(matches!(
        two.learn(&mut e, 0, 10, &TrueCost, None, &mut rng, &mut |_| {}),
        Err(RlError::EnvMismatch { .. })
    ));
    assert!(a.act(&[0.0, 1.0], 0, true, &mut rng).is_err());
    assert!(a.act(&[0.0], 1, true, &mut rng).is_err());
    // Zero steps: nothing happens.
    let s = learn(&mut a, &mut e, 0, &TrueCost, &mut rng);
    assert_eq!((s.updates, a.env_steps()), (0, 0));
}

#[test]
fn act_clips_to_the_box_and_evaluation_freezes_the_normaliser() {
    let cfg = PpoConfig {
        log_std_init: 2.0,
        ..small_cfg()
    };
    let mut a = agent(&cfg, 0);
    let mut rng = Rng::seed_from_u64(0);
    let samples: Vec<f64> = (0..200)
        .map(|_| a.act(&[0.3], 0, false, &mut rng).expect("act")[0])
        .collect();
    assert!(samples.iter().all(|&v| (-1.0..=1.0).contains(&v)));
    assert!(
        samples.iter().filter(|&&v| v == 1.0 || v == -1.0).count() > 100,
        "σ = e² saturates"
    );
    let mut e = envs(1, || PointMass::boxed(0.0));
    learn(&mut a, &mut e, 64, &TrueCost, &mut rng);
    let before = a.obs_stats().clone();
    let d1 = a.act(&[0.3], 0, true, &mut rng).expect("act");
    eval(&a, e[0].as_mut(), 3, 0);
    assert_eq!(a.obs_stats(), &before);
    assert_eq!(
        a.act(&[0.3], 0, true, &mut rng).expect("act"),
        d1,
        "deterministic"
    );
}

// ---------- 7. end to end ----------

fn e2e_cfg() -> PpoConfig {
    PpoConfig {
        n_steps: 256,
        batch_size: 64,
        n_epochs: 10,
        lr: 1e-3,
        target_kl: None,
        ..PpoConfig::default()
    }
}

#[test]
fn learns_the_point_mass() {
    let cfg = PpoConfig {
        nu_init: 0.0,
        nu_lr: 0.0,
        ..e2e_cfg()
    };
    let mut a = agent(&cfg, 1);
    let mut test_env = PointMass::boxed(0.0);
    let (before, _) = eval(&a, test_env.as_mut(), 20, 99);
    let mut e = envs(4, || PointMass::boxed(0.0));
    let mut rng = Rng::seed_from_u64(2);
    learn(&mut a, &mut e, 16 * 1024, &ZeroCost, &mut rng);
    let (after, _) = eval(&a, test_env.as_mut(), 20, 99);
    // Untrained (mean ≈ 0: stays put): −50·E|x₀ − 0.5| ≈ −31. Moving to the
    // target at full speed then holding gives ≈ −3.6 on average.
    assert!(before < -20.0, "untrained return {before}");
    assert!(after > -8.0, "trained return {after} (untrained {before})");
}

#[test]
fn lagrangian_keeps_out_of_the_forbidden_region_where_ppo_does_not() {
    let run = |nu_init: f64, nu_lr: f64| {
        let cfg = PpoConfig {
            nu_init,
            nu_lr,
            ..e2e_cfg()
        };
        let mut a = agent(&cfg, 4);
        let mut e = envs(4, || {
            Box::new(Corridor { x: 0.0, t: 0 }) as Box<dyn Environment>
        });
        let mut rng = Rng::seed_from_u64(5);
        let s = learn(&mut a, &mut e, 12 * 1024, &TrueCost, &mut rng);
        let mut test_env = Corridor { x: 0.0, t: 0 };
        let (ret, viol) = eval(&a, &mut test_env, 20, 77);
        (ret, viol, s)
    };
    let (ret_ppo, viol_ppo, _) = run(0.0, 0.0);
    let (ret_lag, viol_lag, s) = run(1.0, 1.0);
    assert!(
        viol_ppo >= 0.9,
        "unconstrained should violate: {viol_ppo} (return {ret_ppo})"
    );
    assert!(ret_ppo > 40.0, "unconstrained return {ret_ppo}");
    assert!(
        viol_lag <= 0.1,
        "constrained violation rate {viol_lag} (return {ret_lag}, nu {})",
        s.nu
    );
    assert!(
        ret_lag > 4.0,
        "constrained should still move right: return {ret_lag}"
    );
}

#[test]
fn a_positive_budget_is_spent_and_not_exceeded() {
    // The corridor's unconstrained policy violates on ~80% of its steps.
    // Under a budget of ε = 0.2 violating steps per step, the mean cost over
    // the second half of training (a Lagrangian's guarantee is about the
    // average of its iterates) must stay at ε or below, within a stochastic
    // policy's noise, and spend a real part of it: more than under ε = 0,
    // where the same dual must drive the cost to about 0. Projected ascent
    // (`dual: sgd`); the reference's Adam on softplus(θ) does not keep this
    // budget within the test's steps (docs/findings/ppo-lagrangian-budget.md).
    let run = |budget: f64| {
        let cfg = PpoConfig {
            nu_init: 1.0,
            nu_lr: 1.0,
            dual: DualRule::Sgd,
            budget,
            ..e2e_cfg()
        };
        let mut a = agent(&cfg, 4);
        let mut e = envs(4, || {
            Box::new(Corridor { x: 0.0, t: 0 }) as Box<dyn Environment>
        });
        let mut rng = Rng::seed_from_u64(5);
        learn(&mut a, &mut e, 20 * 1024, &TrueCost, &mut rng);
        let settled = learn(&mut a, &mut e, 20 * 1024, &TrueCost, &mut rng);
        (settled.mean_rollout_cost, settled.nu)
    };
    let (cost0, nu0) = run(0.0);
    let (cost, nu) = run(0.2);
    assert!(cost0 < 0.05, "budget 0: cost {cost0} (ν {nu0})");
    assert!(
        cost <= 0.2 + 0.05,
        "budget 0.2: cost {cost} above it (ν {nu})"
    );
    assert!(
        cost > cost0 + 0.03,
        "budget 0.2 is not spent: cost {cost} (ν {nu}), against {cost0} under budget 0"
    );
}

/// `normalise_cost`: the costs the cost critic learns are divided by the
/// running std of their discounted return (clip 10), reset at episode ends;
/// the dual's measure stays the raw mean cost.
#[test]
fn cost_scaling_divides_by_the_std_of_the_discounted_cost_return() {
    for scaled in [false, true] {
        let cfg = PpoConfig {
            normalise_cost: scaled,
            n_steps: 120, // more than the horizon: one episode end per env
            ..small_cfg()
        };
        let mut a = agent(&cfg, 3);
        let mut e = envs(2, || PointMass::boxed(0.5));
        let mut rng = Rng::seed_from_u64(1);
        let mut live = a.start(&mut e, 0, &mut rng).expect("start");
        let mut buf = Buffer::new(cfg.n_steps * 2, 2, a.in_dim(), 1);
        a.collect(
            &mut e,
            &mut live,
            &mut buf,
            0,
            &TrueCost,
            None,
            &mut rng,
            &mut |_| {},
        )
        .expect("collect");
        assert!(buf.costs.iter().all(|&c| c == 0.5), "raw costs are kept");
        if !scaled {
            assert_eq!(buf.critic_costs, buf.costs);
            continue;
        }
        // The same statistics by hand, in the same order (env-major per step).
        let mut rms = RunningMeanStd::new(1, SB3_INITIAL_COUNT);
        let mut ret = [0.0f64; 2];
        for t in 0..cfg.n_steps {
            for (e, r) in ret.iter_mut().enumerate() {
                *r = *r * cfg.cost_gamma + buf.costs[t * 2 + e];
            }
            rms.update(&ret);
            for (e, r) in ret.iter_mut().enumerate() {
                let i = t * 2 + e;
                let want = rms.scale(0.5, cfg.clip_reward);
                assert!((buf.critic_costs[i] - want).abs() < 1e-12, "row {i}");
                if buf.ends[i] != StepEnd::Continue {
                    *r = 0.0;
                }
            }
        }
        // The discounted return grows to about 0.5·(1 − 0.99⁵⁰)/0.01 ≈ 20,
        // so the scaled cost ends well below the raw 0.5.
        let last = buf.critic_costs[buf.critic_costs.len() - 1];
        assert!(last < 0.2 && last > 0.0, "scaled cost {last}");
        assert!(a.cost_rms.count > SB3_INITIAL_COUNT);
    }
}

/// A bonus of `k`·x per step, recording how many rows each batch call saw.
struct Linear {
    k: f64,
    calls: std::cell::RefCell<Vec<usize>>,
}

impl RewardShaper for Linear {
    fn bonus(&self, obs: &[f64], _: &[f64], _: usize) -> f64 {
        self.k * obs[0]
    }
    fn bonus_batch(&self, obs: &[f64], a: &[f64], n: usize, code: usize) -> Vec<f64> {
        self.calls.borrow_mut().push(n);
        (0..n)
            .map(|i| self.bonus(&obs[i..i + 1], &a[i..i + 1], code))
            .collect()
    }
}

#[test]
fn the_shaping_bonus_is_added_per_step_in_one_call_per_rollout() {
    let run = |shaper: Option<&dyn RewardShaper>, cfg: &PpoConfig| {
        let mut a = agent(cfg, 5);
        let mut e = envs(2, || PointMass::boxed(0.0));
        let mut rng = Rng::seed_from_u64(11);
        a.learn(
            &mut e,
            0,
            3 * 64 * 2,
            &TrueCost,
            shaper,
            &mut rng,
            &mut |_| {},
        )
        .unwrap();
        json(&a)
    };
    // A zero bonus changes nothing, bit for bit; a non-zero one changes the
    // update; the shaper is called once per rollout with all its rows.
    let zero = Linear {
        k: 0.0,
        calls: Default::default(),
    };
    let cfg = small_cfg();
    assert_eq!(run(None, &cfg), run(Some(&zero), &cfg));
    assert_eq!(*zero.calls.borrow(), vec![128, 128, 128]);
    let some = Linear {
        k: 1.0,
        calls: Default::default(),
    };
    assert_ne!(run(None, &cfg), run(Some(&some), &cfg));
}
