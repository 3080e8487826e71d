# Seed 789, held out, for experiments/studies/mujoco-reference-votes.yaml:
# MMICRL with φ on the raw inputs, the forward phase last and the votes on
# the paper authors' Half-Cheetah demonstrations. The mechanism is that
# spec's; expected: both types at 0% violations and at least 2,000 / 3,460.
name: mujoco-reference-votes-heldout
seeds: [789]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw-last-votes, phi_scale: raw, forward_first: false, trajectory_score: votes}
