# The contrastive term's scale on Blocked Ant (docs/findings/
# blocked-ant-dual.md). Eq. (11) as written sums the cosine similarities over each
# type's probing set. On Ant a code's set holds 25 points (one per sampled
# trajectory: 50 rollouts, cap 50; HC: 5) and α₁ = 1 (HC 0.5), so the term
# spans up to about 50 nats per step (HC: 5) against an environment reward of
# 2-4. Three forms, MMICRL, quick profile:
#   mmicrl        the default (summed, eq. (11)), the same run as mujoco.yaml's;
#   mmicrl-mean   similarities averaged over the probing set (up to about 2 nats);
#   mmicrl-w0     no contrastive term (α₁ = 0).
name: mujoco-ant-contrastive
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 10
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-mean, contrastive_form: mean, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
  - {method: mmicrl, label: mmicrl-w0, contrastive_weight: 0, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
