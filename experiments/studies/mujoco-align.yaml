# Items 54-55 (docs/deviations.md) beside plain MMICRL on the three Blocked
# environments other than Ant (Ant: mujoco-ant-align.yaml): do the
# between-trajectory dims and the code alignment keep what MMICRL already
# identifies there? Quick profile, each environment's reference expert count,
# MMICRL's defaults otherwise (φ's lr decay included).
name: mujoco-align
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-swimmer}
  - mujoco: {task: blocked-walker}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-between-align, identifier_inputs: between_trajectories, align_codes: true}
  # Renaming only where the last split agrees beyond chance (item 56): on
  # Half-Cheetah seed 456 the unconditional alignment carried round 2's
  # chance-level names onto round 3's exact split. Yet
  # seed 456 fails the same way without those renamings, so the alignment
  # was not the cause.
  - {method: mmicrl, label: mmicrl-between-alignsig, identifier_inputs: between_trajectories, align_codes: true, align_alpha: 0.05}
  # The significant-only alignment on every dim: does it keep plain MMICRL's
  # results where the identification is already exact?
  - {method: mmicrl, label: mmicrl-alignsig, align_codes: true, align_alpha: 0.05}
