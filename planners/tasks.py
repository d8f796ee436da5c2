"""Tasks and missions: what the GMP sends and the AMP executes (paper III-B, "Generate task").

The paper's task vocabulary is Takeoff, Hover, MoveToPoint, TurnInYaw and Land; the Find Target
re-plan (paper IV-B) adds a show manoeuvre (the paper's flip; here a quick up-down bob, which a
velocity-commanded quadrotor can do safely), Inspect (hold and face the target) and ReturnHome
(move to the takeoff point). A `Mission` is an id plus an ordered tuple of tasks, e.g.
``{Takeoff, Hover, MoveToPoint1, MoveToPoint2, Land}``.

Tasks are small frozen dataclasses that carry only what the executor needs; none says what
kind of mission it belongs to (the AMP has partial knowledge, paper III-C). A mission may name
the events its AMP must monitor (``monitor_events``), the way an Aerostack mission declares its
event handlers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: Events an AMP knows how to monitor.
EVENTS = ("target_detected",)


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(float(v)):
            raise ValueError(f"{name} must be finite, got {values}")


@dataclass(frozen=True)
class Takeoff:
    """Landed -> flying: climb to ``altitude_m``. Already airborne: completes at once."""

    altitude_m: float

    def __post_init__(self) -> None:
        _finite("Takeoff.altitude_m", self.altitude_m)
        if self.altitude_m <= 0:
            raise ValueError(f"Takeoff.altitude_m must be > 0, got {self.altitude_m}")


@dataclass(frozen=True)
class Hover:
    """Hold the current pose for ``duration_s`` seconds."""

    duration_s: float

    def __post_init__(self) -> None:
        _finite("Hover.duration_s", self.duration_s)
        if self.duration_s < 0:
            raise ValueError(f"Hover.duration_s must be >= 0, got {self.duration_s}")


@dataclass(frozen=True)
class MoveToPoint:
    """Fly a collision-free trajectory to the 3D ``point``.

    ``point_id`` is the GMP's index of the mission point (-1 when the point is not a mission
    point); the AMP echoes it in `TaskCompleted` so the GMP knows what has been visited.
    """

    point: tuple[float, float, float]
    point_id: int = -1

    def __post_init__(self) -> None:
        if len(self.point) != 3:
            raise ValueError(f"MoveToPoint.point must be (x, y, z), got {self.point}")
        object.__setattr__(self, "point", tuple(float(v) for v in self.point))
        _finite("MoveToPoint.point", *self.point)


@dataclass(frozen=True)
class TurnInYaw:
    """Turn ``angle_rad`` in yaw in ``steps`` equal angular steps, holding (x, y, z).

    The paper scans each mission point with a 360° turn "at different angular steps";
    ``dwell_s`` is the pause after each step. Beyond the paper, ``start_yaw_rad`` makes it a
    targeted look: first face that absolute yaw (the shorter way), then turn ``angle_rad``
    (signed; 0 = just face ``start_yaw_rad``) — see `swarmzoo.planners.scan_selection`.
    """

    angle_rad: float = 2.0 * math.pi
    steps: int = 4
    dwell_s: float = 0.0
    start_yaw_rad: float | None = None

    def __post_init__(self) -> None:
        _finite("TurnInYaw", self.angle_rad, self.dwell_s)
        if self.start_yaw_rad is not None:
            _finite("TurnInYaw.start_yaw_rad", self.start_yaw_rad)
        if self.steps < 1:
            raise ValueError(f"TurnInYaw.steps must be >= 1, got {self.steps}")
        if self.dwell_s < 0:
            raise ValueError(f"TurnInYaw.dwell_s must be >= 0, got {self.dwell_s}")


@dataclass(frozen=True)
class Land:
    """Descend and land at the current (x, y)."""


@dataclass(frozen=True)
class Show:
    """The "target found" manoeuvre shown to the operator (the paper's flip): ``bobs`` quick
    up-down bobs of ``height_m`` around the current altitude."""

    height_m: float = 0.4
    bobs: int = 1

    def __post_init__(self) -> None:
        _finite("Show.height_m", self.height_m)
        if self.height_m <= 0 or self.bobs < 1:
            raise ValueError(f"Show needs height_m > 0 and bobs >= 1, got {self}")


@dataclass(frozen=True)
class Inspect:
    """Hold position facing ``target`` (the estimated 3D target position) for ``duration_s``."""

    target: tuple[float, float, float]
    duration_s: float = 3.0

    def __post_init__(self) -> None:
        if len(self.target) != 3:
            raise ValueError(f"Inspect.target must be (x, y, z), got {self.target}")
        object.__setattr__(self, "target", tuple(float(v) for v in self.target))
        _finite("Inspect", *self.target, self.duration_s)
        if self.duration_s < 0:
            raise ValueError(f"Inspect.duration_s must be >= 0, got {self.duration_s}")


@dataclass(frozen=True)
class ReturnHome:
    """Fly a collision-free trajectory to the takeoff point ``home`` at ``altitude_m``."""

    home: tuple[float, float]
    altitude_m: float

    def __post_init__(self) -> None:
        if len(self.home) != 2:
            raise ValueError(f"ReturnHome.home must be (x, y), got {self.home}")
        object.__setattr__(self, "home", tuple(float(v) for v in self.home))
        _finite("ReturnHome", *self.home, self.altitude_m)


Task = Takeoff | Hover | MoveToPoint | TurnInYaw | Land | Show | Inspect | ReturnHome
TASK_TYPES = (Takeoff, Hover, MoveToPoint, TurnInYaw, Land, Show, Inspect, ReturnHome)


@dataclass(frozen=True)
class Mission:
    """An ordered list of tasks for one agent.

    Attributes:
        mission_id: increases with every mission the GMP sends to the same agent, so an AMP can
            tell a new mission from a stale duplicate.
        tasks: the tasks in execution order.
        monitor_events: events whose occurrence breaks the mission (subset of `EVENTS`).
    """

    mission_id: int
    tasks: tuple[Task, ...]
    monitor_events: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tasks", tuple(self.tasks))
        object.__setattr__(self, "monitor_events", frozenset(self.monitor_events))
        for i, t in enumerate(self.tasks):
            if not isinstance(t, TASK_TYPES):
                raise TypeError(f"Mission.tasks[{i}]: {type(t).__name__} is not a task type")
        unknown = self.monitor_events - set(EVENTS)
        if unknown:
            raise ValueError(f"Mission.monitor_events: unknown {sorted(unknown)}; allowed {EVENTS}")

    def __len__(self) -> int:
        return len(self.tasks)

    def point_ids(self) -> list[int]:
        """Mission-point ids visited by this mission, in order."""
        return [t.point_id for t in self.tasks if isinstance(t, MoveToPoint) and t.point_id >= 0]
