"""``uav_swarm_v1``: PettingZoo entry points of the swarmzoo env.

``parallel_env(scenario="explore_20x30", render_mode=None, **overrides)`` -> `UavSwarmEnv`
(ParallelEnv, the native API); ``env(...)`` -> AEC env through PettingZoo's ``parallel_to_aec``
(order enforcing); ``raw_env(...)`` -> the AEC env without the order-enforcing wrapper;
``vector_env(scenario, num_envs=B, **overrides)`` -> `UavSwarmVectorEnv`, ``B`` worlds stepped
together as arrays (the batched core the parallel env is the one-world view of). See
`swarmzoo.envs.uav_swarm.UavSwarmEnv` for the documentation page.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper
from swarmzoo.envs.uav_swarm import UavSwarmEnv
from swarmzoo.envs.vector_env import UavSwarmVectorEnv

__all__ = ["UavSwarmEnv", "UavSwarmVectorEnv", "env", "parallel_env", "raw_env", "vector_env"]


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


def vector_env(scenario: Any = "explore_20x30", num_envs: int = 1,
               autoreset_mode: str = "same_step", **overrides: Any) -> UavSwarmVectorEnv:
    """``num_envs`` worlds stepped together (see `swarmzoo.envs.vector_env`)."""
    return UavSwarmVectorEnv(scenario, num_envs=num_envs, autoreset_mode=autoreset_mode,
                             **overrides)
