# Held-out Gridworld maps for the forward solver and the budget rule: five
# maps that no Gridworld default was chosen on, of other sizes than the
# paper's 7x7, two with three agent types. On each, the unconstrained shortest
# path crosses every type's unsafe cells, so every type's constraint binds,
# and the types' feasible routes differ. Seeds other than the paper spec's.
name: gridworld-heldout
seeds: [7, 8, 9]
expert_rollouts: 20
eval_episodes: 10
environments:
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
  - infogail-icrl
  - meicrl
  - b2cl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
  # The decomposition of MMICRL's per-type outcome (diagnostics that read the
  # hidden labels): identification taken out, and single-type MEICRL on each
  # type's demonstrations alone.
  - {method: mmicrl, label: mmicrl-known-types, known_types: true}
  - {method: meicrl, label: meicrl-per-type, per_type: true}
