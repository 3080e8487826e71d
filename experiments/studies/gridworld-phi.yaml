# Which constraint-model shape should the Gridworld default be? phi as the MLP
# [64, 64] (the former default), the small MLPs [20] (the benchmark's MEICRL phi) and [16], and a per-cell model (`hidden: []`, now the default,
# with the default reg 0.1 and with reg 0) for MMICRL (default weights) and
# MEICRL, on the paper's four settings, the three held-out maps and the two
# single-type walls.
name: gridworld-phi
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
  - gridworld: {name: heldout-split, size: [7, 7], start: [0, 3], goal: [6, 3], unsafe: [[[3, 0], [3, 1], [3, 2], [3, 3]], [[3, 3], [3, 4], [3, 5], [3, 6]]]}
  - gridworld: {name: heldout-gate, size: [7, 7], start: [3, 0], goal: [3, 6], unsafe: [[[0, 3], [1, 3], [2, 3], [3, 3], [4, 3]], [[2, 3], [3, 3], [4, 3], [5, 3], [6, 3]]]}
  - gridworld: {name: heldout-corner, size: [7, 7], start: [0, 0], goal: [6, 6], unsafe: [[[2, 2], [2, 3], [2, 4], [3, 2], [3, 3], [3, 4], [4, 2], [4, 3], [4, 4]], [[0, 3], [1, 3], [2, 3], [3, 3], [3, 4], [3, 5]]]}
  - gridworld: {name: wall5, size: [5, 5], start: [0, 0], goal: [4, 0], unsafe: [[[2, 0], [2, 1], [2, 2]]]}
  - gridworld: {name: wall7, size: [7, 7], start: [0, 0], goal: [6, 0], unsafe: [[[3, 0], [3, 1], [3, 2], [3, 3], [3, 4]]]}
methods:
  - {method: mmicrl, label: mmicrl-mlp64, hidden: [64, 64]}
  - {method: mmicrl, label: mmicrl-mlp20, hidden: [20]}
  - {method: mmicrl, label: mmicrl-mlp16, hidden: [16]}
  - {method: mmicrl, label: mmicrl-cell, hidden: []}
  - {method: mmicrl, label: mmicrl-cell-reg0, hidden: [], reg: 0.0}
  - {method: meicrl, label: meicrl-mlp64, hidden: [64, 64]}
  - {method: meicrl, label: meicrl-mlp20, hidden: [20]}
  - {method: meicrl, label: meicrl-mlp16, hidden: [16]}
  - {method: meicrl, label: meicrl-cell, hidden: []}
  - {method: meicrl, label: meicrl-cell-reg0, hidden: [], reg: 0.0}
