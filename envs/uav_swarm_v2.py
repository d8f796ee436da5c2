"""``uav_swarm_v2``: PettingZoo entry points of the swarmzoo env.

``parallel_env(scenario="explore_20x30", render_mode=None, **overrides)`` -> `UavSwarmEnv`
(ParallelEnv, the native API); ``env(...)`` -> AEC env through PettingZoo's ``parallel_to_aec``
(order enforcing); ``raw_env(...)`` -> the AEC env without the order-enforcing wrapper;
``vector_env(scenario, num_envs=B, **overrides)`` -> `UavSwarmVectorEnv`, ``B`` worlds stepped
together as arrays (the batched core the parallel env is the one-world view of).

The documentation page (arguments, spaces with an observation table, rewards, success, infos,
seeding, an example and the version history) is `UavSwarmEnv`'s docstring; ``help()`` on
``parallel_env``, ``env`` or ``raw_env`` shows it too.
"""

from __future__ import annotations

import inspect
from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper
from swarmzoo.envs.uav_swarm import UavSwarmEnv
from swarmzoo.envs.vector_env import UavSwarmVectorEnv

__all__ = ["UavSwarmEnv", "UavSwarmVectorEnv", "env", "parallel_env", "raw_env", "vector_env"]


def parallel_env(
    scenario: Any = "explore_20x30", render_mode: str | None = None, **overrides: Any
) -> UavSwarmEnv:
    """The parallel env (see `UavSwarmEnv`)."""
    return UavSwarmEnv(scenario, render_mode=render_mode, **overrides)


def env(scenario: Any = "explore_20x30", render_mode: str | None = None, **overrides: Any):
    """The AEC version, through ``parallel_to_aec`` (with PettingZoo's order enforcing)."""
    return parallel_to_aec(parallel_env(scenario, render_mode=render_mode, **overrides))


def raw_env(scenario: Any = "explore_20x30", render_mode: str | None = None, **overrides: Any):
    """The AEC version without the order-enforcing wrapper."""
    return parallel_to_aec_wrapper(parallel_env(scenario, render_mode=render_mode, **overrides))


def _with_page(summary: str) -> str | None:
    """``summary`` followed by `UavSwarmEnv`'s documentation page (None under ``python -OO``)."""
    page = inspect.getdoc(UavSwarmEnv)
    return None if page is None else f"{summary}\n\n{page}"


parallel_env.__doc__ = _with_page(
    "The parallel env: a `UavSwarmEnv` (PettingZoo ``ParallelEnv``, the native API)."
)
env.__doc__ = _with_page(
    "The AEC env: `parallel_env` through ``parallel_to_aec`` (with PettingZoo's order enforcing)."
)
raw_env.__doc__ = _with_page(
    "The AEC env without the order-enforcing wrapper (``parallel_to_aec_wrapper``)."
)


def vector_env(
    scenario: Any = "explore_20x30",
    num_envs: int = 1,
    autoreset_mode: str = "same_step",
    **overrides: Any,
) -> UavSwarmVectorEnv:
    """``num_envs`` worlds stepped together (see `swarmzoo.envs.vector_env`)."""
    return UavSwarmVectorEnv(
        scenario, num_envs=num_envs, autoreset_mode=autoreset_mode, **overrides
    )
