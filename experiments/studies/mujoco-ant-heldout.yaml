# Held-out seeds for the two keys that meet the reproduction bar on Blocked Ant
# (experiments/studies/mujoco-ant-align.yaml): they were chosen from runs
# on seeds 123, 321 and 456, the seeds Table 2 reports, so the same setting on
# three seeds nothing was chosen on says whether it holds or was picked for
# those seeds. The same experts (they do not depend on the run's seed) and
# the same resolved config as `mmicrl-50-between-align-nodecay`, seed apart;
# the unchanged MMICRL beside it on the same seeds.
name: mujoco-ant-heldout
seeds: [11, 22, 33]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-50-between-align-nodecay, identifier_inputs: between_trajectories, align_codes: true, lr_decay: 1.0}
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
