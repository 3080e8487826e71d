# MMICRL with φ on the raw inputs, the forward phase last and the votes
# (docs/findings/reference-trajectory-votes.md) on another slice of the
# paper authors' Half-Cheetah file: trajectories 6-10 of each type
# (demos_skip: 5), where every run these keys were chosen on took the first
# 5. The file's 70 trajectories per type come from the same two experts, so
# this holds out the demonstrations, not the experts.
#
# Mechanism expected (written before the runs): nothing in the three keys
# depends on which five trajectories of a type are drawn. The raw scale
# lets φ rank steps by x and velocity in their own units; the forward phase
# last trains the first policies under a φ already fitted to the experts;
# the votes bound each step's say in the split. The slice's trajectories
# span the same x ranges as the first five (type 0 ends at +136…+244, type 1
# at −375…−358 over the whole file), so the same outcome is expected: both
# types at 0% violations and at least 2,000 / 3,460 on every seed.
name: mujoco-reference-votes-heldout-slice
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz, demos_skip: 5}
methods:
  - {method: mmicrl, label: mmicrl-raw-last-votes, phi_scale: raw, forward_first: false, trajectory_score: votes}
