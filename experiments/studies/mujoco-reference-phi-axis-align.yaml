# Seed 321 of experiments/studies/mujoco-reference-phi-axis.yaml with the
# codes' names kept between rounds (`align_codes: true`, docs/deviations.md
# item 54; off on Half-Cheetah by default), on the authors' Half-Cheetah data
# (docs/findings/reference-phi-axis.md).
#
# Mechanism expected (written before the run): with φ on the root x alone,
# seed 321 keeps an exact split in every round, but from round 7 on the
# identifier's names for its two parts are traded, so each code's policy is
# handed the other type's experts and both types violate in every episode to
# the end. With the names aligned to the previous round's split, the trade
# is undone in the round it happens, each policy keeps its own type's
# experts, and both types should be kept, type 0 at about 0% violations as on
# seeds 123 and 456. Until round 7 the run is the same as without the key.
name: mujoco-reference-phi-axis-align
seeds: [321]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-axis-align, phi_inputs: axis, align_codes: true}
