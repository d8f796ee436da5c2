"""The contract between the GMP and its route strategies (allocation + ordering).

A route strategy turns mission points and depots (takeoff points) into one ordered visiting
sequence per UAV, and re-distributes a lost agent's unvisited points among the survivors. The
GMP (``swarmzoo.planners.gmp``) is strategy-agnostic; the paper's strategy is Eq. 4 nearest-UAV
assignment with a nearest-neighbour chain, stronger ones live beside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class RouteContext:
    """What a strategy may use to estimate route cost.

    Attributes:
        speed_mps: cruise speed used to turn distances into time.
        scan_time_s: service time at each mission point (the 360° yaw scan).
        seed: seed for any randomised step (the strategy makes its own Generator from it).
    """

    speed_mps: float = 1.0
    scan_time_s: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (
            isinstance(self.speed_mps, (int, float, np.number))
            and np.isfinite(self.speed_mps)
            and self.speed_mps > 0
        ):
            raise ValueError(
                f"RouteContext.speed_mps: {self.speed_mps!r}, expected a finite number > 0"
            )
        if not (
            isinstance(self.scan_time_s, (int, float, np.number))
            and np.isfinite(self.scan_time_s)
            and self.scan_time_s >= 0
        ):
            raise ValueError(
                f"RouteContext.scan_time_s: {self.scan_time_s!r}, expected a finite number >= 0"
            )
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or self.seed < 0
        ):
            raise ValueError(f"RouteContext.seed: {self.seed!r}, expected an int >= 0")


class RouteStrategy(Protocol):
    """Allocation and ordering of mission points."""

    name: str

    def plan_routes(
        self, points: np.ndarray, depots: np.ndarray, ctx: RouteContext
    ) -> list[np.ndarray]:
        """Ordered routes.

        Args:
            points: ``(K, 2)`` mission points.
            depots: ``(N, 2)`` start positions (takeoff points), one per UAV.
            ctx: cost model.

        Returns:
            ``N`` integer arrays; array ``i`` lists indices into ``points`` in the order UAV ``i``
            visits them. Every point index appears in exactly one array.
        """
        ...

    def reassign(
        self,
        lost_points: np.ndarray,
        positions: np.ndarray,
        remaining: list[np.ndarray],
        ctx: RouteContext,
    ) -> list[np.ndarray]:
        """Hand a lost agent's unvisited points to the survivors.

        Args:
            lost_points: ``(P, 2)`` points nobody will visit any more.
            positions: ``(S, 2)`` current positions of the surviving UAVs.
            remaining: ``S`` arrays ``(L_i, 2)``: each survivor's unvisited points in order.
            ctx: cost model.

        Returns:
            ``S`` arrays ``(L_i', 2)``: each survivor's new ordered remaining route, which
            together contain every old remaining point and every lost point exactly once.
        """
        ...
