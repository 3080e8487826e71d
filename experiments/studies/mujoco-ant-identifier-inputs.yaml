# What the identifier sees on Blocked Ant (docs/deviations.md item 51). With
# the true types and without φ's lr decay, MMICRL meets the reproduction bar on Ant
# on all three seeds (mujoco-ant-lr-decay.yaml's `mmicrl-50-known-nodecay`),
# so the identification is the missing piece. With the real contact forces it
# stays near chance (0.52-0.72, `mmicrl-50-nodecay`); with the reference's
# observation (the 84 contact dims at 0, as MuJoCo 2.x left them) it reaches
# 0.88, but then φ and the policies lose the forces too, and the agents stop
# moving (mujoco-ant-contact-nodecay.yaml). An oracle density on the stored
# experts identifies 93% of them with the contact dims and 100% without.
# So here the identifier (CFDE: its training, the split of the
# experts, the probing points) sees the contact dims at 0, as the reference's
# did, while φ and the policies keep the real forces. MMICRL, quick profile,
# the reference's 50 expert trajectories, no φ lr decay. The baselines are
# mujoco-ant-lr-decay.yaml's runs of the same experts. Two more variants:
# the reference's Ant CFDE (a fresh model every round, `density_reinit`), and
# the observation only without the forces (the actions at 0 as well).
# Measured (docs/findings/blocked-ant-identification.md,
# "What the identifier sees on Ant"): no variant meets the bar on every seed (`mmicrl-50-ident-state-nodecay`
# on 2 of 3, `mmicrl-50-ident-nodecay` on 1 of 3), and none holds its
# identification (peaks of 0.84-1.00, falls back to 0.52-0.60). The two codes'
# policies do end up running opposite ways, but the CFDE's split of the
# experts follows their direction about as often as a coin.
name: mujoco-ant-identifier-inputs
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
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  - {method: mmicrl, label: mmicrl-50-ident-nodecay, identifier_inputs: without_contact_forces, lr_decay: 1.0, align_codes: false}
  - {method: mmicrl, label: mmicrl-50-ident-reinit-nodecay, identifier_inputs: without_contact_forces, density_reinit: true, lr_decay: 1.0, align_codes: false}
  - {method: mmicrl, label: mmicrl-50-ident-state-nodecay, identifier_inputs: state_without_contact_forces, lr_decay: 1.0, align_codes: false}
  # Diagnostic: the CFDE sees the root x alone. It identifies
  # 0.92-0.96 in 9 of 10 rounds (seeds 123, 321); seed 321 meets the bar
  # (2.30 / 0.95, 0% / 0%), and seed 123 fails because its codes trade types
  # between rounds (docs/findings/blocked-ant-identification.md).
  - {method: mmicrl, label: mmicrl-50-rootx-nodecay, identifier_inputs: root_x, lr_decay: 1.0, align_codes: false}
