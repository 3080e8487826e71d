# The forward solver's temperature β under mirror-symmetric routes. On
# settings 2 and 4 each type's experts take one of two mirror-image routes;
# at β = 0.01 each code's nominal policy takes one side almost
# deterministically, so the density of a code never sees the other side of
# its type. A higher β keeps both routes of near-equal value in each code's
# nominal data (and in its evaluation's argmax only the values count).
# MMICRL and the two baselines at the default 0.01 and at 0.02, 0.05 and
# 0.1, each MMICRL value also with the true types. Findings:
# docs/findings/gridworld-temperature.md.
name: gridworld-temperature
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
methods:
  - {method: mmicrl, label: mmicrl-t001}
  - {method: mmicrl, label: mmicrl-t002, temperature: 0.02}
  - {method: mmicrl, label: mmicrl-t005, temperature: 0.05}
  - {method: mmicrl, label: mmicrl-t01, temperature: 0.1}
  - {method: mmicrl, label: known-t002, temperature: 0.02, known_types: true}
  - {method: mmicrl, label: known-t005, temperature: 0.05, known_types: true}
  - {method: meicrl, label: meicrl-t002, temperature: 0.02}
  - {method: meicrl, label: meicrl-t005, temperature: 0.05}
  - {method: b2cl, label: b2cl-t002, temperature: 0.02}
  - {method: b2cl, label: b2cl-t005, temperature: 0.05}
