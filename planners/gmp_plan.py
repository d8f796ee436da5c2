"""The Global Mission Planner's planning steps (paper III-B): from a high-level mission to one
mission per UAV, before anything is sent.

Each step of the paper is a function of its own, under the paper's name:

1. `sample_mission_zone` ("Sample the Mission Zone") — random points over the zone (by default
   not near obstacles; ``GmpParams(sampling="paper")`` is the paper's whole-zone sampling);
2. `cluster_mission_zone` — k-means until convergence: Eq. 1 (assignment step), Eq. 2 (update
   step), Eq. 3 (the objective; converged when assignments no longer change); the clusters are
   a Voronoi partition of the zone;
3. `generate_mission_points` ("Generate the mission points") — the cluster centroids, moved out
   of inflated obstacles (our obstacle layouts are random; the paper's never put a centroid in
   one);
4. `distribute_mission_points` ("Distribution of the points") — each point to the UAV with the
   nearest takeoff point, Eq. 4;
5. `arrange_mission_points` ("Arrangement of mission points based on the progressive euclidean
   distances") — a nearest-neighbour chain from the takeoff point (the evident intent of the
   paper's pseudo-code, see the function);
6. `generate_tasks` ("Generate task for each UAV") — Takeoff, Hover, [MoveToPoint, TurnInYaw
   360°]*, Land, for Find Target and Explore alike (paper IV-B);
7. `generate_mission` ("Generate the Mission") — the ordered task list, its id and the events
   its AMP monitors.

`plan_mission` runs steps 1-7; steps 4-5 go through a `RouteStrategy`, whose default
`PaperStrategy` is exactly step 4 then step 5 (the stronger planners swap in other strategies).
Step 8 (dispatch) and step 9 (re-planning) are the online part, ``swarmzoo.planners.gmp``;
`find_target_replan_tasks` here is the task list step 9 sends (paper IV-B). The knobs of every
step are `GmpParams` (`swarmzoo.planners.gmp_params`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners import sampling
from swarmzoo.planners.allocation import assign_nearest
from swarmzoo.planners.gmp_params import SAMPLINGS, GmpParams
from swarmzoo.planners.ordering import order_progressive_nearest
from swarmzoo.planners.routing_api import RouteContext, RouteStrategy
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

#: The default knobs of the steps that take ``params`` (frozen, so one shared instance).
_DEFAULTS = GmpParams()


# --- the paper's steps -----------------------------------------------------------------------
def sample_mission_zone(
    brief: MissionBrief,
    n_samples: int,
    rng: np.random.Generator,
    clearance: float = 0.0,
    mode: str = "free",
) -> np.ndarray:
    """Step 1: ``n_samples`` random points over the Mission Zone: outside inflated obstacles
    (``mode="free"``) or uniform over the whole zone, obstacles ignored (``mode="paper"``)."""
    if mode not in SAMPLINGS:
        raise ValueError(f"sample_mission_zone: mode must be one of {SAMPLINGS}, got {mode!r}")
    if mode == "paper":
        return sampling.sample_zone(brief.zone_size, n_samples, rng)
    return sampling.sample_zone(brief.zone_size, n_samples, rng, brief.obstacles, clearance)


def cluster_mission_zone(
    samples: np.ndarray, k: int, rng: np.random.Generator, max_iter: int = 100
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2: k-means (Eq. 1-3) into ``k`` clusters: ``(centroids (k, 2), labels (S,))``."""
    return sampling.kmeans(samples, k, rng, max_iter=max_iter)


def generate_mission_points(
    centroids: np.ndarray, brief: MissionBrief, clearance: float
) -> np.ndarray:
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
        pts[bad] = sampling.project_to_free(
            pts[bad], obs, clearance, brief.zone_size, brief.drone_radius_m
        )
        return pts
    # Many obstacles: project each bad point against its neighbourhood only, and keep the
    # result when it is free of *all* obstacles (else fall back to the full map).
    tree = cKDTree(obs[:, :2])
    reach = 4.0 * (float(obs[:, 2].max()) + gap)
    for i in np.flatnonzero(bad):
        local = obs[tree.query_ball_point(pts[i], reach)]
        q = sampling.project_to_free(
            pts[i : i + 1], local, clearance, brief.zone_size, brief.drone_radius_m
        )[0]
        idx = tree.query_ball_point(q, float(obs[:, 2].max()) + gap)
        if idx and np.any(np.hypot(*(obs[idx, :2] - q).T) < obs[idx, 2] + gap - 1e-9):
            q = sampling.project_to_free(
                pts[i : i + 1], obs, clearance, brief.zone_size, brief.drone_radius_m
            )[0]
        pts[i] = q
    return pts


