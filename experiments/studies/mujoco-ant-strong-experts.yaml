# Blocked Ant with stronger experts at the quick budget. The quick profile's
# Ant experts train 2M steps per type at the reference's Ant lr of 3e-5 and
# end 2-4 units from the origin (final root x +3.6 / −2.9, returns 1676 /
# 973), where the reference's, on 10M steps, reach x ≈ ±40-70 (returns
# 15k-20k). On Half-Cheetah, whose experts part by hundreds of units, the
# CFDE identifies them exactly; on Ant it stays near chance and its split
# does not follow the direction the codes' policies run
# (docs/findings/blocked-ant-identification.md). The paper's 10M
# steps (mujoco-ant-paper-experts.yaml) take about 9 CPU-hours here, so
# these experts take the reference's lr for the other three environments,
# 3e-4 (`expert_lr`, docs/deviations.md item 53), on the same 2M steps. The
# learners: MMICRL, quick profile, the reference's 50 expert trajectories,
# no φ lr decay, as mujoco-ant-identifier-inputs.yaml's `mmicrl-50-nodecay`.
# Measured (docs/findings/
# blocked-ant-identification.md): the experts came out at 3353.9 (final x +8.75) and 471.3 (−1.59),
# stronger for type 0 and weaker for type 1. `mmicrl-50-nodecay` then
# identifies 0.92 at the end of all three seeds, but z1's return falls below
# 0. The bar is not met. `mmicrl-50-known-nodecay` and
# `mmicrl-50-rootx-nodecay` were not run here.
name: mujoco-ant-strong-experts
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant, expert_lr: 3.0e-4}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  - {method: mmicrl, label: mmicrl-50-known-nodecay, known_types: true, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  # Diagnostic: the CFDE sees the root x alone (docs/deviations.md item 51).
  - {method: mmicrl, label: mmicrl-50-rootx-nodecay, identifier_inputs: root_x, lr_decay: 1.0, align_codes: false}
