# Single-type sanity check of the learners' discount (docs/findings/
# gridworld-paper-claims.md): one agent type behind a wall, a 5x5 map (short detour) and a 7x7
# map (setting 1's type-1 wall, a 14-step detour), learners solved at gamma
# 0.7 (the reference's Gridworld value and our default) and 0.9.
name: gridworld-sanity
seeds: [1, 2, 3]
expert_rollouts: 10
eval_episodes: 10
environments:
  - gridworld: {name: wall5, size: [5, 5], start: [0, 0], goal: [4, 0], unsafe: [[[2, 0], [2, 1], [2, 2]]]}
  - gridworld: {name: wall7, size: [7, 7], start: [0, 0], goal: [6, 0], unsafe: [[[3, 0], [3, 1], [3, 2], [3, 3], [3, 4]]]}
methods:
  - {method: meicrl, label: meicrl-g0.7, gamma: 0.7}
  - {method: meicrl, label: meicrl-g0.9, gamma: 0.9}
  - {method: mmicrl, label: mmicrl-g0.7, gamma: 0.7}
  - {method: mmicrl, label: mmicrl-g0.9, gamma: 0.9}
# Measured with phi as the MLP [64, 64] (the default before the per-cell phi).
overrides:
  meicrl: {hidden: [64, 64]}
  mmicrl: {hidden: [64, 64]}
