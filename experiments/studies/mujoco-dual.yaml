# One rule for the forward agents' dual on all four Blocked environments
# (docs/findings/settling-dual.md). Under the default
# (the reference's: Adam on ν, budget 0) the excess −log φ − 0 is never ≤ 0,
# so the constraint cannot be met and ν rises by about ν_lr per rollout for
# the whole run. The alternative gives the constraint a budget the experts
# meet and a dual that could fall again (measured: it does not,
# because φ's BCE keeps the nominal cost above the experts'):
#   mmicrl             the default; the same runs as mujoco.yaml's on Half-Cheetah
#                      only (10 demonstrations is the reference's count there;
#                      mujoco.yaml gives the others 50 since docs/deviations.md
#                      item 48, and mujoco-walker.yaml and
#                      mujoco-ant-experts.yaml measure both arms with 50);
#   mmicrl-settling    each code's budget = the mean per-step −log φ_z of its
#                      identified experts (recomputed after every φ update),
#                      and projected ascent ν ← max(0, ν + ν_lr·(cost − budget)),
#                      whose step shrinks as the cost nears the budget.
name: mujoco-dual
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-ant}
  - mujoco: {task: blocked-swimmer}
  - mujoco: {task: blocked-walker}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-settling, dual: sgd, expert_budget: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
