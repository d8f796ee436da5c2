"""The Global Mission Planner (paper III-B): from a high-level mission to one mission per UAV.

Each step of the paper is a function of its own, under the paper's name:

1. `sample_mission_zone` — random points over the Mission Zone;
2. `cluster_mission_zone` — k-means until convergence (Eq. 1 assignment, Eq. 2 update, Eq. 3
   objective), a Voronoi partition of the zone;
3. `generate_mission_points` — the cluster centroids (moved out of inflated obstacles: our
   obstacle layouts are random, the paper's zones never put a centroid in one);
4. `distribute_mission_points` — each point to the nearest UAV's takeoff point (Eq. 4);
5. `arrange_mission_points` — progressive nearest distance from the takeoff point (see
   ``swarmzoo.planners.ordering`` on the pseudo-code);
6. `generate_tasks` — per mission kind: Takeoff, Hover, [MoveToPoint, TurnInYaw 360°]*, Land;
7. `generate_mission` — the ordered task list with its id and monitored events;
8. `GlobalMissionPlanner.send_missions` — dispatch through the channel;
9. `GlobalMissionPlanner.replan_object_found` — Find Target re-plan (paper IV-B).

Steps 4-5 are the pluggable part: `GlobalMissionPlanner` calls ``strategy.plan_routes``; the
default `PaperStrategy` is exactly steps 4 then 5. Beyond the paper (``replan_lost_agents``):
`GlobalMissionPlanner.replan_lost_agent` hands a lost agent's unvisited points to the survivors.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners import messages as m
from swarmzoo.planners import sampling
from swarmzoo.planners.allocation import assign_nearest
from swarmzoo.planners.messages import GMP_ADDRESS, MissionAssigned
from swarmzoo.planners.ordering import order_progressive_nearest
from swarmzoo.planners.routing_api import RouteContext, RouteStrategy
from swarmzoo.planners.strategies import PaperStrategy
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


@dataclass(frozen=True)
class GmpParams:
    """Knobs of the plan. ``clearance_margin_m`` is added to the drone radius for paths and
    mission points; the sample count is S = clip(K * samples_per_point, min_samples, max_samples)
    (the cap keeps k-means on 10,000 clusters within the planning-time budget)."""

    samples_per_point: int = 20
    min_samples: int = 400
    max_samples: int = 100_000
    kmeans_max_iter: int = 100
    clearance_margin_m: float = 0.2
    hover_s: float = 0.5
    scan_steps: int = 4
    scan_dwell_s: float = 0.0
    show_height_m: float = 0.4
    inspect_s: float = 2.0
    cruise_speed_frac: float = 1.0


# --- the paper's steps -----------------------------------------------------------------------
def sample_mission_zone(brief: MissionBrief, n_samples: int, rng: np.random.Generator,
                        clearance: float = 0.0) -> np.ndarray:
    """Step 1: ``n_samples`` random points over the Mission Zone (outside inflated obstacles)."""
    return sampling.sample_zone(brief.zone_size, n_samples, rng, brief.obstacles, clearance)


def cluster_mission_zone(samples: np.ndarray, k: int, rng: np.random.Generator,
                         max_iter: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Step 2: k-means (Eq. 1-3) into ``k`` clusters: ``(centroids (k, 2), labels (S,))``."""
    return sampling.kmeans(samples, k, rng, max_iter=max_iter)


def generate_mission_points(centroids: np.ndarray, brief: MissionBrief,
                            clearance: float) -> np.ndarray:
    """Step 3: the centroids are the mission points, moved out of inflated obstacles/walls.

    Only the centroids that violate the clearance (found with a k-d tree) are handed to
    ``sampling.project_to_free``; on a 10,000-point plan that is a handful, not all of them.
    """
    pts = np.array(centroids, dtype=np.float64)
    gap = max(float(clearance), float(brief.drone_radius_m))
    w, h = brief.zone_size
    bad = np.any(pts < gap, axis=1) | (pts[:, 0] > w - gap) | (pts[:, 1] > h - gap)
    obs = brief.obstacles
    if len(obs) and len(pts):
        near = cKDTree(obs[:, :2]).query_ball_point(pts, float(obs[:, 2].max()) + gap)
        for i, idx in enumerate(near):
            if idx and not bad[i]:
                d = np.hypot(*(obs[idx, :2] - pts[i]).T)
                bad[i] = bool(np.any(d < obs[idx, 2] + gap))
    if not bad.any():
        return pts
    if len(obs) <= 64:
        pts[bad] = sampling.project_to_free(pts[bad], obs, clearance, brief.zone_size,
                                            brief.drone_radius_m)
        return pts
    # Many obstacles: project each bad point against its neighbourhood only, and keep the
    # result when it is free of *all* obstacles (else fall back to the full map).
    tree = cKDTree(obs[:, :2])
    reach = 4.0 * (float(obs[:, 2].max()) + gap)
    for i in np.flatnonzero(bad):
        local = obs[tree.query_ball_point(pts[i], reach)]
        q = sampling.project_to_free(pts[i:i + 1], local, clearance, brief.zone_size,
                                     brief.drone_radius_m)[0]
        idx = tree.query_ball_point(q, float(obs[:, 2].max()) + gap)
        if idx and np.any(np.hypot(*(obs[idx, :2] - q).T) < obs[idx, 2] + gap - 1e-9):
            q = sampling.project_to_free(pts[i:i + 1], obs, clearance, brief.zone_size,
                                         brief.drone_radius_m)[0]
        pts[i] = q
    return pts


