# What keeps InfoGAIL-ICRL's type 0 inside its constraint on the authors'
# Half-Cheetah demonstrations, where MMICRL, MMICRL-LD, MEICRL and B2CL let
# type 0 run backward past its boundary on 2 of 3 seeds? Identification is
# exact for every multi-type method there (recovery/ident_accuracy 1.0), so
# the constraints are learned from the same expert split; what differs is the
# policy side. InfoGAIL-ICRL adds α₁·log q(z|s,a) from its classifier to each
# code's reward. Mechanism under test: that bonus pays code 0 for steps the
# classifier tells apart from code 1's (which runs backward), so code 0's
# nominal policy goes forward from the first iteration (its violation rate is
# 0.5 at iteration 0, against 1.0 for the others) and never meets the boundary
# that φ places too far out. With `alpha1: 0` the bonus is gone and only the
# classifier's identification remains: if type 0 then violates as MMICRL's
# does, the bonus keeps it; if not, the classifier's step-level split does.
# Quick profile, as mujoco-reference-demos.yaml; its infogail-icrl runs are
# the baseline.
# Measured (docs/findings/reference-demos-log-posterior.md): without the bonus
# type 0 violates in every episode on seeds 123 and 456, as MMICRL's does, and
# is kept on 321; the bonus keeps it, not the learned constraint.
name: mujoco-reference-log-posterior
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: infogail-icrl, label: infogail-icrl-no-bonus, alpha1: 0.0}
