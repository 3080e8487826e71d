# The order of each iteration's phases on the paper authors' Half-Cheetah
# demonstrations (data/reference-demos/): the forward phase last, after φ,
# the identifier and the probing sets are fitted to this iteration's nominal
# steps (forward_first: false, the order of the paper's Algorithm 2), against
# first (the reference's code, the default), both with φ on the raw inputs
# (docs/findings/reference-phi-scale.md, where the forward-first runs are).
#
# Mechanism expected (written before the runs): with the forward phase
# first, iteration 1 trains every code's policy under the untrained φ, a
# cost that knows nothing of the experts. Backward is the more rewarding
# direction in these data (6,919 against 3,995), so a code's first policy may
# learn the backward gait before any φ is fitted; the code for type 0 then
# has to unlearn it, and on seed 456 it never does, while its φ rates its
# steps at 0.06 against its experts' 0.79. With the forward phase last,
# iteration 1 fits φ first, on the untrained policies' steps (near the
# start) against the code's experts and, as negatives, the other type's
# experts, which lie behind the start for type 0. Its first policy is then
# trained under a cost that is already high behind the start, and should not
# acquire the backward gait. Expected: type 0 kept on all three seeds, 456
# included, and type 1 kept; B2CL, one φ for both types, is not helped, as
# its one φ cannot forbid both sides.
name: mujoco-reference-forward-last
seeds: [123, 321, 456]
profile: quick
eval_episodes: 10
environments:
  - mujoco: {task: blocked-half-cheetah, demos: ../../data/reference-demos/blocked-half-cheetah.npz}
methods:
  - {method: mmicrl, label: mmicrl-raw-last, phi_scale: raw, forward_first: false}
  - {method: b2cl, label: b2cl-raw-last, phi_scale: raw, forward_first: false}
