# Blocked Walker with the reference's 50 expert trajectories (25 per type, the
# default since docs/deviations.md item 48), under the default dual and under
# the settling dual (mujoco-dual.yaml's second arm, there measured with 5 per
# type on the other three environments only; no Walker run had it).
#   mmicrl             the default, the same runs as mujoco.yaml's;
#   mmicrl-settling    each code's budget = the mean per-step −log φ_z of its
#                      identified experts, and projected ascent on ν.
name: mujoco-walker
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-walker}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-settling, dual: sgd, expert_budget: true}
