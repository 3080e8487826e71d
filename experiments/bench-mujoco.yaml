# Timing of one outer iteration of every method on Blocked Half-Cheetah at the
# quick profile's settings (200k PPO-Lagrangian steps per agent code, 10 nominal
# episodes, φ and identifier training, 10 evaluation episodes per type):
#   mmicrl-bench bench --only runs --spec experiments/bench-mujoco.yaml
# The experts are tiny (their quality does not change the timing), so the
# benchmark needs no store and no half-hour of expert training.
name: bench-mujoco
seeds: [123]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, expert_steps: 20480}
methods:
  - {method: mmicrl, iterations: 1}
  - {method: mmicrl-ld, iterations: 1}
  - {method: infogail-icrl, iterations: 1}
  - {method: meicrl, iterations: 1}
  - {method: b2cl, iterations: 1}
