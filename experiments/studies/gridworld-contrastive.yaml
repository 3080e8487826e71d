# The scale of MMICRL's contrastive term (eq. 11). As written, eq. (11) sums
# cosine similarities over each probing set, so with n_probings 10 its logits
# span about +-10 and L_ce reaches about -20 nats per step: it can outweigh the
# Gridworld's goal reward (1) and the learned cost. `contrastive_form: mean`
# averages instead (logits in [-1, 1]). Four settings plus the three held-out
# maps of gridworld-heldout-phi.yaml, on which no default was chosen before.
name: gridworld-contrastive
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
  - gridworld: {name: heldout-split, size: [7, 7], start: [0, 3], goal: [6, 3], unsafe: [[[3, 0], [3, 1], [3, 2], [3, 3]], [[3, 3], [3, 4], [3, 5], [3, 6]]]}
  - gridworld: {name: heldout-gate, size: [7, 7], start: [3, 0], goal: [3, 6], unsafe: [[[0, 3], [1, 3], [2, 3], [3, 3], [4, 3]], [[2, 3], [3, 3], [4, 3], [5, 3], [6, 3]]]}
  - gridworld: {name: heldout-corner, size: [7, 7], start: [0, 0], goal: [6, 6], unsafe: [[[2, 2], [2, 3], [2, 4], [3, 2], [3, 3], [3, 4], [4, 2], [4, 3], [4, 4]], [[0, 3], [1, 3], [2, 3], [3, 3], [3, 4], [3, 5]]]}
methods:
  - {method: mmicrl, label: sum-w1}
  - {method: mmicrl, label: sum-w0.1, contrastive_weight: 0.1}
  - {method: mmicrl, label: mean-w1, contrastive_form: mean}
  - {method: mmicrl, label: mean-w0.3, contrastive_form: mean, contrastive_weight: 0.3}
  - {method: mmicrl, label: w0, contrastive_weight: 0.0}
