use super::*;
use crate::seed::{Rng, SeedTree};
use rand::Rng as _;

/// A random deterministic MDP with one terminal state reachable from the start.
fn random_mdp(rng: &mut Rng, n_states: usize, n_actions: usize) -> TabularMdp {
    let terminal: Vec<bool> = (0..n_states).map(|s| s == n_states - 1).collect();
    let mut next: Vec<usize> = (0..n_states * n_actions)
        .map(|_| rng.gen_range(0..n_states))
        .collect();
    // A chain 0 → 1 → … → terminal through action 0 keeps the goal reachable.
    for s in 0..n_states - 1 {
        next[s * n_actions] = s + 1;
    }
    TabularMdp {
        n_states,
        n_actions,
        next,
        terminal,
        start: 0,
    }
}

fn settings(beta: f64) -> SolverSettings {
    SolverSettings {
        gamma: 0.8,
        temperature: beta,
        ..Default::default()
    }
}

#[test]
fn certificates_hold_on_random_small_mdps() {
    let mut rng = SeedTree::new(7).rng("cmdp");
    let mut active = 0;
    for case in 0..60 {
        let (ns, na) = (rng.gen_range(3..9), rng.gen_range(2..5));
        let mdp = random_mdp(&mut rng, ns, na);
        let r: Vec<f64> = (0..ns * na).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let c: Vec<f64> = (0..ns * na).map(|_| rng.gen_range(0.0..1.0)).collect();
        let beta = [0.0, 0.05, 0.3][case % 3];
        let s = settings(beta);
        let lo = least_cost(&mdp, &c, &s);
        let free = solve(
            &mdp,
            &r,
            &c,
            f64::INFINITY,
            &s,
            &ExactSettings::default(),
            0.0,
        );
        let hi = free.certificate.cost;
        let eps = lo + rng.gen_range(0.1..0.9) * (hi - lo);
        let sol = solve(&mdp, &r, &c, eps, &s, &ExactSettings::default(), 0.0);
        let cert = sol.certificate;
        assert!(cert.holds(1e-6), "case {case} (β {beta}): {cert:?}");
        if hi - lo > 1e-6 {
            assert_eq!(cert.status, Status::Active, "case {case}: {cert:?}");
            assert!(sol.nu > 0.0);
            active += 1;
        }
    }
    assert!(active > 30, "only {active} cases had a binding budget");
}

/// Every deterministic policy of `mdp`, as probability tables.
fn deterministic_policies(mdp: &TabularMdp) -> Vec<Vec<f64>> {
    let (ns, na) = (mdp.n_states, mdp.n_actions);
    let count = na.pow(ns as u32);
    (0..count)
        .map(|mut code| {
            let mut p = vec![0.0; ns * na];
            for s in 0..ns {
                p[s * na + code % na] = 1.0;
                code /= na;
            }
            p
        })
        .collect()
}

#[test]
fn hard_cmdp_optimum_equals_the_best_two_point_mixture_by_brute_force() {
    // Three states, three actions: 0 → {0, 1, 2}, 1 → {0, 1, 2}, 2 terminal.
    let mdp = TabularMdp {
        n_states: 3,
        n_actions: 3,
        next: vec![1, 2, 0, 2, 0, 1, 2, 2, 2],
        terminal: vec![false, false, true],
        start: 0,
    };
    let r = vec![0.1, 1.0, 0.0, 0.8, 0.2, 0.3, 0.0, 0.0, 0.0];
    let c = vec![0.0, 1.0, 0.2, 0.1, 0.0, 0.5, 0.0, 0.0, 0.0];
    let s = settings(0.0);
    let pols = deterministic_policies(&mdp);
    let jr: Vec<f64> = pols
        .iter()
        .map(|p| discounted(&mdp, p, &r, 0.8, 0.0))
        .collect();
    let jc: Vec<f64> = pols
        .iter()
        .map(|p| discounted(&mdp, p, &c, 0.8, 0.0))
        .collect();
    for eps in [0.05, 0.2, 0.35, 0.6] {
        // The best feasible mixture λ·π_i + (1−λ)·π_j (occupancy space), λ ∈ [0, 1].
        let mut best = f64::NEG_INFINITY;
        for i in 0..pols.len() {
            for j in 0..pols.len() {
                if jc[i] <= eps {
                    best = best.max(jr[i]);
                } else if jc[j] < eps {
                    let l = (eps - jc[j]) / (jc[i] - jc[j]);
                    best = best.max(l * jr[i] + (1.0 - l) * jr[j]);
                }
            }
        }
        let sol = solve(&mdp, &r, &c, eps, &s, &ExactSettings::default(), 0.0);
        assert!(
            sol.certificate.holds(1e-6),
            "ε {eps}: {:?}",
            sol.certificate
        );
        assert!(
            (sol.value - best).abs() < 1e-6,
            "ε {eps}: solver {} against brute force {best}",
            sol.value
        );
    }
}

#[test]
fn an_infeasible_budget_is_reported_and_an_inactive_one_needs_no_multiplier() {
    // From 0: a0 → terminal with cost 1 and reward 1; a1 → 1 with cost 0.5, whose
    // a0 enters the terminal with cost 0.5. Least cost from 0: 0.5 + 0.8·0.5 = 0.9.
    let mdp = TabularMdp {
        n_states: 3,
        n_actions: 2,
        next: vec![2, 1, 2, 1, 2, 2],
        terminal: vec![false, false, true],
        start: 0,
    };
    let r = vec![1.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let c = vec![1.0, 0.5, 0.5, 0.5, 0.0, 0.0];
    let s = settings(0.0);
    let e = ExactSettings::default();
    let bad = solve(&mdp, &r, &c, 0.5, &s, &e, 0.0);
    assert_eq!(bad.certificate.status, Status::Infeasible);
    assert!((bad.certificate.least_cost - 0.9).abs() < 1e-9);
    assert!(!bad.certificate.holds(1e-6));
    let free = solve(&mdp, &r, &c, 1.0, &s, &e, 0.0);
    assert_eq!(free.certificate.status, Status::Inactive);
    assert_eq!(free.nu, 0.0);
    assert_eq!(free.probs[0], 1.0);
    assert!(free.certificate.holds(1e-9));
}

#[test]
fn the_soft_solution_matches_the_lagrangian_closed_form() {
    // One decision: a0 ends with reward 1 and cost 1, a1 ends with reward 0 and
    // cost 0. With temperature β, π(a0) = σ((1 − ν)/β); the budget ε binds at
    // π(a0) = ε, i.e. ν* = 1 − β·logit(ε).
    let mdp = TabularMdp {
        n_states: 2,
        n_actions: 2,
        next: vec![1, 1, 1, 1],
        terminal: vec![false, true],
        start: 0,
    };
    let r = vec![1.0, 0.0, 0.0, 0.0];
    let c = vec![1.0, 0.0, 0.0, 0.0];
    let (beta, eps) = (0.2, 0.3);
    let sol = solve(
        &mdp,
        &r,
        &c,
        eps,
        &settings(beta),
        &ExactSettings::default(),
        0.0,
    );
    let nu = 1.0 - beta * (eps / (1.0 - eps)).ln();
    assert!((sol.nu - nu).abs() < 1e-6, "ν {} against {nu}", sol.nu);
    assert!((sol.probs[0] - eps).abs() < 1e-8);
    assert!(sol.certificate.holds(1e-8), "{:?}", sol.certificate);
}
