# φ's loss on MuJoCo: the reference MMICRL code's per-step BCE (the MuJoCo
# default, deviation 46) against objective (7) (`constraint_loss: me`, the
# Gridworld's default, deviation 20), the three seeds of mujoco.yaml, quick
# profile. Plain `mmicrl` is the same run as mujoco.yaml's, so a store that ran
# that spec reuses it. Findings in docs/deviations.md item 46 and docs/findings/mujoco-objective-7-sweep.md.
name: mujoco-phi-loss
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-ant}
  - mujoco: {task: blocked-walker}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-me, constraint_loss: me, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
