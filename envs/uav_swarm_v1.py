"""``uav_swarm_v1``: PettingZoo entry points of the swarmzoo env.

``parallel_env(scenario="explore_20x30", render_mode=None, **overrides)`` -> `UavSwarmEnv`
(ParallelEnv, the native API); ``env(...)`` -> AEC env through PettingZoo's ``parallel_to_aec``
(order enforcing); ``raw_env(...)`` -> the AEC env without the order-enforcing wrapper. See
`swarmzoo.envs.uav_swarm.UavSwarmEnv` for the documentation page.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper
from swarmzoo.envs.uav_swarm import UavSwarmEnv

__all__ = ["UavSwarmEnv", "env", "parallel_env", "raw_env"]


def parallel_env(scenario: Any = "explore_20x30", render_mode: str | None = None,
                 **overrides: Any) -> UavSwarmEnv:
    """The parallel env (see `UavSwarmEnv`)."""
    return UavSwarmEnv(scenario, render_mode=render_mode, **overrides)


def env(scenario: Any = "explore_20x30", render_mode: str | None = None, **overrides: Any):
    """The AEC version, through ``parallel_to_aec`` (with PettingZoo's order enforcing)."""
    return parallel_to_aec(parallel_env(scenario, render_mode=render_mode, **overrides))


def raw_env(scenario: Any = "explore_20x30", render_mode: str | None = None, **overrides: Any):
    """The AEC version without the order-enforcing wrapper."""
    return parallel_to_aec_wrapper(parallel_env(scenario, render_mode=render_mode, **overrides))
