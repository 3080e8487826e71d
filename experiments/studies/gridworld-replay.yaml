# Does keeping past nominal data in each code's constraint loss counter the
# ME loss's forgetting (docs/findings/gridworld-paper-claims.md)? MMICRL with every past
# iteration's nominal steps kept (nominal_replay: 19), with and without the
# contrastive term, on the four settings and the single-type 7x7 wall.
name: gridworld-replay
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
  - gridworld: {name: wall7, size: [7, 7], start: [0, 0], goal: [6, 0], unsafe: [[[3, 0], [3, 1], [3, 2], [3, 3], [3, 4]]]}
methods:
  - {method: mmicrl, label: mmicrl-replay, nominal_replay: 19}
  - {method: mmicrl, label: mmicrl-replay-w0, nominal_replay: 19, contrastive_weight: 0.0}
# Measured with phi as the MLP [64, 64] (the default before the per-cell phi).
overrides:
  mmicrl: {hidden: [64, 64]}
