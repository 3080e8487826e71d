"""Writes the tiny D4RL-layout .npz fixtures used by `src/experts/npz.rs`'s tests.

    python3 -m venv /tmp/npzvenv && /tmp/npzvenv/bin/pip install numpy
    /tmp/npzvenv/bin/python tests/data/make_npz_fixtures.py

The content is deterministic (no randomness); the Rust tests hold the expected
numbers. Nine steps, obs_dim 3, act_dim 2, three trajectories:
  rows 0-3  agent type 0, ends with a terminal
  rows 4-6  agent type 1, ends with a timeout
  rows 7-8  agent type 0, trailing steps with no flag (end of data)
"""

import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
N = 9

observations = (np.arange(N * 3, dtype=np.float64).reshape(N, 3) * 0.5 - 1.0)
actions = (np.arange(N * 2, dtype=np.float32).reshape(N, 2) * 0.25 - 2.0)
rewards = (np.arange(N, dtype=np.float32) * 1.5 - 3.0)
terminals = np.zeros(N, dtype=bool)
terminals[3] = True
timeouts = np.zeros(N, dtype=bool)
timeouts[6] = True
agent_type = np.array([0, 0, 0, 0, 1, 1, 1, 0, 0], dtype=np.int64)
next_observations = np.roll(observations, -1, axis=0).astype(np.float32)


def path(name):
    return os.path.join(HERE, name)


# np.savez: stored entries (numpy writes zip64 extras into the local headers).
np.savez(
    path("d4rl_small.npz"),
    observations=observations.astype(np.float32),
    actions=actions,
    rewards=rewards,
    terminals=terminals,
    timeouts=timeouts,
    agent_type=agent_type,
    next_observations=next_observations,
)

# np.savez_compressed: deflate, f64 observations, int32 agent types, a source string.
np.savez_compressed(
    path("d4rl_small_compressed.npz"),
    observations=observations,
    actions=actions,
    rewards=rewards,
    terminals=terminals,
    timeouts=timeouts,
    agent_type=agent_type.astype(np.int32),
    source=np.array("fixture d4rl_small"),
)

# Broken: one row fewer of actions than of observations.
np.savez(
    path("d4rl_mismatch.npz"),
    observations=observations.astype(np.float32),
    actions=actions[:-1],
    terminals=terminals,
)

# Broken: Fortran-ordered observations.
np.savez(
    path("d4rl_fortran.npz"),
    observations=np.asfortranarray(observations.astype(np.float32)),
    actions=actions,
    terminals=terminals,
)

# Broken: big-endian observations.
np.savez(
    path("d4rl_bigendian.npz"),
    observations=observations.astype(">f4"),
    actions=actions,
    terminals=terminals,
)
