# Blocked Ant's forward budget (docs/findings/blocked-ant-dual.md): the quick
# profile gives each code 10 iterations × 75k PPO steps (7.5% of the paper's
# 50 × 200k); here, the reference's 200k steps per iteration with the same 10
# iterations (2M per code, the quick experts' own budget). MMICRL, quick profile
# otherwise; plain `mmicrl` is the same run as mujoco.yaml's. `mmicrl-200k-settling`
# adds experiments/studies/mujoco-dual.yaml's settling dual (projected ascent on each
# code's expert budget), whose step is ν_lr times the excess, not a fixed ν_lr.
name: mujoco-ant-budget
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
  - {method: mmicrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-200k, forward_steps: 200000, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-200k-settling, forward_steps: 200000, dual: sgd, expert_budget: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
