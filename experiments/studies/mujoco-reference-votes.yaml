# A trajectory's score per code by its steps' votes (trajectory_score: votes,
# docs/deviations.md item 52) on the paper authors' Half-Cheetah
# demonstrations (data/reference-demos/), with φ on the raw inputs and the
# forward phase last (docs/findings/reference-forward-order.md).
#
# Mechanism expected (written before the runs): with φ raw and the forward
# phase last, seed 321 is clean on both types from iteration 3 to 19, then
# loses both at iteration 20 because the identifier's last two splits
# (accuracy 0.6, then 0.8) put type 0's experts under the code that runs
# backward, while the two codes' policies still run their two ways (+251 and
# −327). Each run records what the other rule would identify from the same
# density in the same round: summed log-densities give 0.6 and 0.8 there,
# votes give 1.0 and 1.0. A sum over 1,000 steps can be decided by a few
# steps deep in one code's tail, where a flow fitted to one policy's narrow
# steps extrapolates arbitrarily; a vote bounds each step's say at one. Over
# the 520 identification rounds of the 26 Half-Cheetah runs on these data,
# the summed split is wrong in 65 and the votes' in 27. Expected: seed 321
# keeps its types to the end. Round 1, where the two codes' policies are
# still untrained and alike, is the exception: there the votes give 0.6 where
# the sum gave 1.0 on seed 321, so its run departs from round 1, and the
# first forward phase then trains on a partly mixed split; the rounds after
# it should recover the split, as the sum's did on the seeds whose first
# splits were wrong. Seeds 456 and 789 had the same split from both rules in
# every round, so their runs are expected to be the same as with the sum,
# number for number; 789 and 1011 are held out.
name: mujoco-reference-votes
seeds: [321, 123, 1011, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw-last-votes, phi_scale: raw, forward_first: false, trajectory_score: votes}
