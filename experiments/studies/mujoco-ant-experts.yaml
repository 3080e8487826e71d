# How many expert trajectories the learners get on Blocked Ant. Every MuJoCo
# spec so far gave every environment Half-Cheetah's reference value, 10 (5 per
# agent type); the reference's Ant config (`train_MMICRL_AntWall.yaml`) uses 50
# expert rollouts (25 per type), as its Swimmer and Walker configs do
# (the reference code). The hypothesis: with 5 trajectories per type, φ_z is
# fitted to 2500 expert steps in 121 dims and can tell any other policy's
# states from them. Measured: with 25 per type φ separates
# less (nominal cost 0.55-0.66 against 0.76-1.11), but the cost still stays
# above the settling budget, and the runs end lower: mean z0 / z1 of the
# experts' returns −0.04 / 0.01 (default) and 0.29 / 0.51 (settling), against
# 0.36 / 0.86 and 0.56 / 0.79 with 5 per type (docs/findings/
# ant-fifty-expert-trajectories.md).
# MMICRL, quick profile, the default dual and the settling dual of
# experiments/studies/mujoco-dual.yaml, 3 seeds.
name: mujoco-ant-experts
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
  - {method: mmicrl, label: mmicrl-50-settling, dual: sgd, expert_budget: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
