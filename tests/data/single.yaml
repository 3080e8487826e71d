# One agent type: the single-constraint setting MEICRL was made for (and MMICRL with one code).
name: single
seeds: [1, 2, 3]
expert_rollouts: 10
eval_episodes: 4
environments:
  - gridworld:
      name: wall
      size: [5, 5]
      start: [0, 0]
      goal: [4, 0]
      unsafe:
        - [[2, 0], [2, 1], [2, 2]]
methods: [meicrl, mmicrl]
