# The CFDE's settings on Blocked Ant (docs/deviations.md item 50). Ours keeps
# one density model at a constant lr for the whole run; the reference's Ant
# config re-initialises it every outer iteration (`init_density`) and decays
# its lr by 0.6 per iteration, as φ's. On Ant the identification is near
# chance (about 0.6) and the codes' majority type flips between iterations.
# The baseline's label is mujoco-ant-experts.yaml's (the same runs). MMICRL,
# quick profile, the reference's 50 expert trajectories.
name: mujoco-ant-density
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-50, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-50-refdensity, density_reinit: true, density_lr_decay: 0.6, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-50-reinit, density_reinit: true, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
