"""Messages between the GMP and the AMPs (paper Fig. 2), as small frozen dataclasses.

Addresses are agent names (``uav_0``, ...) and `GMP_ADDRESS`. Every message carries its source,
destination and send time; the `Channel` (``swarmzoo.planners.comms``) may delay or drop any of
them, so the protocol built on them (see ``swarmzoo.planners.amp``) never waits for a single
message: missions are re-sent until a heartbeat confirms them, requests and reports are retried.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmzoo.planners.tasks import Mission

GMP_ADDRESS = "gmp"


@dataclass(frozen=True)
class Message:
    """Common header."""

    src: str
    dst: str
    time_s: float


@dataclass(frozen=True)
class MissionAssigned(Message):
    """GMP -> AMP: execute this mission (replaces any older one)."""

    mission: Mission


@dataclass(frozen=True)
class ObjectFound(Message):
    """AMP -> GMP: the monitored event fired; ``position`` is the estimated target (x, y, z)."""

    position: tuple[float, float, float]
    mission_id: int


@dataclass(frozen=True)
class MissionRequest(Message):
    """AMP -> GMP: I have no mission (or broke mine); send me one. ``mission_id`` = last known."""

    mission_id: int
    reason: str = "no_mission"


@dataclass(frozen=True)
class TaskCompleted(Message):
    """AMP -> GMP: task ``task_index`` of mission ``mission_id`` is done (``point_id`` >= 0 when
    it was a mission point's MoveToPoint)."""

    mission_id: int
    task_index: int
    point_id: int = -1


@dataclass(frozen=True)
class Heartbeat(Message):
    """AMP -> GMP, periodic: I am alive, here, on mission ``mission_id`` with ``tasks_done``
    tasks completed.

    Carrying the progress makes lost `TaskCompleted` messages harmless, and the mission id is
    the GMP's acknowledgement that a `MissionAssigned` arrived.
    """

    position: tuple[float, float, float]
    mission_id: int
    tasks_done: int
    finished: bool = False


@dataclass(frozen=True)
class AgentLost(Message):
    """Anyone -> GMP: ``agent`` is gone (failed or crashed); its points need new owners."""

    agent: str
