# Blocked Ant with the reference's observation (docs/deviations.md item 26 and
# docs/findings/blocked-ant-dual.md): the 84 contact-force dims held at 0, as in the
# reference's data (MuJoCo 2.x never filled `cfrc_ext`; the reference's
# environments depend on it), which also zeroes the contact
# cost. New experts are trained for it. Compare with mujoco.yaml's Ant
# (real contact forces, the default).
name: mujoco-ant-contact
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant, contact_forces: false}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: infogail-icrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: meicrl, lr_decay: 0.6}
  - {method: b2cl, lr_decay: 0.6}
