# What MMICRL's identifier is trained on. Algorithm 2 (and the reference) fit
# the CFDE to the generated trajectories only; on settings 2 and 4 the
# identification then stays near 60%, although the experts' own occupancy
# separates every trajectory (a leave-one-out count model identifies 100%).
# `identifier_data: with_experts` adds the expert pairs under the previous
# round's codes (a hard-EM step; round 1 starts from a random balanced split).
name: gridworld-identifier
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
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-em, identifier_data: with_experts}
  - mmicrl-ld
  - {method: mmicrl-ld, label: mmicrl-ld-em, identifier_data: with_experts}
  - infogail-icrl
  - {method: infogail-icrl, label: infogail-icrl-em, identifier_data: with_experts}
