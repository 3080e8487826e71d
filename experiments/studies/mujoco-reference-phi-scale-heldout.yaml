# φ on the raw observation and action (phi_scale: raw) on the paper authors'
# Half-Cheetah demonstrations, at two seeds that nothing was chosen on: the
# held-out check of experiments/studies/mujoco-reference-phi-scale.yaml,
# whose mechanism it tests (docs/findings/reference-phi-scale.md). Same
# profile and data; MMICRL only, as that is the claim under test, with φ raw
# and with the default.
name: mujoco-reference-phi-scale-heldout
seeds: [789, 1011]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw, phi_scale: raw}
  # The default (standardised) on the same seeds, to compare with.
  - mmicrl
