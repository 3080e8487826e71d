# The reference's `use_expert_negative` on Half-Cheetah (its MMICRL config
# uses it there and on Swimmer, with w = 0.5): φ_z also learns that the steps
# of the experts identified as another type are infeasible for z. Plain
# `mmicrl` is the same run as mujoco.yaml's, so a store that ran that spec
# reuses it. Quick profile, the three seeds of mujoco.yaml. Findings in
# docs/deviations.md.
name: mujoco-expert-negatives
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-neg, expert_negatives: 0.5}