def distribute_mission_points(points: np.ndarray, depots: np.ndarray) -> np.ndarray:
    """Step 4 (Eq. 4): label of each mission point = index of the nearest takeoff point."""
    return assign_nearest(points, depots)


def arrange_mission_points(
    points: np.ndarray, labels: np.ndarray, depots: np.ndarray
) -> list[np.ndarray]:
    """Step 5: each UAV's points as a progressive-nearest chain from its takeoff point.

    The paper's pseudo-code, read literally, takes ``d_z`` for ``z`` starting at ``j`` itself, so
    the minimum is the point's distance to itself and the swap does nothing. We implement its
    evident intent, "progressive euclidean distances along the path": a nearest-neighbour chain
    (from the takeoff point to the nearest point, then to the nearest unvisited one from there,
    and so on; ties to the lower index), `order_progressive_nearest`.
    """
    routes = []
    for i, depot in enumerate(np.asarray(depots, dtype=np.float64)):
        members = np.flatnonzero(np.asarray(labels) == i)
        order = order_progressive_nearest(points[members], depot) if len(members) else []
        routes.append(members[np.asarray(order, dtype=np.intp)])
    return routes


def generate_tasks(
    route_points: np.ndarray,
    point_ids: np.ndarray,
    brief: MissionBrief,
    params: GmpParams = _DEFAULTS,
    scan=True,
    takeoff: bool = True,
    defer_scans: bool = False,
) -> list[Task]:
    """Step 6: the task list for one UAV's ordered points.

    Find Target and Explore share it (paper IV-B): Takeoff, Hover, then per point MoveToPoint and
    a 360° TurnInYaw in ``scan_steps`` angular steps, and Land at the last point. (After a Find
    Target detection the re-plan sends everyone home; see `find_target_replan_tasks`.)
    ``scan`` is one bool for every point, or one item per point: a bool (full turn or none) or
    a ready `TurnInYaw` (beyond the paper: points flown through, or given a targeted look, see
    `swarmzoo.planners.scan_selection`).

    ``defer_scans`` (beyond the paper, for searches): fly through every point first, then make
    the scans on the way back, last point first. A scan sees less new ground per second than
    flying over unseen ground does, so under a uniform prior on the target the outbound sweep
    finds it sooner on average; the way back is flown anyway (every drone returns home). A
    point's id is reported with its scan, so the GMP counts it visited only once scanned.
    """
    pts = np.asarray(route_points, dtype=np.float64).reshape(-1, 2)
    ids = list(np.asarray(point_ids).reshape(-1))
    if len(ids) != len(pts):
        raise ValueError(f"generate_tasks: {len(ids)} point ids for {len(pts)} points")
    if isinstance(scan, (bool, np.bool_)):
        items = [bool(scan)] * len(pts)
    elif isinstance(scan, (list, tuple, np.ndarray)):
        items = list(scan)
    else:
        items = None
    if (
        items is None
        or len(items) != len(pts)
        or not all(isinstance(x, (bool, np.bool_, TurnInYaw)) for x in items)
    ):
        raise ValueError(
            f"generate_tasks: scan must be a bool or {len(pts)} items (bool or "
            f"TurnInYaw), one per point; got {scan!r}"
        )
    items = [bool(x) if isinstance(x, (bool, np.bool_)) else x for x in items]
    alt = brief.cruise_altitude_m
    tasks: list[Task] = [Takeoff(alt), Hover(params.hover_s)] if takeoff else []

    def scan_task(sc) -> Task:
        return (
            sc
            if isinstance(sc, TurnInYaw)
            else TurnInYaw(2.0 * math.pi, params.scan_steps, params.scan_dwell_s)
        )

    later = []
    for p, pid, sc in zip(pts, ids, items):
        xyz = (float(p[0]), float(p[1]), alt)
        if defer_scans and sc is not False:
            tasks.append(MoveToPoint(xyz, -1))
            later.append((xyz, int(pid), sc))
            continue
        tasks.append(MoveToPoint(xyz, int(pid)))
        if sc is not False:
            tasks.append(scan_task(sc))
    for xyz, pid, sc in reversed(later):
        tasks += [MoveToPoint(xyz, pid), scan_task(sc)]
    tasks.append(Land())
    return tasks


def find_target_replan_tasks(
    finder: bool, target_estimate, home, brief: MissionBrief, params: GmpParams = _DEFAULTS
) -> list[Task]:
    """Step 9's tasks (paper IV-B): the finder shows it found the target, inspects it, flies
    home and lands; every other UAV flies home and lands (taking off first if it had landed)."""
    alt = brief.cruise_altitude_m
    home = (float(home[0]), float(home[1]))
    if finder:
        return [
            Show(params.show_height_m),
            Inspect(tuple(target_estimate), params.inspect_s),
            ReturnHome(home, alt),
            Land(),
        ]
    return [Takeoff(alt), ReturnHome(home, alt), Land()]


