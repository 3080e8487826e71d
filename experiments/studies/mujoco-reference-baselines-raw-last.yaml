# InfoGAIL-ICRL and MEICRL on the paper authors' Half-Cheetah demonstrations
# (data/reference-demos/) with φ on the raw inputs and the forward phase
# last, the settings MMICRL and B2CL were measured under in
# experiments/studies/mujoco-reference-forward-last.yaml
# (docs/findings/reference-forward-order.md): both keys apply to every
# method, so the comparison of Table 2's row needs these two as well.
#
# Mechanism expected (written before the runs): InfoGAIL-ICRL keeps type 0
# on these data through its log-posterior reward, which pays each code for
# steps its classifier tells apart from the other code's, so its two codes'
# policies part by direction whatever φ says
# (docs/findings/reference-demos-log-posterior.md); on the raw scale its φ
# should also sit nearer the experts, as MMICRL's did, so it is expected to
# stay at 0% on both types. MEICRL has one φ and one policy for the whole
# mixture: one policy cannot keep both types' constraints and earn either
# type's reward, so it is expected to lose one type on every seed, or to
# keep both by staying near the start with a low feasible reward.
name: mujoco-reference-baselines-raw-last
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: infogail-icrl, label: infogail-icrl-raw-last, phi_scale: raw, forward_first: false}
  - {method: meicrl, label: meicrl-raw-last, phi_scale: raw, forward_first: false}
