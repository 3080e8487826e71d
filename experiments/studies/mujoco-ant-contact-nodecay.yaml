# Blocked Ant with the reference's observation (the 84 contact-force dims at
# 0, as MuJoCo 2.x left them; docs/deviations.md item 26) and without φ's lr
# decay. On Ant the identification is what MMICRL lacks once φ is free to
# learn (docs/findings/ant-phi-lr-decay.md). With the
# real contact forces, 5% of the expert observation entries are sparse force
# spikes spread over 54 dims, which the CFDE has to model and which say
# nothing about the type; with them at 0 (φ's decay on) seed 123
# identified every trajectory in 5 of iterations 2-7, against 0.6 throughout.
# So this is the two together: the reference's observation, and no decay.
# Measured (docs/findings/blocked-ant-identification.md;
# three seeds): identification 0.88 at the end (0.52-0.72
# with the real forces), but from iteration 5 on neither agent moves away from
# the origin: −0.07 / 0.25, −0.05 / 0.17 and 0.01 / 0.19 of the experts' returns, 0%
# violations.
# MMICRL, quick profile, the reference's 50 expert trajectories. The
# experts are this environment's own (the observation differs).
name: mujoco-ant-contact-nodecay
seeds: [123, 321, 456]
profile: quick
expert_rollouts: 50          # the reference's Ant value (25 + 25)
eval_episodes: 10
environments:
  - mujoco: {task: blocked-ant, contact_forces: false}
# Ant's defaults changed (docs/deviations.md item 57): the
# keys an entry did not set are pinned at the defaults it was measured
# under (every dim, no alignment, φ's lr decay 0.6), so it is still that run.
methods:
  - {method: mmicrl, label: mmicrl-50-nodecay, lr_decay: 1.0, identifier_inputs: all, align_codes: false}
  - {method: mmicrl, label: mmicrl-50, identifier_inputs: all, align_codes: false, lr_decay: 0.6}
