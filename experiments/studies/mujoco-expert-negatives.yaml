# The reference's `use_expert_negative` on Half-Cheetah (its MMICRL config
# uses it there and on Swimmer, with w = 0.5): φ_z also learns that the steps
# of the experts identified as another type are infeasible for z; with
# objective (7) and with the reference's BCE. Written when objective (7) was
# the default; since docs/deviations.md item 46 the MuJoCo default is BCE
# with w = 0.5 on Half-Cheetah, so plain `mmicrl` now computes what
# `mmicrl-bce-neg` asks for (and is mujoco.yaml's run, the same id). Quick
# profile, the three seeds of mujoco.yaml. Measured in docs/deviations.md item 46.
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
  - {method: mmicrl, label: mmicrl-bce, constraint_loss: bce}
  - {method: mmicrl, label: mmicrl-bce-neg, constraint_loss: bce, expert_negatives: 0.5}
