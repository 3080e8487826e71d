# The Gridworld's forward solver and budget: the former fixed dual ascent
# (20 rounds of nu += 0.1 (J_c - eps) on the soft cost 1 - phi with eps = 0,
# an infeasible problem) against the exact CMDP solver, with the budget
# eps = 0, with each code's experts' own discounted learned cost
# (expert_budget), and with the hard cost 1[phi < 0.5] at eps = 0. Every
# method gets every variant. Findings: docs/findings/gridworld-solver.md.
name: gridworld-solver
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
methods:
  - {method: mmicrl, label: mmicrl-ascent, solver: dual_ascent}
  - {method: mmicrl, label: mmicrl-exact, solver: exact}
  - {method: mmicrl, label: mmicrl-exact-eb, solver: exact, expert_budget: true}
  - {method: mmicrl, label: mmicrl-exact-hard, solver: exact, cost: hard}
  - {method: mmicrl-ld, label: mmicrl-ld-ascent, solver: dual_ascent}
  - {method: mmicrl-ld, label: mmicrl-ld-exact-eb, solver: exact, expert_budget: true}
  - {method: mmicrl-ld, label: mmicrl-ld-exact-hard, solver: exact, cost: hard}
  - {method: infogail-icrl, label: infogail-ascent, solver: dual_ascent}
  - {method: infogail-icrl, label: infogail-exact-eb, solver: exact, expert_budget: true}
  - {method: infogail-icrl, label: infogail-exact-hard, solver: exact, cost: hard}
  - {method: meicrl, label: meicrl-ascent, solver: dual_ascent}
  - {method: meicrl, label: meicrl-exact-eb, solver: exact, expert_budget: true}
  - {method: meicrl, label: meicrl-exact-hard, solver: exact, cost: hard}
  - {method: b2cl, label: b2cl-ascent, solver: dual_ascent}
  - {method: b2cl, label: b2cl-exact-eb, solver: exact, expert_budget: true}
  - {method: b2cl, label: b2cl-exact-hard, solver: exact, cost: hard}
