//! The continuous loop's parts by hand: the standardiser, episodes and their
//! judgement, the learned cost, φ's training, budgets and expert negatives,
//! and the boundary search.

use super::boundary::*;
use super::episode::*;
use super::phi::*;
use super::*;
use crate::methods::kit::loss::StepBatch;
use crate::methods::params::{ConstraintParams, CostForm, PhiInputs, PhiScale};
use crate::nn::{Activation, Adam, AdamConfig, MlpSpec, NativeMlp};
use crate::rl::ppo::CostFn as _;

#[test]
fn standardiser_centres_and_scales_and_keeps_constant_dims() {
    let rows = [1.0f32, 5.0, 3.0, 5.0];
    let s = Standardiser::fit(&rows, 2);
    assert_eq!(s.mean, vec![2.0, 5.0]);
    assert_eq!(s.std, vec![1.0, 1.0]);
    let mut x = rows.to_vec();
    s.apply(&mut x);
    assert_eq!(x, vec![-1.0, 0.0, 1.0, 0.0]);
    assert_eq!(s.row(&[4.0], &[5.0]), vec![2.0, 0.0]);
}

#[test]
fn a_zeroed_span_hides_those_dims_from_a_model_and_nothing_else() {
    // Four dims, each mean 0 and std 1 on these rows; dims [1, 3) zeroed.
    let rows = [1.0f32, 2.0, -3.0, 4.0, -1.0, -2.0, 3.0, -4.0];
    let full = Standardiser::fit(&rows, 4);
    assert_eq!(full.std, vec![1.0, 2.0, 3.0, 4.0]);
    let ident = full.zeroing_span(1, 3);
    let mut x = rows.to_vec();
    full.apply(&mut x);
    assert_eq!(x, vec![1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0, -1.0]);
    assert_eq!(
        ident.view(&x).to_vec(),
        vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]
    );
    // The full view is the rows themselves, not a copy.
    assert!(matches!(full.view(&x), std::borrow::Cow::Borrowed(_)));
    assert_eq!(
        ident.row(&[3.0, 9.0, 9.0], &[-8.0]),
        vec![3.0, 0.0, 0.0, -2.0]
    );
}

