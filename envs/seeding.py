"""Seed ranges and seed derivation shared by evaluation and training (docs/design.md, "Seeds").

Three disjoint ranges of episode seeds:

* ``DEV_SEEDS`` (0 .. 9,999): free for development, examples and tests;
* ``TRAIN_SEEDS`` (10,000 .. 999,999): what training draws its env seeds from;
* ``TEST_SEEDS`` (1,000,000 .. 1,999,999): held out, used only by the leaderboard.

A policy is never seeded with the env's seed. `policy_seed` spawns each party's seed from the
episode seed through a `numpy.random.SeedSequence` with a key of its own (`POLICY_SPAWN_KEY` and
the party's index), so the policy's
random stream (GMP sampling, channel loss, ...) is statistically independent of the env's stream
(obstacle layout, random target, fault times) and cannot replay it.
"""

from __future__ import annotations

import numpy as np

DEV_SEEDS = range(10_000)
TRAIN_SEEDS = range(10_000, 1_000_000)
TEST_SEEDS = range(1_000_000, 2_000_000)

#: Spawn key of the policy's stream (the ASCII of "policy", as an int).
POLICY_SPAWN_KEY = 0x706F6C696379


def policy_seed(episode_seed: int, party: int = 0) -> int:
    """The seed party ``party`` (its index: drone ``i`` is ``i``, the station ``n``) gets for the
    episode seeded ``episode_seed`` (an int >= 0)."""
    if isinstance(episode_seed, (bool, np.bool_)) or not isinstance(
        episode_seed, (int, np.integer)
    ):
        raise TypeError(f"episode_seed must be an int, got {type(episode_seed).__name__}")
    if episode_seed < 0:
        raise ValueError(f"episode_seed must be >= 0, got {episode_seed}")
    key = (POLICY_SPAWN_KEY,) if party == 0 else (POLICY_SPAWN_KEY, int(party))
    ss = np.random.SeedSequence(int(episode_seed), spawn_key=key)
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def draw_train_seed(rng: np.random.Generator) -> int:
    """One env seed from `TRAIN_SEEDS` (disjoint from the held-out test seeds)."""
    return int(rng.integers(TRAIN_SEEDS.start, TRAIN_SEEDS.stop))
