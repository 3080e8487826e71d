# What the other types' demonstrations do as φ's negatives on the driving
# experiment (docs/findings/driving-expert-negatives.md), on the default data
# (recording 01, `make driving-data`) and on a second recording that nothing
# was chosen on (`mmicrl-bench driving-data data/driving --seed 1 --recording 02`).
#
# Mechanism expected: with `expert_negatives: 0.5` (Blocked Point's default,
# which driving takes) φ of code z is trained against the other codes'
# demonstrations as well as its own nominal steps, so it separates the Cars'
# gaps (20-30 m) from the Trucks' (40 m and more): type 1's φ then falls below
# 0.5 under about 40 m, where its constraint is, but type 0's φ calls the
# Trucks' large gaps infeasible and has no reason to fall at 20 m. With 0, each
# φ sees only its own code's nominal steps as negatives, which lie where the
# policy closes in below its experts' gaps, so both boundaries should move to
# their d_z. It changes only methods with several codes (the single-constraint
# baselines have no other codes' demonstrations).
# Measured with a collision that ends the episode, the default then
# (`collision: end`; docs/deviations.md item 59).
name: driving-expert-negatives
seeds: [1, 2, 3]
profile: quick
eval_episodes: 10
environments:
  - driving: {data: ../../data/driving, recordings: ["01"], collision: end}
  - driving: {name: driving-02, data: ../../data/driving, recordings: ["02"], collision: end}
methods:
  - mmicrl
  - {method: mmicrl, label: mmicrl-no-expert-negatives, expert_negatives: 0.0}
  - meicrl
  - b2cl
