# The paper's continuous experiment at the reference's budgets (profile
# `paper`, the reference code): HC 20 outer iterations × 200k steps per agent
# type, Ant 50 × 200k, Swimmer 100 × 50k, Walker 100 × 200k, φ for the full
# `backward_iters` epochs and the CFDE for 20 passes; the experts train for
# the paper profile's longer budgets too. Everything else is mujoco.yaml's.
# Days on 2 cores (docs/mujoco.md gives the measured and extrapolated times);
# runs resume from their last outer iteration.
name: mujoco-paper
seeds: [123, 321, 456]
profile: paper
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
