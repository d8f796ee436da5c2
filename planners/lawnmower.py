"""Lawnmower (boustrophedon) coverage: one vertical strip per drone, swept lane by lane.

The classic coverage baseline, beyond the paper: the zone is cut into ``N`` equal vertical strips,
assigned to the drones in order of their takeoff x; each strip is swept by vertical lanes
``sweep_spacing`` apart (chosen by the caller from the camera's range), alternating up and down.
Lanes are entered from the strip side and the zone end nearest the drone's takeoff point. Lane
end points that fall inside an inflated obstacle are pushed to the nearest free spot; the path
planner handles avoidance between waypoints.
"""

from __future__ import annotations

import math
import time

import numpy as np
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.geometry import as_points
from swarmzoo.planners.gmp_params import GmpParams
from swarmzoo.planners.gmp_plan import Plan, generate_mission, generate_tasks
from swarmzoo.planners.sampling import project_to_free


def lawnmower_routes(
    zone_size: tuple[float, float],
    depots: np.ndarray,
    obstacles: np.ndarray,
    sweep_spacing: float,
    margin: float,
) -> list[np.ndarray]:
    """Boustrophedon waypoints per drone.

    Args:
        zone_size: ``(W, H)``.
        depots: ``(N, 2)`` takeoff points; drone ``i`` gets the strip of rank ``i`` by x.
        obstacles: ``(M, 3)`` rows ``(x, y, r)``.
        sweep_spacing: distance between adjacent lanes (> 0).
        margin: clearance from walls and obstacle surfaces (drone radius plus margin).

    Returns:
        ``N`` arrays ``(L_i, 2)`` of waypoints, in the order of ``depots``.
    """
    w, h = (float(v) for v in zone_size)
    if not (w > 0 and h > 0):
        raise ValueError(f"zone_size: {zone_size!r}, expected positive (W, H)")
    dep = as_points(depots, "depots", "(N, 2) with N >= 1", min_rows=1)
    if not sweep_spacing > 0:
        raise ValueError(f"sweep_spacing: {sweep_spacing}, expected > 0")
    if not 0 <= margin < min(w, h) / 2:
        raise ValueError(f"margin: {margin}, expected 0 <= margin < min(W, H) / 2")
    n = len(dep)
    strip_w = w / n
    rank = np.argsort(dep[:, 0], kind="stable")  # rank[k] = drone with the k-th smallest x
    y_lo, y_hi = margin, h - margin
    routes: list[np.ndarray] = [np.zeros((0, 2))] * n
    for k, drone in enumerate(rank):
        x0 = k * strip_w
        n_lanes = max(1, math.ceil(strip_w / sweep_spacing - 1e-9))
        xs = x0 + (np.arange(n_lanes) + 0.5) * strip_w / n_lanes
        xs = np.clip(xs, margin, w - margin)
        if dep[drone, 0] > x0 + strip_w / 2:
            xs = xs[::-1]  # start with the lane nearest the takeoff point
        up = dep[drone, 1] <= h / 2
        wps = []
        for x in xs:
            ys = (y_lo, y_hi) if up else (y_hi, y_lo)
            wps += [(x, ys[0]), (x, ys[1])]
            up = not up
        routes[drone] = project_to_free(np.array(wps), obstacles, margin, (w, h), 0.0)
    return routes


def lawnmower_plan(brief: MissionBrief, params: GmpParams, sweep_spacing: float) -> Plan:
    """A `Plan` of boustrophedon sweeps: every lane end is a waypoint, flown without scans."""
    t0 = time.perf_counter()
    margin = brief.drone_radius_m + params.clearance_margin_m
    routes_xy = lawnmower_routes(
        brief.zone_size, brief.takeoff_points, brief.obstacles, sweep_spacing, margin
    )
    points = np.vstack([r.reshape(-1, 2) for r in routes_xy])
    bounds = np.cumsum([0] + [len(r) for r in routes_xy])
    routes = [np.arange(bounds[i], bounds[i + 1]) for i in range(len(routes_xy))]
    missions = {
        a: generate_mission(0, generate_tasks(points[r], r, brief, params, scan=False), brief)
        for a, r in zip(brief.agents, routes)
    }
    return Plan(
        np.zeros((0, 2)),
        np.zeros(0, dtype=np.intp),
        points,
        routes,
        missions,
        time.perf_counter() - t0,
        scan=(False,) * len(points),
    )
