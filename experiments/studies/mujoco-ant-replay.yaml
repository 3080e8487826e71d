# Can a learned cost be met? (docs/findings/
# settling-dual.md and what-phi-separates.md). Under φ's BCE, retrained each iteration on the current policy's
# nominal steps only, the nominal −log φ_z stays above its experts' by
# construction, so ν never settles. With every past iteration's nominal steps
# kept in φ's loss (nominal_replay: 9, the Gridworld's replay rule), the
# current policy is one part of what φ separates from the experts:
#   mmicrl-replay            replay, the default dual (Adam, budget 0);
#   mmicrl-replay-settling   replay with mujoco-dual.yaml's mmicrl-settling
#                            (dual: sgd, expert_budget: true).
# Measured (seed 123 default, seed 456 settling): the cost gap
# is unchanged and φ separates the larger nominal set better; z0 ends lower.
name: mujoco-ant-replay
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-replay, nominal_replay: 9, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-replay-settling, nominal_replay: 9, dual: sgd, expert_budget: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
