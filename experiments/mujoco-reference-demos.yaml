# Table 2's Blocked Half-Cheetah row on the paper authors' own demonstrations
# (data/reference-demos/: 140 trajectories of 1000 steps, 70 per agent type,
# BSD-3), profile `quick`. The runs take the first expert_rollouts/2
# trajectories of each type in file order (Half-Cheetah's reference count,
# 10, split evenly); the labels are for evaluation only. Compare with
# mujoco.yaml, whose experts are this project's own, much weaker PPO-Lagrangian
# experts (data/reference-demos/README.md gives both sets' returns).
name: mujoco-reference-demos
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - mmicrl
  - mmicrl-ld
  - infogail-icrl
  - meicrl
  - b2cl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
