# Identification or the forward problem? MMICRL on Blocked Ant identifies its
# experts at about chance (ident accuracy ~0.6) with 5 or 25 trajectories per
# type, while on Half-Cheetah it identifies them exactly and meets the bar.
# `known_types: true` hands every round the demonstrations' true types (the
# reference's `semi_check` mode), so whatever still fails is the forward
# problem under the learned costs, not the identification.
# The baseline's label is mujoco-ant-experts.yaml's, so a store that holds
# those runs shares them. MMICRL, quick profile, the reference's 50 expert
# trajectories (the default since docs/deviations.md item 48), 3 seeds.
# Measured (docs/findings/ant-true-types.md): with
# the true types, z0 ends at 1.09 / 0.04 / 1.34 of its expert and z1 at
# −0.20 / 0.42 / 0.05, all at 0% violations. φ separates more sharply and ν
# rises as before, so on Ant the forward problem fails, not the identification.
name: mujoco-known-types
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-50, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-50-known, known_types: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
