"""The online Global Mission Planner (paper III-B, last two steps): dispatch and re-planning.

`GlobalMissionPlanner` plans with steps 1-7 (``swarmzoo.planners.gmp_plan``, re-exported here),
then

8. `GlobalMissionPlanner.send_missions` ("Send each Mission ... through the Agent Mission
   Planner") — dispatch through the lossy, delayed channel, re-sent until acknowledged;
9. `GlobalMissionPlanner.replan_object_found` ("Mission re-planning", Find Target, paper IV-B)
   — the finder shows, inspects, returns home and lands; every other UAV returns home and lands.

Two message disciplines (``GmpParams.protocol``; the AMPs' ``AmpParams.protocol`` must match):

* ``"paper"`` (``gmp_paper``): the GMP waits until every agent has reported `AgentAvailable`
  (paper III-B: the agents "report their available state to the GMP"), or
  ``availability_timeout_s``, then sends the plan (re-planned over the available agents if some
  never reported); a mission is re-sent every ``resend_s`` until its `MissionAck` (or any report
  on it) arrives. No heartbeat, so no lost-agent detection (``replan_lost_agents`` is refused).
* ``"heartbeat"`` (default; every other planner): missions go out at once and are re-sent until a
  `Heartbeat` carries their id. Beyond the paper (its future work; only with
  ``replan_lost_agents``): an agent silent for ``heartbeat_timeout_s``, or reported failed, is
  lost, and `GlobalMissionPlanner.replan_lost_agent` hands its unvisited points to the survivors.

A point counts as visited once its MoveToPoint and scan are reported done and the MoveToPoint
was not given up (``TaskCompleted.given_up``): a given-up point stays unvisited, so re-planning
hands it on. The paper-fidelity table of every step is ``planners/FIDELITY.md``.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners import messages as m
from swarmzoo.planners.gmp_params import GmpParams
from swarmzoo.planners.gmp_plan import (
    Plan,
    arrange_mission_points,
    cluster_mission_zone,
    defers_scans,
    distribute_mission_points,
    find_target_replan_tasks,
    generate_mission,
    generate_mission_points,
    generate_tasks,
    plan_mission,
    route_context,
    sample_mission_zone,
)
from swarmzoo.planners.messages import GMP_ADDRESS, MissionAssigned
from swarmzoo.planners.routing_api import RouteStrategy
from swarmzoo.planners.strategies import PaperStrategy
from swarmzoo.planners.tasks import Mission, MoveToPoint, Task, TurnInYaw

__all__ = [
    "GlobalMissionPlanner",
    "GmpParams",
    "Plan",
    "arrange_mission_points",
    "cluster_mission_zone",
    "distribute_mission_points",
    "find_target_replan_tasks",
    "generate_mission",
    "generate_mission_points",
    "generate_tasks",
    "plan_mission",
    "route_context",
    "sample_mission_zone",
]


class GlobalMissionPlanner:
    """The online GMP: plans, dispatches, keeps missions acknowledged, re-plans on events.

    With ``params.protocol="paper"`` the plan is sent only after the availability exchange
    (module docstring); ``self.available`` holds who reported, ``self.dispatched`` whether the
    plan went out.

    Args:
        brief: the mission brief.
        channel: the GMP <-> AMP channel (`GMP_ADDRESS` is the GMP's address).
        strategy: allocation + ordering (steps 4-5); default `PaperStrategy`.
        seed: seeds sampling and k-means (and the strategy's context).
        params: plan knobs.
        replan_lost_agents: beyond the paper: re-assign a lost agent's unvisited points.
        heartbeat_timeout_s: silence after which an agent counts as lost (with re-planning on).
            Heartbeats come every 0.5 s, so at 30 % loss a false alarm needs 10 losses in a row
            (p ~ 6e-6); an agent heard from again after a timeout is taken back, without the
            points handed to others meanwhile (`take_back_agent`).
        resend_s: a mission not yet confirmed by a heartbeat is re-sent this often.
        plan: a ready-made `Plan` (e.g. lawnmower sweeps) instead of steps 1-7.
    """

    def __init__(
        self,
        brief: MissionBrief,
        channel,
        strategy: RouteStrategy | None = None,
        seed: int = 0,
        params: GmpParams | None = None,
        replan_lost_agents: bool = False,
        heartbeat_timeout_s: float = 5.0,
        resend_s: float = 1.0,
        plan: Plan | None = None,
    ) -> None:
        self.brief, self.channel = brief, channel
        self.strategy = strategy if strategy is not None else PaperStrategy()
        self.params = params or GmpParams()
        self.seed = int(seed)
        self.replan_lost_agents = bool(replan_lost_agents)
        self.protocol = self.params.protocol or "heartbeat"
        if self.protocol == "paper" and self.replan_lost_agents:
            raise ValueError(
                "GlobalMissionPlanner.replan_lost_agents: the paper protocol "
                "(params.protocol='paper') has no heartbeat to detect a lost agent; "
                "use protocol='heartbeat' to re-plan lost agents"
            )
        self.heartbeat_timeout_s, self.resend_s = float(heartbeat_timeout_s), float(resend_s)
        self.ctx = route_context(brief, self.params, self.seed)
        self.plan = (
            plan
            if plan is not None
            else plan_mission(
                brief, self.strategy, np.random.default_rng(self.seed), self.params, self.seed
            )
        )
        self.assigned: dict[str, Mission] = dict(self.plan.missions)
        self.history: dict[str, dict[int, Mission]] = {
            a: {m.mission_id: m} for a, m in self.assigned.items()
        }
        self.acked: dict[str, int] = {a: -1 for a in brief.agents}
        self.last_sent: dict[str, float] = {a: -math.inf for a in brief.agents}
        self.last_seen: dict[str, float] = {a: 0.0 for a in brief.agents}
        self.position: dict[str, np.ndarray] = {
            a: np.asarray(brief.takeoff_point(a), dtype=np.float64) for a in brief.agents
        }
        self.visited: set[int] = set()
        self.lost: set[str] = set()
        self.reported_lost: set[str] = set()
        self.handed_over: dict[str, set[int]] = {a: set() for a in brief.agents}
        self.full_scan: set[int] = set()  # points that lost their planned fly-through cover
        self.finished: set[str] = set()
        self.target_estimate: tuple[float, float, float] | None = None
        self.finder: str | None = None
        self.events: list[tuple[float, str]] = []
        self.replan_cpu_s = 0.0
        self.given_up: dict[tuple[str, int], set[int]] = {}  # (agent, mission id) -> task idx
        self.failed_points: set[int] = set()  # mission points whose MoveToPoint was given up
        self.available: set[str] = set()
        self.dispatched = self.protocol == "heartbeat"
        self._wait_since: float | None = None

    def log(self, now: float, text: str) -> None:
        self.events.append((round(now, 3), f"gmp: {text}"))

    # --- step 8: dispatch ------------------------------------------------------------------
    def _send(self, agent: str, now: float) -> None:
        self.channel.send(MissionAssigned(GMP_ADDRESS, agent, now, self.assigned[agent]), now)
        self.last_sent[agent] = now

    def send_missions(self, now: float) -> None:
        """Send every agent its mission (re-sent later until acknowledged). Paper protocol: start
        waiting for the agents' availability instead; `step` sends once they have reported."""
        if self.protocol == "paper" and not self.dispatched:
            if self._wait_since is None:
                self._wait_since = now
                self.log(now, f"waiting for {self.brief.n_agents} agents to report available")
            self._dispatch_when_ready(now)
            return
        for agent in self.brief.agents:
            if agent not in self.lost:
                self._send(agent, now)
        self.log(now, f"missions sent to {len(self.brief.agents) - len(self.lost)} agents")

    def _dispatch_when_ready(self, now: float) -> None:
        """Paper protocol: plan and send once every agent reported available, or after
        ``availability_timeout_s`` with those that did (the others get an empty mission)."""
        if self._wait_since is None:
            self._wait_since = now
        everyone = len(self.available) == self.brief.n_agents
        late = now - self._wait_since >= self.params.availability_timeout_s
        if not (everyone or (late and self.available)):
            return
        self.dispatched = True
        if not everyone:
            self._plan_for_available(now)
        for agent in self.brief.agents:
            if agent in self.available:
                self._send(agent, now)
        self.log(now, f"{len(self.available)} agents available: missions sent")

    def _plan_for_available(self, now: float) -> None:
        """Steps 1-7 again over the agents that reported available (the paper plans for the
        agents the Communication System reports); the others get an empty mission."""
        t0 = time.perf_counter()
        avail = [a for a in self.brief.agents if a in self.available]
        sub = dataclasses.replace(
            self.brief,
            agents=tuple(avail),
            takeoff_points=np.array([self.brief.takeoff_point(a) for a in avail]),
        )
        plan = plan_mission(
            sub, self.strategy, np.random.default_rng(self.seed), self.params, self.seed
        )
        routes = iter(plan.routes)
        empty = np.zeros(0, dtype=np.intp)
        plan.routes = [next(routes) if a in self.available else empty for a in self.brief.agents]
        plan.missions = {a: plan.missions.get(a, Mission(0, ())) for a in self.brief.agents}
        self.plan = plan
        self.assigned = dict(plan.missions)
        self.history = {a: {0: mis} for a, mis in self.assigned.items()}
        missing = sorted(set(self.brief.agents) - self.available)
        self.log(now, f"no availability from {missing}: re-planned over {len(avail)} agents")
        self.replan_cpu_s += time.perf_counter() - t0

    def _assign(self, agent: str, tasks: list[Task], now: float, monitor: bool) -> None:
        mid = self.assigned[agent].mission_id + 1
        self.assigned[agent] = generate_mission(mid, tasks, self.brief, monitor)
        self.history[agent][mid] = self.assigned[agent]
        self.finished.discard(agent)
        self._send(agent, now)

    # --- monitoring ------------------------------------------------------------------------
    def _visited_in(
        self, mission: Mission, tasks_done: int, given_up: set[int] | frozenset[int] = frozenset()
    ) -> list[int]:
        """Points whose MoveToPoint and following scan are both done, the MoveToPoint not
        given up (task indices in ``given_up``)."""
        out = []
        for i, t in enumerate(mission.tasks):
            if isinstance(t, MoveToPoint) and t.point_id >= 0 and i not in given_up:
                scanned = i + 1 < len(mission) and isinstance(mission.tasks[i + 1], TurnInYaw)
                if tasks_done >= i + (2 if scanned else 1):
                    out.append(t.point_id)
        return out

    def _progress(self, a: str, mission_id: int, tasks_done: int, given_up) -> None:
        """Record a progress report: given-up tasks first, then the points it proves visited."""
        mission = self.history[a].get(mission_id)
        if mission is None:
            return
        gone = self.given_up.setdefault((a, mission_id), set())
        for i in given_up:
            i = int(i)
            if i in gone or not 0 <= i < len(mission):
                continue
            gone.add(i)
            t = mission.tasks[i]
            if isinstance(t, MoveToPoint) and t.point_id >= 0:
                self.failed_points.add(t.point_id)
                self.log(self.last_seen[a], f"{a} gave up mission point {t.point_id}: not visited")
        self.visited.update(self._visited_in(mission, tasks_done, gone))

    def remaining_points(self, agent: str) -> list[int]:
        """Ids of the agent's assigned mission points not yet visited (in route order)."""
        return [p for p in self.assigned[agent].point_ids() if p not in self.visited]

    def on_message(self, msg: m.Message, now: float) -> None:
        """Hook called with every message the GMP receives, before `step` handles it (a no-op
        here; a subclass that needs the raw reports, such as the dispatching GMP, overrides
        it)."""

    def step(self, now: float) -> None:
        """Process incoming messages, re-send unconfirmed missions, detect lost agents."""
        for msg in self.channel.receive(m.GMP_ADDRESS, now):
            self.on_message(msg, now)
            a = msg.src
            if isinstance(msg, m.AgentLost):
                if self.replan_lost_agents and msg.agent in self.assigned:
                    self.reported_lost.add(msg.agent)
                    if msg.agent not in self.lost:
                        self.replan_lost_agent(msg.agent, now, "reported lost")
                continue
            if a not in self.assigned:
                continue
            back = a in self.lost and a not in self.reported_lost
            self.last_seen[a] = max(self.last_seen[a], msg.time_s)
            paper = self.protocol == "paper"
            if isinstance(msg, m.Heartbeat):
                self.position[a] = np.asarray(msg.position[:2], dtype=np.float64)
                self.acked[a] = max(self.acked[a], msg.mission_id)
                self._progress(a, msg.mission_id, msg.tasks_done, msg.given_up)
                if msg.finished and msg.mission_id == self.assigned[a].mission_id:
                    self.finished.add(a)
            elif isinstance(msg, m.TaskCompleted):
                if paper:  # a report on a mission proves it arrived
                    self.acked[a] = max(self.acked[a], msg.mission_id)
                self._progress(a, msg.mission_id, msg.task_index + 1, msg.given_up)
                cur = self.assigned[a]
                if msg.mission_id == cur.mission_id and msg.task_index == len(cur) - 1:
                    self.finished.add(a)
            elif isinstance(msg, m.MissionAck):
                self.acked[a] = max(self.acked[a], msg.mission_id)
            elif isinstance(msg, m.AgentAvailable):
                self.available.add(a)
                self.position[a] = np.asarray(msg.position[:2], dtype=np.float64)
                if (
                    self.dispatched
                    and self.acked[a] < self.assigned[a].mission_id
                    and now - self.last_sent[a] >= 0.5 * self.resend_s
                ):
                    self._send(a, now)  # its mission (or its ack) was lost: send it again
            elif isinstance(msg, m.ObjectFound):
                if paper:
                    self.acked[a] = max(self.acked[a], msg.mission_id)
                if self.target_estimate is None:
                    self.replan_object_found(a, msg.position, now)
                elif now - self.last_sent[a] >= self.resend_s:
                    self._send(a, now)
            elif (
                isinstance(msg, m.MissionRequest)
                and msg.mission_id < self.assigned[a].mission_id
                and now - self.last_sent[a] >= 0.5 * self.resend_s
            ):
                self._send(a, now)
            if back:
                self.take_back_agent(a, now)
        if not self.dispatched:
            self._dispatch_when_ready(now)
            if not self.dispatched:
                return
        for a in self.brief.agents:
            if a in self.lost:
                continue
            if self.replan_lost_agents and now - self.last_seen[a] > self.heartbeat_timeout_s:
                self.replan_lost_agent(a, now, "heartbeat timeout")
                continue
            if (
                self.acked[a] < self.assigned[a].mission_id
                and now - self.last_sent[a] >= self.resend_s
            ):
                self._send(a, now)

    # --- step 9 and beyond: re-planning ----------------------------------------------------
    def replan_object_found(self, finder: str, estimate, now: float) -> None:
        """Find Target re-plan (paper IV-B): finder shows, inspects, returns, lands; the others
        return home and land."""
        t0 = time.perf_counter()
        self.target_estimate = tuple(float(v) for v in estimate)
        self.finder = finder
        self.log(now, f"OBJECT_FOUND from {finder} at {np.round(estimate, 2).tolist()}: re-plan")
        for a in self.brief.agents:
            # An agent lost only by heartbeat timeout may be alive behind a lossy link: it gets
            # its way home too (re-sent once it is heard from again). Only a reported failure
            # is final.
            if a in self.reported_lost:
                continue
            tasks = find_target_replan_tasks(
                a == finder,
                self.target_estimate,
                self.brief.takeoff_point(a),
                self.brief,
                self.params,
            )
            self._assign(a, tasks, now, monitor=False)
        self.replan_cpu_s += time.perf_counter() - t0

    def replan_lost_agent(self, agent: str, now: float, why: str = "") -> None:
        """Beyond the paper: mark ``agent`` lost and give its unvisited points to the survivors
        (``strategy.reassign`` against their last reported positions)."""
        t0 = time.perf_counter()
        self.lost.add(agent)
        survivors = [a for a in self.brief.agents if a not in self.lost]
        rem_ids = [self.remaining_points(a) for a in survivors]
        # Never hand a survivor a point some survivor already owns (a point in two routes would
        # be duplicated again at every further alarm).
        owned = {p for r in rem_ids for p in r}
        lost_ids = [p for p in self.remaining_points(agent) if p not in owned]
        self.log(now, f"{agent} lost ({why}); {len(lost_ids)} unvisited points to hand over")
        if not lost_ids or not survivors or self.target_estimate is not None:
            return
        self.handed_over[agent].update(lost_ids)
        # A handed-over point is scanned in full from now on: the legs the plan counted on to
        # see it (or its neighbourhood) will not be flown.
        self.full_scan.update(lost_ids)
        pts = self.plan.mission_points
        new = self.strategy.reassign(
            pts[lost_ids],
            np.array([self.position[a] for a in survivors]),
            [pts[r].reshape(-1, 2) for r in rem_ids],
            self.ctx,
        )
        tree = cKDTree(pts)
        for a, old, route in zip(survivors, rem_ids, new):
            route = np.asarray(route, dtype=np.float64).reshape(-1, 2)
            ids = [int(i) for i in tree.query(route)[1]] if len(route) else []
            if ids == old:
                continue
            # A handed-over point is scanned: the legs that would have seen it are not flown.
            tasks = self._point_tasks(ids)
            self._assign(a, tasks, now, monitor=True)
            self.log(now, f"{a} re-planned with {len(ids)} points ({len(ids) - len(old)} new)")
        self.replan_cpu_s += time.perf_counter() - t0

    def _point_tasks(self, ids: list[int]) -> list[Task]:
        """Tasks for a re-planned route over mission points ``ids``, with the plan's scan choice
        per point (a full scan for every point ever handed over) and its scan deferral."""
        scan = [True if i in self.full_scan else s for i, s in zip(ids, self.plan.scan_items(ids))]
        return generate_tasks(
            self.plan.mission_points[ids].reshape(-1, 2),
            ids,
            self.brief,
            self.params,
            scan=scan,
            defer_scans=defers_scans(self.brief, self.params),
        )

    def take_back_agent(self, agent: str, now: float) -> None:
        """Beyond the paper: ``agent`` was timed out but is heard from again (a false alarm on a
        lossy link). It is live again, minus the points handed to others meanwhile, so no
        unvisited point has two owners (two drones on one point block each other)."""
        self.lost.discard(agent)
        self.log(now, f"{agent} heard from again: no longer lost")
        gone, self.handed_over[agent] = self.handed_over[agent], set()
        mine = self.remaining_points(agent)
        keep = [p for p in mine if p not in gone]
        if keep == mine or self.target_estimate is not None:
            return
        tasks = self._point_tasks(keep)
        self._assign(agent, tasks, now, monitor=True)
        self.log(now, f"{agent} keeps {len(keep)} points ({len(mine) - len(keep)} now elsewhere)")
