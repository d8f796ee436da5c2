"""The Agent Mission Planner (paper III-C): one per UAV, executes its mission task by task.

The AMP knows its mission, never the mission kind. It

1. schedules the tasks of the mission it received and runs them **sequentially**: each task is
   turned into velocity commands (MoveToPoint/ReturnHome: a collision-free path from the
   `PathPlanner` over the known obstacle map, inflated by the drone radius plus a margin, flown
   by the ``move_controller``; the other tasks by the scripted `PathFollower` holding a pose);
2. **monitors completion** of each task before starting the next, and reports it
   (`TaskCompleted`);
3. **monitors events** during execution: a mission lists the events that break it
   (``monitor_events``); "target_detected" fires when the ``target`` field of the agent's own
   observation says visible. On an event the AMP breaks the mission, reports `ObjectFound` with
   its estimate of the target (own position + the relative dx, dy, dz), hovers, and switches as
   soon as the GMP's new mission arrives.

It reads only the brief, its own observation and its messages: never the world or the target.

**Protocol under delay and loss** (the channel may drop any message). ``AmpParams.protocol``
picks one of two disciplines; both share the rules after them.

* ``"heartbeat"`` (default; beyond the paper): every ``heartbeat_s`` the AMP sends a
  `Heartbeat` (position, mission id, tasks done, tasks given up): it is the GMP's proof of life,
  its view of progress (so lost `TaskCompleted` messages do not matter) and its acknowledgement
  of the mission (the GMP re-sends a mission until a heartbeat carries its id). With no
  mission, the AMP sends `MissionRequest` every ``retry_s``.
* ``"paper"`` (``gmp_paper``; paper III-B/C): the AMP speaks only when it must. At start-up it
  reports `AgentAvailable` (re-sent every ``retry_s`` while it has no mission); it acknowledges
  each mission with `MissionAck` (and every duplicate of it: a lost acknowledgement costs one
  more re-send); it reports each task with `TaskCompleted` and the event with `ObjectFound`. No
  heartbeat. Consequences under loss: the GMP has no proof of life (a dead or silent agent is
  never detected) and never learns a position; a lost `TaskCompleted` is made up by the next one
  (each report covers every earlier task of the mission), but the last one of a mission (the
  Land) has no successor, so the GMP may not learn that the mission finished. The env judges
  success, so nothing of the flight depends on that knowledge.

Shared rules:

* landed without a mission the AMP stays landed; airborne it hovers;
* a MoveToPoint / ReturnHome not reached within ``give_up_s`` is given up: the AMP reports it
  with ``TaskCompleted(failed=True)`` (and lists it in ``given_up`` of every later report of the
  mission) and goes on with the next task; the GMP does not count the point as visited;
* after an event it re-sends `ObjectFound` every ``retry_s`` until a newer mission arrives;
* a `MissionAssigned` whose id is not newer than the current mission is a duplicate and ignored
  (paper protocol: acknowledged again);
* a detection stays pending until the GMP answers it with a mission that no longer monitors
  the event: a newer mission that crossed the report (e.g. a re-assignment) is broken at once.

So at 30% loss nothing waits forever on one message; the worst case is a few retry periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.geometry import wrap_angle
from swarmzoo.envs.observation_layout import ObsLayout
from swarmzoo.planners.flight_controller import MoveController, PathFollower
from swarmzoo.planners.messages import (
    GMP_ADDRESS,
    AgentAvailable,
    Heartbeat,
    MissionAck,
    MissionAssigned,
    MissionRequest,
    ObjectFound,
    TaskCompleted,
)
from swarmzoo.planners.tasks import (
    Hover,
    Inspect,
    Land,
    Mission,
    MoveToPoint,
    ReturnHome,
    Show,
    Takeoff,
    Task,
    TurnInYaw,
)

IDLE, EXECUTING, BROKEN, FINISHED, STOPPED = "idle", "executing", "broken", "finished", "stopped"
#: Message disciplines (see the module docstring); the GMP's ``GmpParams.protocol`` must match.
PROTOCOLS = ("heartbeat", "paper")


@dataclass(frozen=True)
class AmpParams:
    """Tolerances and timings of task execution and of the protocol.

    ``protocol``: "heartbeat", "paper" or None (the policy's choice; "heartbeat" when the AMP
    is used directly). ``heartbeat_s`` applies to the heartbeat protocol only.
    """

    pos_tol_m: float = 0.2
    speed_tol_mps: float = 0.3
    alt_tol_m: float = 0.12
    yaw_tol_rad: float = 0.12
    scan_step_tol_rad: float = 0.3  # a scan step counts when this close (camera hfov/2 is 0.73)
    heartbeat_s: float = 0.5
    retry_s: float = 1.0
    stuck_s: float = 8.0
    give_up_s: float = 60.0
    protocol: str | None = None

    def __post_init__(self) -> None:
        for name, v in vars(self).items():
            if name == "protocol":
                continue
            if not (math.isfinite(float(v)) and float(v) > 0):
                raise ValueError(f"AmpParams.{name} must be finite and > 0, got {v!r}")
        if self.protocol is not None and self.protocol not in PROTOCOLS:
            raise ValueError(
                f"AmpParams.protocol must be None or one of {PROTOCOLS}, got {self.protocol!r}"
            )


class _Exec:
    """Runs one task: ``step`` returns ``(action, done)``."""

    def __init__(self, amp: AgentMissionPlanner, task: Task, obs: np.ndarray, now: float):
        self.amp, self.task, self.t0 = amp, task, now
        lay = amp.layout
        self.hold = lay.get(obs, "pos").astype(np.float64).copy()
        self.yaw0 = float(lay.get(obs, "yaw")[0])
        self.stage = 0
        self.stage_t = now
        self.path: np.ndarray | None = None
        self.best = math.inf
        self.best_t = now
        self.turned, self.last_yaw = 0.0, self.yaw0
        self.aligned = False
        self.gave_up = False  # a MoveToPoint/ReturnHome that ended without reaching its goal
        t = task
        if isinstance(t, (MoveToPoint, ReturnHome)):
            goal = t.point if isinstance(t, MoveToPoint) else (*t.home, t.altitude_m)
            self.goal = np.array(goal, dtype=np.float64)
            self.path = amp.plan_path(self.hold[:2], self.goal[:2])
            self.goal[:2] = self.path[-1]  # the planner moves a non-free goal to free space
            amp.move_controller.reset()
        elif isinstance(t, Takeoff):
            self.goal = np.array([self.hold[0], self.hold[1], t.altitude_m])
        else:
            self.goal = self.hold.copy()

    # helpers
    def _state(self, obs):
        lay = self.amp.layout
        return (
            lay.get(obs, "pos").astype(np.float64),
            float(lay.get(obs, "yaw")[0]),
            lay.get(obs, "vel").astype(np.float64),
        )

    def _hold(self, obs, xyz, yaw=None):
        yaw = self.yaw0 if yaw is None else yaw
        return self.amp.hold_controller.command(obs, self.amp.layout, xyz, yaw)

    def step(self, obs: np.ndarray, now: float) -> tuple[np.ndarray, bool]:
        t, p = self.task, self.amp.params
        pos, yaw, vel = self._state(obs)
        vx, vy = vel[:2].tolist()
        still = math.sqrt(vx * vx + vy * vy) < p.speed_tol_mps  # |vel[:2]|, as np.linalg.norm
        flying = self.amp.layout.flight_state(obs) == "flying"
        two_d = self.amp.brief.mode == "2d"
        if isinstance(t, Takeoff):
            done = two_d or (flying and pos[2] >= t.altitude_m - p.alt_tol_m)
            return self._hold(obs, self.goal), done
        if isinstance(t, Hover):
            return self._hold(obs, self.hold), now - self.t0 >= t.duration_s
        if isinstance(t, (MoveToPoint, ReturnHome)):
            return self._move(obs, now, pos, still)
        if isinstance(t, TurnInYaw):
            if t.start_yaw_rad is not None and not self.aligned:
                # A targeted look: face the start yaw first; the turn counts from there.
                if abs(wrap_angle(t.start_yaw_rad - yaw)) >= p.yaw_tol_rad:
                    return self._hold(obs, self.hold, t.start_yaw_rad), False
                # Count the turn from the start yaw itself, not from where alignment stopped.
                self.aligned, self.last_yaw = True, yaw
                self.turned = wrap_angle(yaw - t.start_yaw_rad)
            # Track the unwrapped angle turned so far, so any angle (even > 360°) works.
            self.turned += wrap_angle(yaw - self.last_yaw)
            self.last_yaw = yaw
            left = t.angle_rad / t.steps * (self.stage + 1) - self.turned
            act = self._hold(obs, self.hold, yaw + min(max(left, -2.5), 2.5))
            tol = p.scan_step_tol_rad if self.stage < t.steps - 1 else p.yaw_tol_rad
            if abs(left) < tol:
                if now - self.stage_t >= t.dwell_s:
                    self.stage += 1
                    self.stage_t = now
            else:
                self.stage_t = now
            return act, self.stage >= t.steps
        if isinstance(t, Land):
            if two_d:
                return self._hold(obs, self.hold), still
            ground = np.array([self.hold[0], self.hold[1], -1.0])
            act = self._hold(obs, ground)
            return act, self.amp.layout.flight_state(obs) == "landed"
        if isinstance(t, Show):
            if two_d:  # no altitude to bob in: a full yaw turn instead
                return self._spin(obs, now, yaw)
            up = self.stage % 2 == 0
            z = self.hold[2] + (t.height_m if up else 0.0)
            act = self._hold(obs, np.array([self.hold[0], self.hold[1], z]))
            if abs(pos[2] - z) < p.alt_tol_m:
                self.stage += 1
            return act, self.stage >= 2 * t.bobs
        if isinstance(t, Inspect):
            face = math.atan2(t.target[1] - pos[1], t.target[0] - pos[0])
            return self._hold(obs, self.hold, face), now - self.t0 >= t.duration_s
        raise TypeError(f"AMP cannot execute task {type(t).__name__}")  # pragma: no cover

    def _spin(self, obs, now, yaw):
        target = wrap_angle(self.yaw0 + math.pi / 2 * (self.stage + 1))
        if abs(wrap_angle(target - yaw)) < self.amp.params.yaw_tol_rad:
            self.stage += 1
        return self._hold(obs, self.hold, target), self.stage >= 4

    def _move(self, obs, now, pos, still):
        p = self.amp.params
        dx, dy = (self.goal[:2] - pos[:2]).tolist()
        d = math.sqrt(dx * dx + dy * dy)  # |goal[:2] - pos[:2]|, as np.linalg.norm
        z_ok = self.amp.brief.mode == "2d" or abs(self.goal[2] - pos[2]) < p.alt_tol_m
        if d < p.pos_tol_m and still and z_ok:
            return self._hold(obs, self.goal), True
        # Stuck detection: re-plan from here when no progress for a while, give up much later.
        if d < self.best - 0.1:
            self.best, self.best_t = d, now
        elif now - self.best_t > p.stuck_s:
            self.path = self.amp.plan_path(pos[:2], self.goal[:2])
            self.amp.move_controller.reset()
            self.best, self.best_t = d, now
        if now - self.t0 > p.give_up_s:
            self.amp.log(now, f"gave up {type(self.task).__name__} at {d:.2f} m")
            self.gave_up = True
            return self._hold(obs, pos), True
        act = self.amp.move_controller.command(
            obs, self.amp.layout, self.goal, None, path=self.path
        )
        return act, False


class AgentMissionPlanner:
    """The AMP of one agent.

    Args:
        agent: the agent's name (its channel address).
        brief: the mission brief (flight envelope, layout, takeoff point).
        channel: this drone's end of the env's channel (`swarmzoo.planners.radio.Radio`).
        path_planner: trajectory planner with ``plan(start, goal) -> (L, 2)`` over the known map.
        move_controller: flies MoveToPoint/ReturnHome (`MoveController`); default `PathFollower`.
        params: tolerances and protocol timings.
    """

    def __init__(
        self,
        agent: str,
        brief: MissionBrief,
        channel: Any,
        path_planner,
        move_controller: MoveController | None = None,
        params: AmpParams | None = None,
    ) -> None:
        if agent not in brief.agents:
            raise ValueError(f"AgentMissionPlanner.agent: {agent!r} not in brief.agents")
        self.agent, self.brief, self.channel = agent, brief, channel
        self.layout: ObsLayout = brief.obs_layout
        self.path_planner = path_planner
        self.hold_controller = PathFollower(brief)
        self.move_controller = (
            move_controller if move_controller is not None else PathFollower(brief)
        )
        self.params = params or AmpParams()
        self.protocol = self.params.protocol or "heartbeat"
        self.mission: Mission | None = None
        self.given_up: list[int] = []  # indices of the current mission's tasks given up
        self.task_index = 0
        self.state = IDLE
        self._exec: _Exec | None = None
        self._last_hb = -math.inf
        self._last_retry = -math.inf
        self._found: tuple[float, float, float] | None = None
        self.events: list[tuple[float, str]] = []

    # --- utilities -------------------------------------------------------------------------
    def log(self, now: float, text: str) -> None:
        self.events.append((round(now, 3), f"{self.agent}: {text}"))

    def plan_path(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Collision-free polyline start -> goal; a straight segment if the planner fails."""
        try:
            path = np.asarray(self.path_planner.plan(np.asarray(start), np.asarray(goal)), float)
            if path.ndim == 2 and len(path) >= 2:
                return path
        except ValueError:
            pass
        return np.array([start, goal], dtype=np.float64)

    def _send(self, msg, now: float) -> None:
        self.channel.send(msg, now)

    @property
    def mission_id(self) -> int:
        return self.mission.mission_id if self.mission is not None else -1

    # --- the loop --------------------------------------------------------------------------
    def step(self, obs: np.ndarray, now: float) -> np.ndarray:
        """One control period: read messages, monitor events, run the task, talk to the GMP."""
        if self.state == STOPPED:
            return np.zeros(4, dtype=np.float32)
        for msg in self.channel.receive(self.agent, now):
            if not isinstance(msg, MissionAssigned):
                continue
            mid = msg.mission.mission_id
            if mid > self.mission_id:
                self._switch(msg.mission, obs, now)
            if self.protocol == "paper" and mid == self.mission_id:
                self._send(MissionAck(self.agent, GMP_ADDRESS, now, mid), now)
        if self.state == EXECUTING and self._event(obs, now):
            self._break(obs, now)
        act = self._act(obs, now)
        self._talk(obs, now)
        return act

    def report_available(self, obs: np.ndarray, now: float) -> None:
        """Paper protocol, start-up: tell the GMP this agent is up (re-sent every ``retry_s``
        by `step` while there is no mission)."""
        pos = tuple(float(v) for v in self.layout.get(obs, "pos"))
        self._send(AgentAvailable(self.agent, GMP_ADDRESS, now, pos), now)
        self._last_retry = now

    def stop(self, now: float) -> None:
        """The agent is gone (failed, crashed, left the episode): no more actions or messages."""
        if self.state != STOPPED:
            self.log(now, "stopped")
        self.state = STOPPED

    def _switch(self, mission: Mission, obs: np.ndarray, now: float) -> None:
        self.mission, self.task_index, self.state = mission, 0, EXECUTING
        self.given_up = []
        if "target_detected" not in mission.monitor_events:
            self._found = None  # the GMP's answer to the event (or a mission without it)
        # else: a detection not yet answered (the new mission crossed our report) stays pending
        # and breaks this mission too, so the event is never forgotten.
        self.log(now, f"mission {mission.mission_id} received ({len(mission)} tasks)")
        self._start_task(obs, now)

    def _start_task(self, obs: np.ndarray, now: float) -> None:
        if self.mission is not None and self.task_index < len(self.mission):
            self._exec = _Exec(self, self.mission.tasks[self.task_index], obs, now)
            return
        self.state, self._exec = FINISHED, None
        self.log(now, f"mission {self.mission_id} finished")

    def _event(self, obs: np.ndarray, now: float) -> bool:
        if self.mission is None or "target_detected" not in self.mission.monitor_events:
            return False
        tgt = self.layout.get(obs, "target")
        if tgt[0] < 0.5:
            return self._found is not None  # an earlier detection the GMP has not answered
        pos = self.layout.get(obs, "pos").astype(np.float64)
        self._found = tuple(float(v) for v in pos + tgt[1:4])
        return True

    def _break(self, obs: np.ndarray, now: float) -> None:
        self.state = BROKEN
        self._exec = _Exec(self, Hover(0.0), obs, now)
        self.log(now, f"target detected near {np.round(self._found, 2).tolist()}; mission broken")
        self._last_retry = -math.inf

    def _act(self, obs: np.ndarray, now: float) -> np.ndarray:
        flying = self.layout.flight_state(obs) == "flying"
        if self.state == EXECUTING and self._exec is not None:
            act, done = self._exec.step(obs, now)
            if done:
                task = self._exec.task
                pid = task.point_id if isinstance(task, MoveToPoint) else -1
                failed = self._exec.gave_up
                if failed:
                    self.given_up.append(self.task_index)
                self._send(
                    TaskCompleted(
                        self.agent,
                        GMP_ADDRESS,
                        now,
                        self.mission_id,
                        self.task_index,
                        pid,
                        failed,
                        tuple(self.given_up),
                    ),
                    now,
                )
                self.task_index += 1
                self._start_task(obs, now)
            return act
        if self.state == BROKEN and self._exec is not None:
            return self._exec.step(obs, now)[0]
        if flying:  # idle or finished in the air: hover where we are
            if self._exec is None or not isinstance(self._exec.task, Hover):
                self._exec = _Exec(self, Hover(0.0), obs, now)
            return self._exec.step(obs, now)[0]
        return np.zeros(4, dtype=np.float32)

    def _talk(self, obs: np.ndarray, now: float) -> None:
        p = self.params
        paper = self.protocol == "paper"
        if not paper and now - self._last_hb >= p.heartbeat_s:
            pos = tuple(float(v) for v in self.layout.get(obs, "pos"))
            self._send(
                Heartbeat(
                    self.agent,
                    GMP_ADDRESS,
                    now,
                    pos,
                    self.mission_id,
                    self.task_index,
                    self.state == FINISHED,
                    tuple(self.given_up),
                ),
                now,
            )
            self._last_hb = now
        if now - self._last_retry >= p.retry_s:
            if self.state == IDLE and paper:
                self.report_available(obs, now)
            elif self.state == IDLE:
                self._send(MissionRequest(self.agent, GMP_ADDRESS, now, self.mission_id), now)
                self._last_retry = now
            elif self.state == BROKEN and self._found is not None:
                self._send(
                    ObjectFound(self.agent, GMP_ADDRESS, now, self._found, self.mission_id), now
                )
                self._last_retry = now
