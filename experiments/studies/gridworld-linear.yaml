# The Gridworld experiment with a per-cell (linear) constraint model for every
# method: phi = sigmoid(w . onehot(cell) + b), i.e. `hidden: []`, instead of the
# MLP [64, 64]. An MLP on one-hot cells shares its hidden layers across cells,
# so pushing expert cells towards "safe" drags unvisited cells along and the
# maximum-entropy loss forgets cells the policy stopped visiting
# (docs/findings/gridworld-paper-claims.md). Plus MMICRL without the contrastive term and
# with nominal replay.
name: gridworld-linear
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
  - meicrl
  - b2cl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
  - {method: mmicrl, label: mmicrl-w0, contrastive_weight: 0.0}
  - {method: mmicrl, label: mmicrl-w0-replay, contrastive_weight: 0.0, nominal_replay: 19}
overrides:
  mmicrl: {hidden: []}
  mmicrl-ld: {hidden: []}
  infogail-icrl: {hidden: []}
  meicrl: {hidden: []}
  b2cl: {hidden: []}
