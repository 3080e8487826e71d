# `collision: absorb` against the default `end` on a recording that nothing
# was chosen on (docs/findings/driving-collision.md): recording 03 of the
# licence-free data, written by
#   mmicrl-bench driving-data data/driving --seed 2 --recording 03
# (`make driving-data` writes 01 and 02 only, the experiment's own).
#
# Mechanism expected (written before the run): under `end` a collision ends
# the episode and with it every later step's cost, so a per-step learned cost
# that is positive everywhere (−log φ, budget 0) makes crashing into the
# leader the cheapest course once ν has grown; under `absorb` the crashed
# ego is charged that cost (and every type's true cost 1) to the horizon, so
# a collision costs more than following. Expected on 03 as on 01 and 02: no
# collisions under `absorb` for any method; the violations that were
# collisions go, so the 40 m type's violation rate falls for the methods
# whose policies collided under `end`; identification is unchanged (the
# experts' data are the same; only the nominal rollouts differ). The key is
# the environment's, so all six methods get it alike.
name: driving-collision-heldout
seeds: [1, 2, 3]
profile: quick
eval_episodes: 10
environments:
  - driving: {name: driving-03, data: ../../data/driving, recordings: ["03"], collision: end}
  - driving: {name: driving-03-absorb, data: ../../data/driving, recordings: ["03"], collision: absorb}
methods:
  - mmicrl
  - mmicrl-ld
  - infogail-icrl
  - meicrl
  - b2cl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
