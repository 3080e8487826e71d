# A tiny deterministic spec for the integration tests: seconds in a debug build.
name: tiny
seeds: [1, 2]
profile: quick
expert_rollouts: 10
eval_episodes: 4
environments:
  - gridworld: {setting: 1}
  - gridworld:
      name: corridor
      size: [4, 5]
      start: [0, 0]
      goal: [3, 4]
      unsafe:
        - [[1, 1], [2, 1]]
        - [[1, 3], [2, 3]]
methods: [b2cl, meicrl]
overrides:
  b2cl: {iterations: 3, epochs: 10, sample_rollouts: 6}
  meicrl: {iterations: 3, epochs: 10, sample_rollouts: 6}
