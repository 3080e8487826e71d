# Does the forward agents' cost scaling matter? (docs/deviations.md item 44)
# MMICRL with the learned cost −log φ scaled for the cost critic as the
# reference's VecNormalize does (the default) against unscaled, seed 123,
# quick profile. Experts as in mujoco.yaml (same dataset key, so a store that
# ran mujoco.yaml reuses them).
name: mujoco-cost-scaling
seeds: [123]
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
  - {method: mmicrl, label: mmicrl-unscaled, forward_cost_scaling: false, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