def distribute_mission_points(points: np.ndarray, depots: np.ndarray) -> np.ndarray:
    """Step 4 (Eq. 4): label of each mission point = index of the nearest takeoff point."""
    return assign_nearest(points, depots)


def arrange_mission_points(points: np.ndarray, labels: np.ndarray,
                           depots: np.ndarray) -> list[np.ndarray]:
    """Step 5: each UAV's points as a progressive-nearest chain from its takeoff point."""
    routes = []
    for i, depot in enumerate(np.asarray(depots, dtype=np.float64)):
        members = np.flatnonzero(np.asarray(labels) == i)
        order = order_progressive_nearest(points[members], depot) if len(members) else []
        routes.append(members[np.asarray(order, dtype=np.intp)])
    return routes


def generate_tasks(route_points: np.ndarray, point_ids: np.ndarray, brief: MissionBrief,
                   params: GmpParams = GmpParams(), scan: bool = True,
                   takeoff: bool = True) -> list[Task]:
    """Step 6: the task list for one UAV's ordered points.

    Find Target and Explore share it (paper IV-B): Takeoff, Hover, then per point MoveToPoint and
    a 360° TurnInYaw in ``scan_steps`` angular steps, and Land at the last point. (After a Find
    Target detection the re-plan sends everyone home; see `find_target_replan_tasks`.)
    """
    alt = brief.cruise_altitude_m
    tasks: list[Task] = [Takeoff(alt), Hover(params.hover_s)] if takeoff else []
    for p, pid in zip(np.asarray(route_points, dtype=np.float64), point_ids):
        tasks.append(MoveToPoint((float(p[0]), float(p[1]), alt), int(pid)))
        if scan:
            tasks.append(TurnInYaw(2.0 * math.pi, params.scan_steps, params.scan_dwell_s))
    tasks.append(Land())
    return tasks


def find_target_replan_tasks(finder: bool, target_estimate, home, brief: MissionBrief,
                             params: GmpParams = GmpParams()) -> list[Task]:
    """Step 9's tasks (paper IV-B): the finder shows it found the target, inspects it, flies
    home and lands; every other UAV flies home and lands (taking off first if it had landed)."""
    alt = brief.cruise_altitude_m
    home = (float(home[0]), float(home[1]))
    if finder:
        return [Show(params.show_height_m), Inspect(tuple(target_estimate), params.inspect_s),
                ReturnHome(home, alt), Land()]
    return [Takeoff(alt), ReturnHome(home, alt), Land()]


def generate_mission(mission_id: int, tasks: list[Task], brief: MissionBrief,
                     monitor: bool = True) -> Mission:
    """Step 7: a mission = ordered tasks; Find Target missions monitor target detection."""
    events = {"target_detected"} if (monitor and brief.mission == "find_target") else set()
    return Mission(mission_id, tuple(tasks), frozenset(events))


@dataclass
class Plan:
    """Everything one GMP plan produced (for dispatch, debugging and plots)."""

    samples: np.ndarray
    labels: np.ndarray
    mission_points: np.ndarray
    routes: list[np.ndarray]
    missions: dict[str, Mission]
    cpu_s: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)


def route_context(brief: MissionBrief, params: GmpParams, seed: int) -> RouteContext:
    """Cost model for strategies: cruise speed, scan time = 360° at max yaw rate + overhead."""
    scan = 2.0 * math.pi / brief.max_yaw_rate_rps + params.scan_steps * (params.scan_dwell_s + 0.3)
    return RouteContext(brief.max_speed_mps * params.cruise_speed_frac, scan, seed)


