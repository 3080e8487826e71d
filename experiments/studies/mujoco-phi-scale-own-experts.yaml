# φ on the raw observation and action (phi_scale: raw) on our own quick
# Half-Cheetah experts (experiments/mujoco.yaml's, whose final x is +73 and
# −226, against the authors' +244 and −375): data that the scale was not
# chosen on (docs/findings/reference-phi-scale.md). Expected from the
# mechanism: the root x spans fewer metres here, so its dominance of φ's
# raw fit is weaker; MMICRL met the bar on these experts with the default
# (docs/findings/reference-phi-loss-sweep.md) and should keep meeting it,
# or the raw scale is not a default to change.
name: mujoco-phi-scale-own-experts
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah}
methods:
  - {method: mmicrl, label: mmicrl-raw, phi_scale: raw}
