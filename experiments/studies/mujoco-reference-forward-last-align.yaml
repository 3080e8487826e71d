# Seed 321 of experiments/studies/mujoco-reference-forward-last.yaml with
# the codes' names kept between rounds (align_codes: true). That run keeps
# both types from iteration 3 to 19, then its identification falls to 0.6 in
# round 19 and both types violate in every episode at iteration 20, while
# the two codes' policies still run forward and backward. Mechanism
# expected (written before the run): label switching, as in
# docs/findings/reference-phi-axis.md's seed 321: the identifier's names for
# the split trade between rounds, so each type is judged on the other type's
# code. With the names aligned to the previous round's, iterations 1-18 are
# the same run, number for number, and both types are kept to the end.
name: mujoco-reference-forward-last-align
seeds: [321]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw-last-align, phi_scale: raw, forward_first: false, align_codes: true}