def plan_mission(brief: MissionBrief, strategy: RouteStrategy, rng: np.random.Generator,
                 params: GmpParams = GmpParams(), seed: int = 0) -> Plan:
    """Steps 1-7 in order, timed; mission ids start at 0."""
    t0 = time.perf_counter()
    tm: dict[str, float] = {}

    def lap(name: str, t: float) -> float:
        now = time.perf_counter()
        tm[name] = now - t
        return now

    k = int(brief.n_mission_points)
    clearance = brief.drone_radius_m + params.clearance_margin_m
    n_samples = int(np.clip(params.samples_per_point * k, params.min_samples,
                            max(params.max_samples, params.min_samples)))
    t = t0
    samples = sample_mission_zone(brief, n_samples, rng, clearance)
    t = lap("sample", t)
    centroids, labels = cluster_mission_zone(samples, k, rng, params.kmeans_max_iter)
    t = lap("kmeans", t)
    points = generate_mission_points(centroids, brief, clearance)
    t = lap("mission_points", t)
    routes = strategy.plan_routes(points, brief.takeoff_points, route_context(brief, params, seed))
    t = lap("routes", t)
    missions = {}
    for agent, route in zip(brief.agents, routes):
        tasks = generate_tasks(points[route], route, brief, params)
        missions[agent] = generate_mission(0, tasks, brief)
    lap("missions", t)
    return Plan(samples, labels, points, [np.asarray(r, dtype=np.intp) for r in routes],
                missions, time.perf_counter() - t0, tm)


