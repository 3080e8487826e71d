# What φ sees (docs/findings/what-phi-separates.md). The
# experts' demonstrations are deterministic (the policy's mean action) while
# the nominal steps φ is trained against are sampled with the forward policy's
# exploration noise (std ≈ 0.8 of an action range of ±1 after 375k Ant steps).
# On (observation, action) φ can separate the two by the action's noise alone,
# a cost the forward policy meets only by shrinking its std. On the state only
# (the reference's `cn_acs_select_name: []`; every true constraint here is on
# the root x) it must separate them by where the agents go:
#   mmicrl                  the default (all dims, Adam on ν, budget 0);
#   mmicrl-state            φ on the observation only;
#   mmicrl-state-settling   φ on the observation only, with mujoco-dual.yaml's
#                           settling dual (dual: sgd, expert_budget: true).
# Measured (Ant and Swimmer, mmicrl-state-settling): the nominal
# cost stays above the experts' budget without the action too, so φ separates
# the states the policy visits; z0 violates more often than with φ(s, a).
name: mujoco-phi-inputs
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
  - {method: mmicrl, label: mmicrl-state, phi_inputs: state, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-state-settling, phi_inputs: state, dual: sgd, expert_budget: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
