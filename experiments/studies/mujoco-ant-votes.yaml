# How the CFDE's per-step log-densities decide a trajectory's code on Blocked
# Ant (docs/deviations.md item 52). An earlier run found that the two codes'
# policies end up running opposite ways in 8 of 9 runs, yet the CFDE's split
# of the experts, by each trajectory's summed log-density (§4.1), gives each
# type the code that runs its way in only 4 of those 8. A sum over 500 steps
# can be decided by a few steps far in one density's tail; with
# `trajectory_score: votes` each step votes for the code under which its
# log-density is highest, and the balanced assignment then works on the vote
# counts. Every run also records what both rules would identify from the same
# density each round (`ident/accuracy_if/sum`, `.../votes`), whichever
# it uses. MMICRL, quick profile, the reference's 50 expert trajectories, no
# φ lr decay; the baselines with summed scores are
# mujoco-ant-identifier-inputs.yaml's `mmicrl-50-nodecay` and
# `mmicrl-50-ident-state-nodecay` (the same experts).
# Measured (docs/findings/
# blocked-ant-identification.md): `mmicrl-50-votes-nodecay` meets the reproduction bar at the final
# iteration on all three seeds (0.92 / 1.11, 0.51 / 0.96, 1.02 / 0.81 of the
# experts' returns, 0% violations), but over the last five iterations only on
# seed 123, and its identification is no better than the sum's on the same
# densities (0.64 against 0.62 over 45 rounds). The default stays `sum`.
# `mmicrl-50-ident-state-votes-nodecay` was stopped after iteration 5 of 10
# for time; its checkpoints are kept.
name: mujoco-ant-votes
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
  - {method: mmicrl, label: mmicrl-50-votes-nodecay, trajectory_score: votes, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  - {method: mmicrl, label: mmicrl-50-ident-state-votes-nodecay, identifier_inputs: state_without_contact_forces, trajectory_score: votes, lr_decay: 1.0, align_codes: false}
