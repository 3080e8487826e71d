# The multi-modal augmentation's scale under the exact solver with the
# experts' learned cost as budget: MMICRL's contrastive term at the
# reference's weight 1 in eq. (11)'s sum form, its mean form, its centred
# information form, scaled by the return's std, at 0.1 and 1e-3, and off;
# each also with the true types (known_types), which takes identification
# out. Findings: docs/findings/gridworld-solver.md.
name: gridworld-augment-weight
seeds: [123, 321, 456]
expert_rollouts: 20
eval_episodes: 10
environments:
  - gridworld: {setting: 1}
  - gridworld: {setting: 2}
  - gridworld: {setting: 3}
  - gridworld: {setting: 4}
overrides:
  mmicrl: {solver: exact, expert_budget: true}
methods:
  - {method: mmicrl, label: w1, contrastive_weight: 1.0}
  - {method: mmicrl, label: w1-known, contrastive_weight: 1.0, known_types: true}
  - {method: mmicrl, label: w1-mean, contrastive_weight: 1.0, contrastive_form: mean}
  - {method: mmicrl, label: w1-info, contrastive_weight: 1.0, contrastive_form: information}
  - {method: mmicrl, label: w1-info-known, contrastive_weight: 1.0, contrastive_form: information, known_types: true}
  - {method: mmicrl, label: w1-return-std, contrastive_weight: 1.0, contrastive_scale: return_std}
  - {method: mmicrl, label: w1-return-std-known, contrastive_weight: 1.0, contrastive_scale: return_std, known_types: true}
  - {method: mmicrl, label: w01-info, contrastive_weight: 0.1, contrastive_form: information}
  - {method: mmicrl, label: w0001, contrastive_weight: 0.001}
  - {method: mmicrl, label: w0001-known, contrastive_weight: 0.001, known_types: true}
  - {method: mmicrl, label: w0, contrastive_weight: 0.0}
  - {method: mmicrl, label: w0-known, contrastive_weight: 0.0, known_types: true}
