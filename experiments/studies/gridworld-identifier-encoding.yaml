# What the Gridworld's identifier is fed (docs/findings/gridworld-identification.md):
# the identifying methods with the one-hot (cell, action) encoding, and MMICRL
# also with the identifier fitted to the experts under the previous round's
# codes, against the defaults of experiments/gridworld.yaml (the same run ids).
name: gridworld-identifier-encoding
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
methods:
  - mmicrl
  - mmicrl-ld
  - infogail-icrl
  - {method: mmicrl, label: mmicrl-one-hot, identifier_encoding: one_hot}
  - {method: mmicrl-ld, label: mmicrl-ld-one-hot, identifier_encoding: one_hot}
  - {method: infogail-icrl, label: infogail-icrl-one-hot, identifier_encoding: one_hot}
  - {method: mmicrl, label: mmicrl-with-experts, identifier_data: with_experts}
  - {method: mmicrl, label: mmicrl-one-hot-with-experts, identifier_encoding: one_hot, identifier_data: with_experts}
