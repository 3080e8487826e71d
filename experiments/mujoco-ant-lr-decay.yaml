# φ's learning-rate decay on Blocked Ant. The reference anneals φ's lr by 0.6
# per outer iteration (`anneal_clr_by_factor`, our MuJoCo default), which
# leaves it 13% of its lr at iteration 5 and 1% at iteration 10 while the
# forward agents keep adapting. On the Blocked Point (experiments/point-lab.yaml)
# only the runs without the decay ended feasible for type 1, the type whose
# constraint binds. The baseline's label is mujoco-ant-experts.yaml's (the
# same runs). MMICRL, quick profile, the reference's 50 expert trajectories.
# Measured in session 13, seed 123 only (docs/deviations.md, "Ant without
# φ's lr decay"): final 0.59 / 1.21 of the experts' returns at 30% / 0%
# violations (default: −0.02 / −0.38 at 0% / 0%); φ then separates the
# policies' steps almost completely and the learned cost rises to 5-6 per step.
name: mujoco-ant-lr-decay
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
methods:
  - {method: mmicrl, label: mmicrl-50}
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0}
  # Both diagnostics at once: the true types (mujoco-known-types.yaml) and no
  # decay. Without the decay z1 is learned but z0, whose code holds many of
  # type 1's experts (identification ~0.6), runs backwards across −3.
  - {method: mmicrl, label: mmicrl-50-known-nodecay, known_types: true, lr_decay: 1.0}
