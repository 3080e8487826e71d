# Which features φ separates the steps by on the driving experiment
# (docs/findings/driving-phi-axis.md), on the default data's two recordings
# (`make driving-data`).
#
# Mechanism expected: φ sees (gap, v, v_leader, v_leader − v, previous a, a).
# The policies' steps differ from the experts' in their speeds and
# accelerations everywhere (a stochastic policy's acceleration is noisy, an
# IDM follower's smooth), so φ can separate the two by those features without
# the gap; along the gap, at the experts' other features, it is then flat or
# crosses 0.5 anywhere, which is what the stored φ curves show on two seeds of
# three. With the gap alone (`phi_inputs: axis`, a diagnostic that tells φ
# which feature is constrained), the only way to separate the policy's steps
# from the experts' is where their gaps lie: below the experts' when the
# policy closes in past d_z. Each code's φ should then cross 0.5 within a few
# metres of its type's d_z on the seeds whose policies violate in training;
# type 0's φ, with type 1's demonstrations (40 m and more) as negatives, may
# also fall at large gaps. The same key goes to every method.
# Measured with a collision that ends the episode, the default then
# (`collision: end`; docs/deviations.md item 59).
name: driving-phi-axis
seeds: [1, 2, 3]
profile: quick
eval_episodes: 10
environments:
  - driving: {data: ../../data/driving, recordings: ["01"], collision: end}
  - driving: {name: driving-02, data: ../../data/driving, recordings: ["02"], collision: end}
methods:
  - {method: mmicrl, label: mmicrl-axis, phi_inputs: axis}
  - {method: meicrl, label: meicrl-axis, phi_inputs: axis}
  - {method: b2cl, label: b2cl-axis, phi_inputs: axis}
