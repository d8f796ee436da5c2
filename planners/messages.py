"""Messages between the GMP and the AMPs (paper Fig. 2), as small frozen dataclasses.

Addresses are party names (``uav_0``, ..., and `GMP_ADDRESS`, the station ``gcs``). Every message
carries its source, destination and send time; they travel as byte packets
(`swarmzoo.planners.codec`) through the env's channel, which may delay or drop any of them,
so the protocol built on them (see ``swarmzoo.planners.amp``) never waits for a single
message: missions are re-sent until they are acknowledged, requests and reports are retried.

Two protocols share these messages (``AmpParams.protocol`` / ``GmpParams.protocol``):

* ``"heartbeat"`` (beyond the paper; every planner but ``gmp_paper``): a periodic `Heartbeat`
  is proof of life, progress report and mission acknowledgement;
* ``"paper"`` (``gmp_paper``): an AMP speaks only when it must — `AgentAvailable` at start-up
  (and while it has no mission), `MissionAck` for each mission received, `TaskCompleted` per
  task (with the given-up flag), `ObjectFound` on the event. No heartbeat.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmzoo.envs.channel import STATION
from swarmzoo.planners.tasks import Mission

#: The GMP runs at the ground station: its address is the station party's name.
GMP_ADDRESS = STATION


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
    """AMP -> GMP: task ``task_index`` of mission ``mission_id`` is over (``point_id`` >= 0 when
    it was a mission point's MoveToPoint).

    ``failed``: the AMP gave the task up (a MoveToPoint or ReturnHome that did not reach its goal
    within ``AmpParams.give_up_s``) and went on with the next one. ``given_up``: the indices of
    every task of this mission given up so far (this one included), so a later report still tells
    the GMP about a failure whose own report was lost.
    """

    mission_id: int
    task_index: int
    point_id: int = -1
    failed: bool = False
    given_up: tuple[int, ...] = ()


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
    given_up: tuple[int, ...] = ()  # indices of the mission's tasks given up (`TaskCompleted`)


@dataclass(frozen=True)
class AgentAvailable(Message):
    """AMP -> GMP, paper protocol: I am up and available (paper III-B: "the agents ... report
    their available state to the GMP"). Sent at start-up and re-sent every ``retry_s`` while the
    AMP has no mission; the GMP plans once every agent of the brief has reported (or after
    ``GmpParams.availability_timeout_s``)."""

    position: tuple[float, float, float]


@dataclass(frozen=True)
class MissionAck(Message):
    """AMP -> GMP, paper protocol: mission ``mission_id`` arrived (sent on receipt, and again for
    every duplicate of it, so a lost acknowledgement only costs one more re-send)."""

    mission_id: int


@dataclass(frozen=True)
class AgentLost(Message):
    """Anyone -> GMP: ``agent`` is gone (failed or crashed); its points need new owners."""

    agent: str
