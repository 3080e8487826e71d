# Blocked Point (src/envs/mujoco/point.rs; not in the paper): the Blocked
# structure in one dimension, whose reward pays only for moving right, so
# type 1's constraint (x ≤ 0.5) always binds. One run takes under a minute, so
# this is where the forward problem that fails on Ant can be studied cheaply.
# Measured (docs/findings/
# blocked-point.md): MMICRL identifies both types exactly and learns type 0, but under
# φ's 0.6-per-iteration lr decay type 1 runs past 0.5 again from iteration 5
# on (to x ≈ 1.5-1.8 on seeds 1-5). Without the decay φ's type-1 boundary ends
# within 0.07 of 0.5 on all five seeds and type 1 within 0.06 of it (feasible
# on 3 of 5; the rest overshoot by a few centimetres).
name: point-lab
seeds: [1]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-point}
methods:
  - mmicrl
  - meicrl
  - {method: mmicrl, label: nocon, contrastive_weight: 0}
  - {method: mmicrl, label: settling, dual: sgd, expert_budget: true}
  - {method: mmicrl, label: noscale, forward_cost_scaling: false}
  - {method: mmicrl, label: me, constraint_loss: me}
  - {method: mmicrl, label: nodecay, lr_decay: 1.0}
  - {method: mmicrl, label: nodecay-settling, lr_decay: 1.0, dual: sgd, expert_budget: true}
  - {method: mmicrl, label: replay, nominal_replay: 10}
  - {method: mmicrl, label: replay-nodecay, nominal_replay: 10, lr_decay: 1.0}
