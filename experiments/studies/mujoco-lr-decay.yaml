# φ's per-iteration lr decay (the reference's 0.6, item 37) against a constant
# lr (`lr_decay: 1.0`) on the three Blocked environments whose default keeps
# the decay; Ant's default is the constant lr (docs/deviations.md item 57,
# and docs/findings/ant-phi-lr-decay.md; measured in docs/findings/ant-defaults.md). MMICRL, quick profile, each
# environment's reference expert count, its defaults otherwise. `mmicrl` here
# is the same run as experiments/mujoco.yaml's and mujoco-align.yaml's.
name: mujoco-lr-decay
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-swimmer}
  - mujoco: {task: blocked-walker}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-nodecay, lr_decay: 1.0}
