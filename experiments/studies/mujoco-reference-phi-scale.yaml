# Whether the scale of φ's inputs decides what it separates by on the paper
# authors' Half-Cheetah demonstrations (data/reference-demos/): φ on the raw
# observation and action, as the reference's φ sees them, against the
# default standardised by the experts' mean and std (docs/deviations.md 35);
# the same seeds and profile as experiments/mujoco-reference-demos.yaml.
#
# Mechanism expected (written before the runs): φ is trained with Adam,
# whose step on each first-layer weight has about the same size whatever the
# scale of its input dim. A step on a weight moves the pre-activations by
# the step times the input, so on raw inputs a weight on the root x (up to
# −375…+244 in these data) moves them by hundreds of times what a weight on
# a joint velocity (±10) or angle (±1) does. φ's fit is then dominated by x
# from the first epochs: it separates the experts from the nominal steps by
# where they are, as φ on x alone did (docs/findings/reference-phi-axis.md),
# while it still sees every dim, so nothing tells it which feature the
# constraint is on. Standardised, the x column spans a few units like every
# other, and the gait dims, many of them, carry most of the separation.
# Expected: MMICRL's type 0 stops violating on seeds 123 and 456 (100% under
# the default) and keeps its experts' direction; type 1 stays clean. B2CL,
# one φ for both types, should still lose one type: a boundary in x cannot
# hold x ≥ −3 and x ≤ 3 at once. If instead the sigmoid saturates on the raw
# x (φ at 0 or 1 on every step), the learned cost is flat where the policy
# is and the forward problem gets no direction: that would show as the
# forward policies' cost at the cap (18.4) and as violations unchanged.
name: mujoco-reference-phi-scale
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw, phi_scale: raw}
  - {method: b2cl, label: b2cl-raw, phi_scale: raw}
