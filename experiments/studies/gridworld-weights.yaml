# Sensitivity of MMICRL and MMICRL-LD to the weight alpha_1 of their reward
# augmentation (objectives 9 and 10) on the four Gridworld settings. The
# defaults (1.0) are the reference's; eq. (11) sums cosine similarities over
# the probing set, so L_ce per step ranges over about +-2 x n_probings.
name: gridworld-weights
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
methods:
  - {method: mmicrl, label: mmicrl-w0, contrastive_weight: 0.0}
  - {method: mmicrl, label: mmicrl-w0.01, contrastive_weight: 0.01}
  - {method: mmicrl, label: mmicrl-w0.1, contrastive_weight: 0.1}
  - {method: mmicrl, label: mmicrl-w1, contrastive_weight: 1.0}
  - {method: mmicrl-ld, label: ld-a0.01, alpha1: 0.01}
  - {method: mmicrl-ld, label: ld-a0.1, alpha1: 0.1}
  - {method: mmicrl-ld, label: ld-a1, alpha1: 1.0}
  # The same at discount 0.9 (the single-type sanity check's better value for long detours).
  - {method: mmicrl, label: mmicrl-w0-g0.9, contrastive_weight: 0.0, gamma: 0.9}
  - {method: mmicrl, label: mmicrl-w0.01-g0.9, contrastive_weight: 0.01, gamma: 0.9}
# Measured with phi as the MLP [64, 64] (the default before the per-cell phi).
overrides:
  mmicrl: {hidden: [64, 64]}
  mmicrl-ld: {hidden: [64, 64]}
