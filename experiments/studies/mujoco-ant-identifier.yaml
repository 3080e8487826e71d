# What the CFDE is fitted to, on Blocked Ant. With the true types and without
# φ's lr decay, MMICRL meets the reproduction bar on Ant (seed 123);
# with the identification instead, it stays near chance (0.52-0.72) and the
# codes' majority type flips between rounds, so both codes run one way and
# one type violates. The CFDE is fitted to the nominal pairs only (Algorithm
# 2, the reference), which in the first rounds come from two codes whose
# policies do not yet differ. `identifier_data: with_experts` adds the expert
# pairs under the previous round's codes (a hard-EM step on the experts
# themselves; the reference
# fits only to generated data),
# so that each code's density follows the experts it was given. MMICRL, quick
# profile, the reference's 50 expert trajectories, no φ lr decay. The
# baselines are mujoco-ant-lr-decay.yaml's `mmicrl-50-nodecay` (the same
# identification as here without the experts) and `mmicrl-50-known-nodecay`.
name: mujoco-ant-identifier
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
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  - {method: mmicrl, label: mmicrl-50-em-nodecay, identifier_data: with_experts, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
# Measured (docs/findings/blocked-ant-identification.md;
# seeds 123 and 321, stopped after 5 of 10 iterations): the
# hard EM identifies 0.52-0.64 in every round, no better than without it.
