# The paper's continuous experiment (section 5.2, Table 2, Figures 3-5): the six
# methods on the four Blocked MuJoCo environments, 3 seeds. Experts (70
# demonstrations per agent type) are trained once by PPO-Lagrangian on each
# type's true constraint and shared by every run; `mmicrl-bench experts
# experiments/mujoco.yaml` builds just them. `profile: quick` budgets are sized
# for one seed in under 2 hours on 2 cores (measured: 73 min for
# the 24 runs, at most 91 min with the experts; docs/mujoco.md); on the about
# 5x slower machine one seed costs about 4.5 h of runs and
# 5.5 h from nothing (docs/findings/machine-cost-of-a-quick-seed.md). `paper` is the reference's. Runs resume from their last
# outer iteration when interrupted.
# On Blocked Ant the identifying methods see the between-trajectory dims and
# keep the codes' names between rounds, and every method trains φ at a
# constant lr (docs/deviations.md item 57); the other three take the reference's.
name: mujoco
seeds: [123, 321, 456]
profile: quick
# expert_rollouts: each environment's reference count (HC 10, Ant, Swimmer and
# Walker 50, split evenly over the two types; docs/deviations.md item 48)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
  - mujoco: {task: blocked-ant}
  - mujoco: {task: blocked-swimmer}
  - mujoco: {task: blocked-walker}
methods:
  - mmicrl
  - mmicrl-ld
  - infogail-icrl
  - meicrl
  - b2cl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