def generate_mission(
    mission_id: int, tasks: list[Task], brief: MissionBrief, monitor: bool = True
) -> Mission:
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
    #: Per mission point: True (full 360° scan), False (flown through) or a targeted
    #: `TurnInYaw`; None = every point gets the full scan (the paper).
    scan: tuple | None = None

    def scan_items(self, ids) -> list:
        """The `generate_tasks` scan items of the mission points ``ids``."""
        ids = [int(i) for i in np.asarray(ids, dtype=np.intp).reshape(-1)]
        if self.scan is None:
            return [True] * len(ids)
        return [self.scan[i] for i in ids]


def route_context(brief: MissionBrief, params: GmpParams, seed: int) -> RouteContext:
    """Cost model for strategies: cruise speed, scan time = 360° at max yaw rate + overhead."""
    scan = 2.0 * math.pi / brief.max_yaw_rate_rps + params.scan_steps * (params.scan_dwell_s + 0.3)
    return RouteContext(brief.max_speed_mps * params.cruise_speed_frac, scan, seed)


def defers_scans(brief: MissionBrief, params: GmpParams) -> bool:
    """Scans go on the way back (``generate_tasks(defer_scans=True)``): coverage-selected
    scans on a search (Find Target)."""
    return params.scan_selection == "coverage" and brief.mission == "find_target"


def select_scan_items(
    brief: MissionBrief,
    points: np.ndarray,
    routes: list[np.ndarray],
    params: GmpParams,
    clearance: float,
) -> tuple:
    """Beyond the paper: per point, fly through (False), a full scan (True) or a targeted look
    (a `TurnInYaw` with ``start_yaw_rad``), chosen by `swarmzoo.planners.scan_selection`."""
    from swarmzoo.planners.paths import PathPlanner
    from swarmzoo.planners.scan_selection import select_scans

    planner = PathPlanner(brief.obstacles, brief.zone_size, clearance)
    c = select_scans(brief, points, routes, planner, min_gain_frac=params.scan_min_gain_frac)
    items: list = []
    for do, y0, sw in zip(c.scan, c.start_yaw, c.sweep):
        if not do:
            items.append(False)
        elif math.isnan(y0):
            items.append(True)
        else:
            items.append(TurnInYaw(float(sw), 1, params.scan_dwell_s, float(y0)))
    return tuple(items)


def plan_mission(
    brief: MissionBrief,
    strategy: RouteStrategy,
    rng: np.random.Generator,
    params: GmpParams = _DEFAULTS,
    seed: int = 0,
) -> Plan:
    """Steps 1-7 in order, timed; mission ids start at 0.

    Raises:
        ValueError: the brief has no agents or ``n_mission_points`` < 1.
    """
    if brief.n_agents < 1:
        raise ValueError("plan_mission: brief.agents is empty; the GMP needs at least one UAV")
    k = brief.n_mission_points
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueError(f"plan_mission: brief.n_mission_points must be an integer >= 1, got {k!r}")
    t0 = time.perf_counter()
    tm: dict[str, float] = {}

    def lap(name: str, t: float) -> float:
        now = time.perf_counter()
        tm[name] = now - t
        return now

    k = int(brief.n_mission_points)
    clearance = brief.drone_radius_m + params.clearance_margin_m
    n_samples = int(
        np.clip(
            params.samples_per_point * k,
            params.min_samples,
            max(params.max_samples, params.min_samples),
        )
    )
    t = t0
    samples = sample_mission_zone(brief, n_samples, rng, clearance, params.sampling)
    t = lap("sample", t)
    centroids, labels = cluster_mission_zone(samples, k, rng, params.kmeans_max_iter)
    t = lap("kmeans", t)
    points = generate_mission_points(centroids, brief, clearance)
    t = lap("mission_points", t)
    routes = strategy.plan_routes(points, brief.takeoff_points, route_context(brief, params, seed))
    routes = [np.asarray(r, dtype=np.intp) for r in routes]
    t = lap("routes", t)
    scan: tuple = (True,) * len(points)
    if params.scan_selection == "coverage":
        scan = select_scan_items(brief, points, routes, params, clearance)
        t = lap("scan_selection", t)
    missions = {}
    for agent, route in zip(brief.agents, routes):
        tasks = generate_tasks(
            points[route],
            route,
            brief,
            params,
            scan=[scan[i] for i in route],
            defer_scans=defers_scans(brief, params),
        )
        missions[agent] = generate_mission(0, tasks, brief)
    lap("missions", t)
    return Plan(samples, labels, points, routes, missions, time.perf_counter() - t0, tm, scan)
