"""The policy protocol every baseline follows (DESIGN.md, "Policies").

A policy sees what a real swarm would see: the `MissionBrief` at reset, then each agent's own
observation and info every step. ``act`` returns one action for every agent in
``observations`` (agents missing from it are gone). ``debug_state`` is optional: plots and rerun
recordings use it when present (mission points, routes, Voronoi labels, event log).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from swarmzoo.envs.brief import MissionBrief


@runtime_checkable
class Policy(Protocol):
    """A team policy for the PettingZoo parallel env."""

    def reset(
        self,
        brief: MissionBrief,
        observations: dict[str, np.ndarray],
        infos: dict[str, dict[str, Any]],
    ) -> None:
        """Start an episode."""
        ...

    def act(
        self, observations: dict[str, np.ndarray], infos: dict[str, dict[str, Any]]
    ) -> dict[str, np.ndarray]:
        """One action per agent in ``observations``."""
        ...


def action_dim(brief: MissionBrief) -> int:
    """4 (vx, vy, vz, yaw_rate) in 2.5d mode, 3 (vx, vy, yaw_rate) in 2d mode."""
    return 3 if brief.mode == "2d" else 4
