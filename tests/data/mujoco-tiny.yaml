# Tiny MuJoCo experts for the integration tests: 50-step episodes, a few
# thousand PPO-Lagrangian steps per agent type (too few to learn to run, and
# too short for either type to reach |x| > 3, so the gate passes honestly).
name: mujoco-tiny
seeds: [1]
environments:
  - mujoco: {task: blocked-half-cheetah, horizon: 50, expert_steps: 2000, expert_rollout: 100, expert_envs: 2}
methods: [meicrl]