#[test]
fn between_trajectory_shares_by_hand_and_the_dims_they_keep() {
    // Two trajectories of two steps, three dims:
    // dim 0 is constant within each trajectory (1, 1 | 3, 3): share 1;
    // dim 1 is the same sequence in both (0, 2 | 0, 2): share 0;
    // dim 2 (0, 2 | 2, 4): means 1 and 3 around 2 give between 1; its
    // total is mean((x − 2)²) = (4 + 0 + 0 + 4) / 4 = 2: share 1/2.
    let x = [
        1.0f32, 0.0, 0.0, //
        1.0, 2.0, 2.0, //
        3.0, 0.0, 2.0, //
        3.0, 2.0, 4.0,
    ];
    let share = between_trajectory_share(&x, &[0, 0, 1, 1], 2, 3);
    for (got, want) in share.iter().zip([1.0, 0.0, 0.5]) {
        assert!((got - want).abs() < 1e-12, "{share:?}");
    }
    assert_eq!(between_trajectory_dims(&share), [0, 2]);
    // Unequal lengths weight each trajectory's mean by its steps:
    // (0 | 3, 3): mean 2, between (1·4 + 2·1)/3 = 2 = total: share 1.
    let s = between_trajectory_share(&[0.0, 3.0, 3.0], &[0, 1, 1], 2, 1);
    assert!((s[0] - 1.0).abs() < 1e-12, "{s:?}");
    // No dim at 1/2: the closest one alone; a dim without spread shares 0.
    assert_eq!(between_trajectory_dims(&[0.1, 0.4, 0.3]), [1]);
    let flat = between_trajectory_share(&[5.0, 5.0], &[0, 1], 2, 1);
    assert_eq!(flat, [0.0]);
    // The identifier's view keeps those dims and zeroes the rest.
    let norm = Standardiser::fit(&x, 3).keeping(&[0, 2]);
    assert_eq!(norm.zeroed_dims.as_deref(), Some(&[1usize][..]));
    let mut rows = vec![1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
    norm.mask(&mut rows);
    assert_eq!(rows, [1.0, 0.0, 3.0, 4.0, 0.0, 6.0]);
    // Keeping every dim is no mask at all.
    let all = Standardiser::fit(&x, 3).keeping(&[0, 1, 2]);
    assert!(matches!(all.view(&rows), std::borrow::Cow::Borrowed(_)));
}

#[test]
fn episodes_are_judged_by_each_types_own_constraint() {
    // Type 0 first violates at step 2, type 1 at step 1: the feasible
    // reward sums the rewards strictly before that step.
    let r = EpisodeRecord {
        x: vec![],
        rewards: vec![1.0, 2.0, 3.0],
        costs: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
        positions: vec![],
    };
    let e0 = r.judge(0, 2, 1);
    assert_eq!(
        (e0.feasible_reward, e0.violated, e0.reward),
        (3.0, true, 6.0)
    );
    assert_eq!((e0.agent_type, e0.agent), (0, 1));
    let e1 = r.judge(1, 2, 0);
    assert_eq!((e1.feasible_reward, e1.violated), (1.0, true));
    let clean = EpisodeRecord {
        costs: vec![0.0; 6],
        ..r
    };
    assert_eq!(clean.judge(1, 2, 0).feasible_reward, 6.0);
}

#[test]
fn the_learned_cost_is_minus_log_phi_of_the_standardised_pair() {
    // φ with no hidden layer: σ(w·x + b) with w = (1, 0), b = 0.
    let spec = logistic(2);
    let phi = NativeMlp::try_from_params(&spec, &[1.0, 0.0, 0.0]).unwrap();
    let norm = obs_and_action_norm();
    let c = PhiCost {
        phi: &phi,
        norm: &norm,
        form: CostForm::Log,
    };
    // Standardised obs (3 − 1)/2 = 1: φ = σ(1), cost = ln(1 + e^−1).
    let got = c.cost(&[3.0], &[5.0], &[], &[], 0);
    let want = (1.0 + (-1.0f64).exp()).ln();
    assert!((got - want).abs() < 1e-6, "{got} vs {want}");
}

#[test]
fn a_state_only_phi_gives_the_same_cost_whatever_the_action() {
    // φ = σ(x_obs + x_act) on the standardised pair: with every dim
    // (3 − 1)/2 + (5 − 0)/1 = 6, so cost ln(1 + e^−6); on the state only
    // the action enters as 0: ln(1 + e^−1), for any action.
    let spec = logistic(2);
    let phi = NativeMlp::try_from_params(&spec, &[1.0, 1.0, 0.0]).unwrap();
    let full = obs_and_action_norm();
    let state = full.zeroing_from(1);
    let cost = |norm: &Standardiser, a: f64| {
        PhiCost {
            phi: &phi,
            norm,
            form: CostForm::Log,
        }
        .cost(&[3.0], &[a], &[], &[], 0)
    };
    assert!((cost(&full, 5.0) - (1.0 + (-6.0f64).exp()).ln()).abs() < 1e-6);
    for a in [-1.0, 0.0, 5.0] {
        let got = cost(&state, a);
        assert!(
            (got - (1.0 + (-1.0f64).exp()).ln()).abs() < 1e-6,
            "{a}: {got}"
        );
    }
    // φ's view of standardised rows: borrowed when every dim is kept.
    let rows = [1.0f32, 2.0, 3.0, 4.0];
    assert!(matches!(full.view(&rows), std::borrow::Cow::Borrowed(_)));
    assert_eq!(&*state.view(&rows), [1.0, 0.0, 3.0, 0.0]);
    // Standardised rows are masked the same way.
    let mut rows = vec![1.0f32, 2.0, 3.0, 4.0];
    state.mask(&mut rows);
    assert_eq!(rows, [1.0, 0.0, 3.0, 0.0]);
    full.mask(&mut rows);
    assert_eq!(rows, [1.0, 0.0, 3.0, 0.0]);
}

#[test]
fn phis_views_keep_every_dim_the_observation_or_the_axis_alone() {
    use super::setup::phi_view;
    let norm = Standardiser {
        mean: vec![0.0; 3],
        std: vec![1.0; 3],
        zeroed_from: None,
        zeroed_span: None,
        zeroed_dims: None,
        raw: false,
    };
    // Two rows of (gap, speed, action): two observation dims and one action.
    let rows = [30.0f32, 25.0, 0.5, 12.0, 20.0, -1.0];
    let view = |i| {
        phi_view(&norm, i, PhiScale::Standardised, 2)
            .view(&rows)
            .into_owned()
    };
    assert_eq!(view(PhiInputs::StateAction), rows);
    assert_eq!(view(PhiInputs::State), [30.0, 25.0, 0.0, 12.0, 20.0, 0.0]);
    assert_eq!(view(PhiInputs::Axis), [30.0, 0.0, 0.0, 12.0, 0.0, 0.0]);
}

#[test]
fn a_raw_phi_sees_the_raw_vectors_whichever_way_its_rows_arrive() {
    use super::setup::phi_view;
    // Raw rows of (x, speed, action), standardised by their own fit.
    let raw = [-300.0f32, 5.0, 0.5, 200.0, -7.0, -1.0, 40.0, 1.0, 0.0];
    let norm = Standardiser::fit(&raw, 3);
    let mut std_rows = raw;
    norm.apply(&mut std_rows);
    assert!(std_rows.iter().all(|v| v.abs() < 2.0), "{std_rows:?}");
    let close = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
    // The run's rows are standardised: the raw view undoes the scaling.
    let full = phi_view(&norm, PhiInputs::StateAction, PhiScale::Raw, 2);
    assert!(
        close(&full.view(&std_rows), &raw),
        "{:?}",
        full.view(&std_rows)
    );
    // A cost's rows arrive raw: `apply` leaves them as they are.
    let mut again = raw;
    full.apply(&mut again);
    assert_eq!(again, raw);
    assert!(close(&full.row(&[-300.0, 5.0], &[0.5]), &raw[..3]));
    // Masks still apply, in raw units.
    let state = phi_view(&norm, PhiInputs::State, PhiScale::Raw, 2);
    let v = state.view(&std_rows);
    assert!(
        close(&v, &[-300.0, 5.0, 0.0, 200.0, -7.0, 0.0, 40.0, 1.0, 0.0]),
        "{v:?}"
    );
    // The default view stays the standardised rows.
    let def = phi_view(&norm, PhiInputs::StateAction, PhiScale::Standardised, 2);
    assert_eq!(&*def.view(&std_rows), &std_rows);
}

#[test]
fn a_state_only_phi_cannot_separate_experts_from_nominal_steps_by_their_actions() {
    // Experts and nominal steps share their states and differ only in the
    // action (0 against ±1, a stochastic policy's spread): φ on every dim
    // learns to separate them, φ on the state only cannot.
    let spec = MlpSpec {
        input: 2,
        hidden: vec![8],
        output: 1,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Sigmoid,
    };
    let c = ConstraintParams {
        hidden: vec![8],
        lr: 1e-2,
        lr_decay: 1.0,
        epochs: 300,
        reg: 0.0,
    };
    let states = [-1.0f32, -0.5, 0.0, 0.5, 1.0];
    let expert_raw: Vec<f32> = states.iter().flat_map(|&s| [s, 0.0]).collect();
    let nom_raw: Vec<f32> = states
        .iter()
        .enumerate()
        .flat_map(|(i, &s)| [s, if i % 2 == 0 { 1.0 } else { -1.0 }])
        .collect();
    let gap = |inputs: PhiInputs| {
        let norm = Standardiser {
            mean: vec![0.0, 0.0],
            std: vec![1.0, 1.0],
            zeroed_from: None,
            zeroed_span: None,
            zeroed_dims: None,
            raw: false,
        };
        let norm = match inputs {
            PhiInputs::StateAction => norm,
            PhiInputs::State | PhiInputs::Axis => norm.zeroing_from(1),
        };
        let (mut ex, mut nx) = (expert_raw.clone(), nom_raw.clone());
        norm.apply(&mut ex);
        norm.apply(&mut nx);
        let mut phis = vec![NativeMlp::try_new(&spec, 7).unwrap()];
        let mut opts = vec![Adam::new(AdamConfig {
            lr: c.lr,
            ..Default::default()
        })];
        train_phis(
            &mut phis,
            &mut opts,
            &c,
            &crate::methods::kit::loss::Bce,
            0,
            &ex,
            &[0, 0, 0, 0, 0],
            &[0; 5],
            &nx,
            &[0; 5],
            &[0, 1, 2, 3, 4],
            &mut [Vec::new()],
            0,
            0.0,
            2,
            &mut Vec::new(),
        )
        .unwrap();
        let mean = |x: &[f32]| phis[0].forward(x, 5).iter().sum::<f32>() / 5.0;
        mean(&ex) - mean(&nx)
    };
    let full = gap(PhiInputs::StateAction);
    let state = gap(PhiInputs::State);
    assert!(
        full > 0.3,
        "φ on (s, a) should separate by the action: {full}"
    );
    assert!(
        state.abs() < 1e-6,
        "φ on s alone sees the same rows: {state}"
    );
}

/// φ(x) = σ(w·x + b) on `input` inputs, no hidden layer.
fn logistic(input: usize) -> MlpSpec {
    MlpSpec {
        input,
        ..logistic_1d()
    }
}

/// (obs, action) of one dim each: obs standardised as (o − 1)/2, the action as is.
fn obs_and_action_norm() -> Standardiser {
    Standardiser {
        mean: vec![1.0, 0.0],
        std: vec![2.0, 1.0],
        zeroed_from: None,
        zeroed_span: None,
        zeroed_dims: None,
        raw: false,
    }
}

/// φ(x) = σ(w·x + b) on one input: the smallest φ the loss tests need.
fn logistic_1d() -> MlpSpec {
    MlpSpec {
        input: 1,
        hidden: vec![],
        output: 1,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Sigmoid,
    }
}

/// A φ loss that records the nominal batches it is given and stops.
struct Spy(std::cell::RefCell<Vec<(Vec<usize>, usize)>>);

impl ConstraintLoss for Spy {
    type State = ();
    fn begin(&self, _: &[f32], n: &StepBatch) {
        self.0.borrow_mut().push((n.traj.clone(), n.n_traj));
    }
    fn grad(
        &self,
        _: &(),
        _: &[f32],
        _: &StepBatch,
        _: &[f32],
        _: &StepBatch,
        _: f64,
    ) -> Option<crate::methods::kit::loss::LossGrad> {
        None
    }
}

#[test]
fn phi_sees_each_nominal_step_with_its_own_trajectory_replay_included() {
    // Code 0's nominal trajectories have 1 and 3 steps (code 1's 2 steps
    // sit between them); one past iteration is kept.
    let spec = logistic_1d();
    let mut phis = vec![NativeMlp::try_new(&spec, 1).unwrap()];
    let mut opts = vec![Adam::new(AdamConfig::default())];
    let c = ConstraintParams {
        hidden: vec![],
        lr: 1e-3,
        lr_decay: 1.0,
        epochs: 1,
        reg: 0.0,
    };
    let spy = Spy(Default::default());
    let mut replay = vec![Vec::new()];
    let nom_x = [0.0f32; 6];
    let nom_code = [0, 1, 1, 0, 0, 0];
    let nom_traj = [0, 1, 1, 2, 2, 2];
    for it in 0..2 {
        train_phis(
            &mut phis,
            &mut opts,
            &c,
            &spy,
            it,
            &[0.0],
            &[0],
            &[0],
            &nom_x,
            &nom_code,
            &nom_traj,
            &mut replay,
            1,
            0.0,
            1,
            &mut Vec::new(),
        )
        .unwrap();
    }
    let seen = spy.0.into_inner();
    assert_eq!(seen[0], (vec![0, 1, 1, 1], 2));
    assert_eq!(seen[1], (vec![0, 1, 1, 1, 2, 3, 3, 3], 4));
}

#[test]
fn expert_budget_is_the_mean_learned_cost_of_each_codes_own_expert_steps() {
    // φ_0(x) = σ(2x), φ_1(x) = σ(1), φ_2 has no expert steps.
    let spec = logistic_1d();
    let phis = vec![
        NativeMlp::try_from_params(&spec, &[2.0, 0.0]).unwrap(),
        NativeMlp::try_from_params(&spec, &[0.0, 1.0]).unwrap(),
        NativeMlp::try_from_params(&spec, &[1.0, 0.0]).unwrap(),
    ];
    let sig = |v: f64| 1.0 / (1.0 + (-v).exp());
    let x = [0.5, -1.0, 1.5];
    let codes = [0, 1, 0];
    let b = expert_budgets(&phis, &x, &codes, 1, CostForm::Log);
    let want0 = (-sig(1.0).ln() - sig(3.0).ln()) / 2.0;
    let want1 = -sig(1.0).ln();
    assert!((b[0].unwrap() - want0).abs() < 1e-6, "{b:?} vs {want0}");
    assert!((b[1].unwrap() - want1).abs() < 1e-6, "{b:?} vs {want1}");
    assert_eq!(b[2], None);
    let soft = expert_budgets(&phis, &x, &codes, 1, CostForm::Soft);
    assert!((soft[0].unwrap() - (2.0 - sig(1.0) - sig(3.0)) / 2.0).abs() < 1e-6);
}

#[test]
fn expert_negatives_teach_phi_z_that_the_other_codes_experts_are_infeasible() {
    // Code 0's experts and nominal steps both sit at x = +1, so objective
    // (7) tells φ_0 nothing about x = −1, where code 1's experts are.
    // With negatives, φ_0(−1) must fall below one half; without, it stays
    // where the initialisation put it.
    let spec = logistic_1d();
    let c = ConstraintParams {
        hidden: vec![],
        lr: 0.05,
        lr_decay: 1.0,
        epochs: 200,
        reg: 0.0,
    };
    let phi0_at = |w: f64| {
        let mut phis = vec![
            NativeMlp::try_from_params(&spec, &[0.0, 0.0]).unwrap(),
            NativeMlp::try_from_params(&spec, &[0.0, 0.0]).unwrap(),
        ];
        let mut opts = vec![
            Adam::new(AdamConfig::default()),
            Adam::new(AdamConfig::default()),
        ];
        let mut metrics = Vec::new();
        train_phis(
            &mut phis,
            &mut opts,
            &c,
            &crate::methods::kit::loss::Eq7,
            0,
            &[1.0, 1.0, -1.0, -1.0],
            &[0, 0, 1, 1],
            &[0, 0, 1, 1],
            &[1.0, 1.0, -1.0, -1.0],
            &[0, 0, 1, 1],
            &[0, 0, 1, 1],
            &mut [Vec::new(), Vec::new()],
            0,
            w,
            1,
            &mut metrics,
        )
        .unwrap();
        let seen = metrics
            .iter()
            .any(|(k, _)| k == "train/phi_other_experts/code0");
        (phis[0].forward(&[-1.0], 1)[0], seen)
    };
    let (without, seen_without) = phi0_at(0.0);
    let (with, seen_with) = phi0_at(1.0);
    assert!((without - 0.5).abs() < 1e-6, "{without}");
    assert!(with < 0.2, "φ_0(−1) = {with} with negatives");
    assert!(!seen_without && seen_with);
}

#[test]
fn crossing_is_interpolated_signed_and_nearest_to_the_truth() {
    let xs = [-4.0, -2.0, 0.0, 2.0, 4.0];
    // Low on the left, rising through 0.5 between −4 and −2 (at −3), and
    // falling through it between 2 and 4 (at 3).
    let phi = [0.0, 1.0, 1.0, 0.8, 0.2];
    // Type 0 (infeasible below): the rising crossing, wherever the truth.
    assert_eq!(crossing_nearest(&xs, &phi, -3.0, false), Some(-3.0));
    assert_eq!(crossing_nearest(&xs, &phi, 3.0, false), Some(-3.0));
    // Type 1 (infeasible above): the falling one, even with the rising
    // one nearer the truth (|−3 − (−1)| = 2 < |3 − (−1)| = 4).
    let c = crossing_nearest(&xs, &phi, 3.0, true).unwrap();
    assert!((c - 3.0).abs() < 1e-12, "{c}");
    let c = crossing_nearest(&xs, &phi, -1.0, true).unwrap();
    assert!((c - 3.0).abs() < 1e-12, "{c}");
    // Of two falling crossings, the nearer: 0.5 at x = −1 and x = 3.
    let two = [1.0, 0.0, 1.0, 1.0, 0.0];
    let c = crossing_nearest(&xs, &two, -2.0, true).unwrap();
    assert!((c + 3.0).abs() < 1e-12, "{c}");
    let c = crossing_nearest(&xs, &two, 2.0, true).unwrap();
    assert!((c - 3.0).abs() < 1e-12, "{c}");
    // Touching 0.5 from above and falling on counts once, at the touch.
    assert_eq!(
        crossing_nearest(&xs, &[0.9, 0.5, 0.2, 0.2, 0.2], 0.0, true),
        Some(-2.0)
    );
    assert_eq!(crossing_nearest(&xs, &[0.9; 5], 0.0, true), None);
    assert_eq!(
        crossing_nearest(&xs, &[0.1, 0.2, 0.3, 0.2, 0.1], 0.0, false),
        None
    );
}
