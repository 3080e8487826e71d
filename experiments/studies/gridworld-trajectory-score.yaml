# A trajectory's score per code on the Gridworld: the summed log-density of
# its steps (paper §4.1, the default) against its steps' votes
# (`trajectory_score: votes`, docs/deviations.md item 52), for MMICRL and
# MMICRL-LD, on the paper's four settings and the five held-out maps of
# experiments/gridworld-heldout.yaml (docs/findings/gridworld-identification.md).
#
# Mechanism expected (written before the runs): on settings 2 and 4 each
# code's nominal policy takes one of its type's two mirror-image routes, and
# an expert on the other route is scored by how each code's density
# generalises to cells its nominal data never visited. A sum is dominated by
# the steps furthest into every density's tail; votes count every step
# once, so those steps can no longer outweigh the cells shared with a code's
# own routes. But every step of an unseen route is unseen alike, and the
# code whose nominal routes lie nearest wins most of them as it wins the
# sum, so the split should still follow the side, not the type:
# identification on settings 2 and 4 about as before (0.6-0.75), settings
# 1 and 3 and the held-out maps unchanged.
name: gridworld-trajectory-score
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
  # Wall across the middle column: type 0 must pass above it, type 1 below.
  - gridworld: {name: heldout-updown, size: [7, 9], start: [3, 0], goal: [3, 8],
      unsafe: [[[2, 4], [3, 4], [4, 4], [5, 4], [6, 4]], [[0, 4], [1, 4], [2, 4], [3, 4], [4, 4]]]}
  # Two gates along a corridor: type 0's first wall is open at the bottom,
  # type 1's second wall at the top.
  - gridworld: {name: heldout-gates, size: [5, 10], start: [2, 0], goal: [2, 9],
      unsafe: [[[0, 3], [1, 3], [2, 3], [3, 3]], [[1, 6], [2, 6], [3, 6], [4, 6]]]}
  # A small map: the diagonal is blocked for both, type 0 passes at the
  # bottom, type 1 at the top.
  - gridworld: {name: heldout-small, size: [5, 5], start: [0, 0], goal: [4, 4],
      unsafe: [[[0, 2], [1, 2], [2, 2], [3, 2]], [[1, 2], [2, 2], [3, 2], [4, 2]]]}
  # Three types across one row: left lane, right lane, and the centre gap
  # behind a second barrier.
  - gridworld: {name: heldout-lanes, size: [9, 9], start: [0, 4], goal: [8, 4],
      unsafe: [[[4, 2], [4, 3], [4, 4], [4, 5], [4, 6], [4, 7], [4, 8]],
               [[4, 0], [4, 1], [4, 2], [4, 3], [4, 4], [4, 5], [4, 6]],
               [[4, 0], [4, 1], [4, 2], [4, 3], [4, 5], [4, 6], [4, 7], [4, 8], [2, 3], [2, 4], [2, 5]]]}
  # Three types on a wide map: one wall, open at row 5 for type 0, row 2 for
  # type 1 and row 4 for type 2.
  - gridworld: {name: heldout-wide, size: [6, 11], start: [0, 0], goal: [0, 10],
      unsafe: [[[0, 5], [1, 5], [2, 5], [3, 5], [4, 5]],
               [[0, 5], [1, 5], [3, 5], [4, 5], [5, 5]],
               [[0, 5], [1, 5], [2, 5], [3, 5], [5, 5]]]}
methods:
  - mmicrl
  - mmicrl-ld
  - {method: mmicrl, label: mmicrl-votes, trajectory_score: votes}
  - {method: mmicrl-ld, label: mmicrl-ld-votes, trajectory_score: votes}
