# Why MMICRL's type-0 reward falls over a Blocked Ant run (docs/findings/
# blocked-ant-dual.md): with budget 0 and a learned cost −log φ that is never 0, the
# Adam dual raises ν by about ν_lr per rollout for the whole run, and the
# policy loss weighs the reward by 1/(1 + ν). Three duals, quick profile:
#   mmicrl          the default (budget 0), the same run as mujoco.yaml's;
#   mmicrl-ebudget  each code's budget = the mean per-step −log φ_z of its
#                   identified experts, recomputed after every φ update;
#   mmicrl-fixed-nu ν held at ν₀ = 1 (ν_lr 0): a diagnostic, not a method.
name: mujoco-ant-dual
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
  - {method: mmicrl, label: mmicrl-ebudget, expert_budget: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-fixed-nu, nu_lr: 0, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
