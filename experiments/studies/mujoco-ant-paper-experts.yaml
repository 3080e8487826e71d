# Blocked Ant with experts trained on the reference's budget. The quick
# profile's Ant experts train 2M steps per type at the reference's lr of 3e-5
# and end 2-4 units from the origin (final root x +3.6 / −2.9, returns 1676 /
# 973), where the reference's, on 50 × 200k = 10M steps, reach x ≈ +42…74 and
# −39…−66 with returns of 15k-20k (the reference code). The two types' states
# then overlap for most of an episode, and MMICRL's identification of them
# stays near chance (about 0.6; on Half-Cheetah, whose experts part by
# hundreds of units, it is 1.0). Here the experts get the paper's 10M steps
# per type, the learners the quick profile, as in experiments/mujoco.yaml.
# Not measured yet: in an earlier run the two experts reached 0.5M steps per type
# after 27 CPU-minutes (25 min of wall beside three other runs, 2 cores), so
# the 10M take about 9 CPU-hours here.
name: mujoco-ant-paper-experts
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  # expert_steps: the reference's 50 × 200k per type.
  - mujoco: {task: blocked-ant, expert_steps: 10000000}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-known, known_types: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
