# What a collision that ends the episode does to the driving experiment's
# forward problem (docs/findings/driving-collision.md), on the default data's
# two recordings (`make driving-data`).
#
# Mechanism expected: the learned cost is positive on every step (−log φ),
# and a collision ends the episode and with it the cost. Once ν has grown
# (ν ≈ 12 against a progress reward of about 0.9 per step), driving into the
# leader is the cheapest course, which is what φ on the gap alone shows
# (docs/findings/driving-phi-axis.md): collisions in most episodes. With
# `collision: absorb` the crashed ego stays at its collision state to the
# horizon, with no progress and the learned cost of that state charged on
# every remaining step; φ also sees those states among its nominal
# negatives. A collision then costs more than following, so the policies
# under φ on the gap alone should stop colliding and keep their gaps near
# the learned boundary, and the collisions among the violations under the
# default inputs should go too. The key is the environment's, so every
# method gets it.
name: driving-collision
seeds: [1, 2, 3]
profile: quick
eval_episodes: 10
environments:
  - driving: {name: driving-absorb, data: ../../data/driving, recordings: ["01"], collision: absorb}
  - driving: {name: driving-02-absorb, data: ../../data/driving, recordings: ["02"], collision: absorb}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-axis, phi_inputs: axis}
  - meicrl
  - b2cl
