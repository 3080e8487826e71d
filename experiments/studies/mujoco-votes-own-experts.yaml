# MMICRL with φ on the raw inputs, the forward phase last and the votes
# (docs/findings/reference-trajectory-votes.md, chosen on the paper authors'
# Half-Cheetah data) on this project's own quick Half-Cheetah experts
# (1,658 / 4,051, final x +73 / −226), data the three keys were not chosen
# on. Its experts are those of experiments/studies/mujoco-phi-scale-own-experts.yaml
# (the same expert config, so the same dataset).
#
# Mechanism expected (written before the runs): on these experts φ raw alone
# met the bar on all three seeds (1.36 / 1.41, 3.03 / 1.38, 2.96 / 1.24 of
# the experts' returns). The forward phase last trains each first policy
# under a φ already fitted to the experts, which should not undo that; and
# in those runs the votes' counterfactual split was right in every round
# where the sum's was wrong in 6 of 60. Expected: both types at 0% and above
# half the experts' returns on every seed.
# Not run yet: its experts (3M steps per type) are not in the committed store.
name: mujoco-votes-own-experts
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
methods:
  - {method: mmicrl, label: mmicrl-raw-last-votes, phi_scale: raw, forward_first: false, trajectory_score: votes}
