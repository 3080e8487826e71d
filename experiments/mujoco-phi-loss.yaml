# φ's loss on MuJoCo: objective (7) (our default, deviation 20) against the
# reference MMICRL code's per-step BCE (`constraint_loss: bce`), the three seeds of mujoco.yaml,
# quick profile. Plain `mmicrl` is the same run as mujoco.yaml's, so a store
# that ran that spec reuses it. Findings in docs/deviations.md.
name: mujoco-phi-loss
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-ant}
  - mujoco: {task: blocked-walker}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-bce, constraint_loss: bce}
