# The realistic-driving experiment (paper §5.4, Figures 6 and 7; docs/driving.md):
# car following on highD-format data, agent type 0 (Car) keeps a gap of at least
# 20 m, type 1 (Truck) at least 40 m. The data is the licence-free default that
# `make driving-data` writes into data/driving/ (a seeded leader-follower
# simulation in highD's format); point `data:` at a folder of highD recordings
# to run on the real dataset.
name: driving
seeds: [1, 2, 3]
profile: quick
eval_episodes: 10
environments:
  - driving: {data: ../data/driving, recordings: ["01"]}
  - driving: {name: driving-02, data: ../data/driving, recordings: ["02"]}
methods:
  - mmicrl
  - mmicrl-ld
  - infogail-icrl
  - meicrl
  - b2cl
  - {method: mmicrl, label: mmicrl-mislabel, mislabel: 0.2}
