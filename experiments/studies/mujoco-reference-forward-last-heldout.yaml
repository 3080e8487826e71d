# The forward phase last (forward_first: false) with φ raw, on two seeds of
# the paper authors' Half-Cheetah demonstrations that nothing was chosen on:
# the held-out check of experiments/studies/mujoco-reference-forward-last.yaml,
# whose mechanism it tests (docs/findings/reference-forward-order.md). The
# forward-first runs on these seeds are
# experiments/studies/mujoco-reference-phi-scale-heldout.yaml's.
name: mujoco-reference-forward-last-heldout
seeds: [789, 1011]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw-last, phi_scale: raw, forward_first: false}
