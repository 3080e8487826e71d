# How the CFDE's per-step log-densities decide a trajectory's code on Blocked
# Ant (docs/deviations.md item 52). Session 16 found that the two codes'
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
name: mujoco-ant-votes
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
methods:
  - {method: mmicrl, label: mmicrl-50-votes-nodecay, trajectory_score: votes, lr_decay: 1.0}
  - {method: mmicrl, label: mmicrl-50-ident-state-votes-nodecay, identifier_inputs: state_without_contact_forces, trajectory_score: votes, lr_decay: 1.0}
