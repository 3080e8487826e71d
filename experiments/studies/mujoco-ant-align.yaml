# Two changes to MMICRL's identification on Blocked Ant, each a method key
# (docs/deviations.md items 54-55), measured.
#
# `identifier_inputs: between_trajectories`: the CFDE sees only the dims
# where most of the expert set's variance lies between trajectories, chosen
# once from the experts without their labels. An earlier run found that the Ant
# types' experts differ in where they are (root x and y) and hardly in how
# they move, so a CFDE that compares the codes on every dim is swayed by the
# codes' own gaits; shown the root x alone (a diagnostic, since it names the
# constrained coordinate) it identified them at 0.92-0.96.
#
# `align_codes: true`: from round 2 on, each round's codes are renamed to
# agree most with the previous round's split. With the root x alone, seed
# 123's split stayed right but its codes traded names three times in ten
# rounds, each time handing both policies the other type's experts.
#
# MMICRL, quick profile, the reference's 50 expert trajectories, no φ lr
# decay, summed scores (§4.1); the same experts as mujoco-ant-votes.yaml and
# mujoco-ant-identifier-inputs.yaml, whose `mmicrl-50-nodecay` and
# `mmicrl-50-rootx-nodecay` are the baselines.
name: mujoco-ant-align
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-50-between-align-nodecay, identifier_inputs: between_trajectories, align_codes: true, lr_decay: 1.0}
  # The alignment renaming only where the last split agrees beyond chance
  # (one-sided binomial, 5%; item 56), so a round unrelated to the last
  # keeps the density's names.
  - {method: mmicrl, label: mmicrl-50-between-alignsig-nodecay, identifier_inputs: between_trajectories, align_codes: true, align_alpha: 0.05, lr_decay: 1.0}
  - {method: mmicrl, label: mmicrl-50-rootx-align-nodecay, identifier_inputs: root_x, align_codes: true, lr_decay: 1.0}
  # Each key alone, to separate what the two do together.
  - {method: mmicrl, label: mmicrl-50-align-nodecay, align_codes: true, lr_decay: 1.0, identifier_inputs: all}
  - {method: mmicrl, label: mmicrl-50-between-nodecay, identifier_inputs: between_trajectories, lr_decay: 1.0, align_codes: false}
  # the baselines that identify agents (MMICRL-LD, InfoGAIL-ICRL)
  # and the robustness run under the same setting, before it becomes Ant's
  # default for them (docs/deviations.md item 57).
  - {method: mmicrl-ld, label: mmicrl-ld-50-between-align-nodecay, identifier_inputs: between_trajectories, align_codes: true, lr_decay: 1.0}
  - {method: infogail-icrl, label: infogail-icrl-50-between-align-nodecay, identifier_inputs: between_trajectories, align_codes: true, lr_decay: 1.0}
  - {method: mmicrl, label: mmicrl-mislabel-50-between-align-nodecay, mislabel: 0.2, identifier_inputs: between_trajectories, align_codes: true, lr_decay: 1.0}
  # φ without its lr decay for the two that do not identify, so that every
  # method on Ant trains φ alike (item 57).
  - {method: meicrl, label: meicrl-nodecay, lr_decay: 1.0}
  - {method: b2cl, label: b2cl-nodecay, lr_decay: 1.0}
  # The same five under Ant's defaults before item 57 (every dim, no
  # alignment, φ's lr decay 0.6), the baselines of the five above.
  - {method: mmicrl-ld, label: mmicrl-ld-50, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: infogail-icrl, label: infogail-icrl-50, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-mislabel-50, mislabel: 0.2, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: meicrl, label: meicrl-50, lr_decay: 0.6}
  - {method: b2cl, label: b2cl-50, lr_decay: 0.6}
