# φ's learning-rate decay on Blocked Ant. The reference anneals φ's lr by 0.6
# per outer iteration (`anneal_clr_by_factor`, our MuJoCo default), which
# leaves it 13% of its lr at iteration 5 and 1% at iteration 10 while the
# forward agents keep adapting. On the Blocked Point (experiments/studies/point-lab.yaml)
# only the runs without the decay ended feasible for type 1, the type whose
# constraint binds. The baseline's label is mujoco-ant-experts.yaml's (the
# same runs). MMICRL, quick profile, the reference's 50 expert trajectories.
# Measured (docs/findings/
# ant-phi-lr-decay.md): without the decay the final returns rise to a mean of 0.71 / 1.05
# of the experts' (default −0.04 / 0.01), but on every seed one type violates
# (30-50% of its episodes): both codes run the same way, since the
# identification stays near chance.
name: mujoco-ant-lr-decay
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
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  # Both diagnostics at once: the true types (mujoco-known-types.yaml) and no
  # decay. Without the decay alone both codes run one way (identification
  # ~0.6); with the true types as well, seed 123 ends at 2.71 / 1.28 of the
  # experts' returns at 0% / 0%; seeds 321 and 456 too, at 2.26 / 1.40
  # and 2.12 / 0.82, 0% / 0%.
  - {method: mmicrl, label: mmicrl-50-known-nodecay, known_types: true, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
