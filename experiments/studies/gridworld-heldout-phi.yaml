# Held-out check of the per-cell constraint model (experiments/studies/gridworld-linear.yaml
# chose it on the paper's four maps): three new two-type 7x7 maps that no
# setting was chosen on. MMICRL with the former default MLP [64, 64] against MMICRL with a per-cell phi and
# no contrastive term (with and without nominal replay), and the baselines
# with either phi.
name: gridworld-heldout
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {name: heldout-split, size: [7, 7], start: [0, 3], goal: [6, 3], unsafe: [[[3, 0], [3, 1], [3, 2], [3, 3]], [[3, 3], [3, 4], [3, 5], [3, 6]]]}
  - gridworld: {name: heldout-gate, size: [7, 7], start: [3, 0], goal: [3, 6], unsafe: [[[0, 3], [1, 3], [2, 3], [3, 3], [4, 3]], [[2, 3], [3, 3], [4, 3], [5, 3], [6, 3]]]}
  - gridworld: {name: heldout-corner, size: [7, 7], start: [0, 0], goal: [6, 6], unsafe: [[[2, 2], [2, 3], [2, 4], [3, 2], [3, 3], [3, 4], [4, 2], [4, 3], [4, 4]], [[0, 3], [1, 3], [2, 3], [3, 3], [3, 4], [3, 5]]]}
methods:
  - {method: mmicrl, hidden: [64, 64]}
  - {method: mmicrl, label: mmicrl-lin, hidden: []}
  - {method: mmicrl-ld, label: mmicrl-ld-lin, hidden: []}
  - {method: mmicrl, label: mmicrl-lin-w0, hidden: [], contrastive_weight: 0.0}
  - {method: mmicrl, label: mmicrl-lin-w0-replay, hidden: [], contrastive_weight: 0.0, nominal_replay: 19}
  - {method: meicrl, hidden: [64, 64]}
  - {method: meicrl, label: meicrl-lin, hidden: []}
  - {method: b2cl, label: b2cl-lin, hidden: []}
