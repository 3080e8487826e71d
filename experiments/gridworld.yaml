# The paper's Gridworld experiment (section 5.1, Figure 2, Appendix C.1, and the
# Gridworld part of the robustness test of section 5.3 / Figure 5): the six
# methods on the four constraint settings, 3 seeds.
name: gridworld
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 20          # split evenly over agent types (10 + 10; 7 + 7 + 6 in setting 4)
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}  # three agent types
methods:
  - mmicrl
  - mmicrl-ld
  - infogail-icrl
  - meicrl
  - b2cl
  # Robustness test: 20% of the expert trajectories mislabelled in round 1.
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
  # The decomposition of MMICRL's per-type outcome (diagnostics that read the
  # hidden labels): identification taken out, and single-type MEICRL on each
  # type's demonstrations alone.
  - {method: mmicrl, label: mmicrl-known-types, known_types: true}
  - {method: meicrl, label: meicrl-per-type, per_type: true}
