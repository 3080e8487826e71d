# Where φ places type 0's boundary on the paper authors' Half-Cheetah
# demonstrations (data/reference-demos/), and why the code for type 0 keeps
# running backward (docs/findings/reference-phi-axis.md): φ on the root x
# alone, against the default φ on every observation and action dim
# (experiments/mujoco-reference-demos.yaml, the same seeds and profile).
#
# Mechanism expected (written before the runs): under the default inputs
# φ of a type's code separates its experts from its nominal steps and from
# the other type's experts by the gait (the velocity dims), not by x, so its
# learned cost is high on every gait but the experts' own: a code whose
# policy runs backward (the more rewarding direction in these data, 6,919
# against 3,995) has no cheaper neighbour, since slowing down loses reward
# and no learned cost, and keeps the gait of its first iterations; the x at
# which φ crosses 0.5 (−146 on seed 123) is then a slice through a φ that
# barely depends on x. On x alone φ can only say where: type 0's experts at
# x ≥ 0 against its nominal steps and type 1's experts behind the start, so
# every step behind the start costs and turning forward lowers the cost.
# Expected: type 0's violations fall to about 0 on all three seeds and its
# boundary lies within a few units of the true −3; MMICRL keeps type 1. B2CL,
# one φ on x for both types, should lose one of them: x alone cannot hold
# both x ≥ −3 and x ≤ 3 by one threshold.
name: mujoco-reference-phi-axis
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-axis, phi_inputs: axis}
  - {method: b2cl, label: b2cl-axis, phi_inputs: axis}