class GlobalMissionPlanner:
    """The online GMP: plans, dispatches, keeps missions acknowledged, re-plans on events.

    Args:
        brief: the mission brief.
        channel: the GMP <-> AMP channel (`GMP_ADDRESS` is the GMP's address).
        strategy: allocation + ordering (steps 4-5); default `PaperStrategy`.
        seed: seeds sampling and k-means (and the strategy's context).
        params: plan knobs.
        replan_lost_agents: beyond the paper: re-assign a lost agent's unvisited points.
        heartbeat_timeout_s: silence after which an agent counts as lost (with re-planning on).
            Heartbeats come every 0.5 s, so at 30 % loss a false alarm needs 10 losses in a row
            (p ~ 6e-6); an agent heard from again after a timeout is taken back (its old points
            stay with their new owners: visited twice, never missed).
        resend_s: a mission not yet confirmed by a heartbeat is re-sent this often.
        plan: a ready-made `Plan` (e.g. lawnmower sweeps) instead of steps 1-7.
    """

    def __init__(self, brief: MissionBrief, channel, strategy: RouteStrategy | None = None,
                 seed: int = 0, params: GmpParams | None = None,
                 replan_lost_agents: bool = False, heartbeat_timeout_s: float = 5.0,
                 resend_s: float = 1.0, plan: Plan | None = None) -> None:
        self.brief, self.channel = brief, channel
        self.strategy = strategy if strategy is not None else PaperStrategy()
        self.params = params or GmpParams()
        self.seed = int(seed)
        self.replan_lost_agents = bool(replan_lost_agents)
        self.heartbeat_timeout_s, self.resend_s = float(heartbeat_timeout_s), float(resend_s)
        self.ctx = route_context(brief, self.params, self.seed)
        self.plan = plan if plan is not None else plan_mission(
            brief, self.strategy, np.random.default_rng(self.seed), self.params, self.seed)
        self.assigned: dict[str, Mission] = dict(self.plan.missions)
        self.history: dict[str, dict[int, Mission]] = {
            a: {m.mission_id: m} for a, m in self.assigned.items()}
        self.acked: dict[str, int] = {a: -1 for a in brief.agents}
        self.last_sent: dict[str, float] = {a: -math.inf for a in brief.agents}
        self.last_seen: dict[str, float] = {a: 0.0 for a in brief.agents}
        self.position: dict[str, np.ndarray] = {
            a: np.asarray(brief.takeoff_point(a), dtype=np.float64) for a in brief.agents}
        self.visited: set[int] = set()
        self.lost: set[str] = set()
        self.reported_lost: set[str] = set()
        self.finished: set[str] = set()
        self.target_estimate: tuple[float, float, float] | None = None
        self.finder: str | None = None
        self.events: list[tuple[float, str]] = []
        self.replan_cpu_s = 0.0

    def log(self, now: float, text: str) -> None:
        self.events.append((round(now, 3), f"gmp: {text}"))

    # --- step 8: dispatch ------------------------------------------------------------------
    def _send(self, agent: str, now: float) -> None:
        self.channel.send(MissionAssigned(GMP_ADDRESS, agent, now, self.assigned[agent]), now)
        self.last_sent[agent] = now

    def send_missions(self, now: float) -> None:
        """Send every agent its mission (re-sent later until a heartbeat confirms it)."""
        for agent in self.brief.agents:
            if agent not in self.lost:
                self._send(agent, now)
        self.log(now, f"missions sent to {len(self.brief.agents) - len(self.lost)} agents")

    def _assign(self, agent: str, tasks: list[Task], now: float, monitor: bool) -> None:
        mid = self.assigned[agent].mission_id + 1
        self.assigned[agent] = generate_mission(mid, tasks, self.brief, monitor)
        self.history[agent][mid] = self.assigned[agent]
        self.finished.discard(agent)
        self._send(agent, now)

    # --- monitoring ------------------------------------------------------------------------
    def _visited_in(self, mission: Mission, tasks_done: int) -> list[int]:
        """Points whose MoveToPoint and following scan are both done."""
        out = []
        for i, t in enumerate(mission.tasks):
            if isinstance(t, MoveToPoint) and t.point_id >= 0:
                scanned = i + 1 < len(mission) and isinstance(mission.tasks[i + 1], TurnInYaw)
                if tasks_done >= i + (2 if scanned else 1):
                    out.append(t.point_id)
        return out

    def remaining_points(self, agent: str) -> list[int]:
        """Ids of the agent's assigned mission points not yet visited (in route order)."""
        return [p for p in self.assigned[agent].point_ids() if p not in self.visited]

    def step(self, now: float) -> None:
        """Process incoming messages, re-send unconfirmed missions, detect lost agents."""
        for msg in self.channel.receive(m.GMP_ADDRESS, now):
            a = msg.src
            if isinstance(msg, m.AgentLost):
                if self.replan_lost_agents and msg.agent in self.assigned:
                    self.reported_lost.add(msg.agent)
                    if msg.agent not in self.lost:
                        self.replan_lost_agent(msg.agent, now, "reported lost")
                continue
            if a not in self.assigned:
                continue
            if a in self.lost and a not in self.reported_lost:
                self.lost.discard(a)
                self.log(now, f"{a} heard from again: no longer lost")
            self.last_seen[a] = max(self.last_seen[a], msg.time_s)
            if isinstance(msg, m.Heartbeat):
                self.position[a] = np.asarray(msg.position[:2], dtype=np.float64)
                self.acked[a] = max(self.acked[a], msg.mission_id)
                mission = self.history[a].get(msg.mission_id)
                if mission is not None:
                    self.visited.update(self._visited_in(mission, msg.tasks_done))
                if msg.finished and msg.mission_id == self.assigned[a].mission_id:
                    self.finished.add(a)
            elif isinstance(msg, m.TaskCompleted):
                mission = self.history[a].get(msg.mission_id)
                if mission is not None:
                    self.visited.update(self._visited_in(mission, msg.task_index + 1))
            elif isinstance(msg, m.ObjectFound):
                if self.target_estimate is None:
                    self.replan_object_found(a, msg.position, now)
                elif now - self.last_sent[a] >= self.resend_s:
                    self._send(a, now)
            elif isinstance(msg, m.MissionRequest):
                if msg.mission_id < self.assigned[a].mission_id and \
                        now - self.last_sent[a] >= 0.5 * self.resend_s:
                    self._send(a, now)
        for a in self.brief.agents:
            if a in self.lost:
                continue
            if self.replan_lost_agents and now - self.last_seen[a] > self.heartbeat_timeout_s:
                self.replan_lost_agent(a, now, "heartbeat timeout")
                continue
            if self.acked[a] < self.assigned[a].mission_id and \
                    now - self.last_sent[a] >= self.resend_s:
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
            if a in self.lost:
                continue
            tasks = find_target_replan_tasks(a == finder, self.target_estimate,
                                             self.brief.takeoff_point(a), self.brief, self.params)
            self._assign(a, tasks, now, monitor=False)
        self.replan_cpu_s += time.perf_counter() - t0

    def replan_lost_agent(self, agent: str, now: float, why: str = "") -> None:
        """Beyond the paper: mark ``agent`` lost and give its unvisited points to the survivors
        (``strategy.reassign`` against their last reported positions)."""
        t0 = time.perf_counter()
        self.lost.add(agent)
        lost_ids = self.remaining_points(agent)
        self.log(now, f"{agent} lost ({why}); {len(lost_ids)} unvisited points")
        survivors = [a for a in self.brief.agents if a not in self.lost]
        if not lost_ids or not survivors or self.target_estimate is not None:
            return
        pts = self.plan.mission_points
        rem_ids = [self.remaining_points(a) for a in survivors]
        new = self.strategy.reassign(pts[lost_ids], np.array([self.position[a] for a in survivors]),
                                     [pts[r].reshape(-1, 2) for r in rem_ids], self.ctx)
        tree = cKDTree(pts)
        for a, old, route in zip(survivors, rem_ids, new):
            route = np.asarray(route, dtype=np.float64).reshape(-1, 2)
            ids = [int(i) for i in tree.query(route)[1]] if len(route) else []
            if ids == old:
                continue
            tasks = generate_tasks(pts[ids].reshape(-1, 2), ids, self.brief, self.params)
            self._assign(a, tasks, now, monitor=True)
            self.log(now, f"{a} re-planned with {len(ids)} points ({len(ids) - len(old)} new)")
        self.replan_cpu_s += time.perf_counter() - t0
