"""Planning-speed benchmark of the GMP: a full plan (steps 1-7, ``swarmzoo.planners.gmp_plan``).

A "full plan" is everything the GMP does before dispatch: sample the Mission Zone, k-means,
mission points (projected out of obstacles), distribute (Eq. 4) and arrange (progressive
nearest) through `PaperStrategy`, task generation and mission assembly. Two sizes, each timed as
the median of several runs on freshly built (but identical) inputs:

* ``small``: 6 UAVs, 100 mission points, 20 x 30 m zone, 12 obstacles (target < 20 ms);
* ``large``: 1,000 UAVs, 10,000 mission points, 400 x 400 m zone (16 m^2 per point, as the
  scenarios), 1,000 obstacles, takeoff points in four rows along the bottom (target < 5 s).
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np
from swarmzoo.envs.brief import CameraModel, MissionBrief
from swarmzoo.envs.observation_layout import ObsLayout
from swarmzoo.planners.gmp_params import GmpParams
from swarmzoo.planners.gmp_plan import plan_mission
from swarmzoo.planners.strategies import PaperStrategy

TARGETS_S = {"small": 0.020, "large": 5.0}


def bench_brief(
    n_agents: int, n_points: int, zone: tuple[float, float], n_obstacles: int, seed: int = 0
) -> MissionBrief:
    """A synthetic Explore brief: takeoff rows along the bottom, random r = 0.2 m obstacles kept
    clear of the takeoff rows."""
    rng = np.random.default_rng(seed)
    w, h = zone
    rows = max(1, math.ceil(n_agents / max(1, int((w - 1.0) / 1.5))))
    per_row = math.ceil(n_agents / rows)
    xs = np.linspace(0.75, w - 0.75, per_row)
    takeoff = np.array([[xs[i % per_row], 0.75 + 1.5 * (i // per_row)] for i in range(n_agents)])
    y_min = 0.75 + 1.5 * rows + 0.5
    obs = np.column_stack(
        [
            rng.uniform(0.5, w - 0.5, n_obstacles),
            rng.uniform(y_min, h - 0.5, n_obstacles),
            np.full(n_obstacles, 0.2),
        ]
    )
    return MissionBrief(
        mission="explore",
        zone_size=(float(w), float(h)),
        agents=tuple(f"uav_{i}" for i in range(n_agents)),
        takeoff_points=takeoff,
        obstacles=obs,
        cruise_altitude_m=1.3,
        camera=CameraModel(),
        dt=0.1,
        max_steps=6000,
        drone_radius_m=0.3,
        max_speed_mps=1.0,
        max_vz_mps=0.7,
        max_yaw_rate_rps=math.pi / 2,
        max_accel_mps2=2.0,
        home_radius_m=0.5,
        coverage_goal=0.95,
        n_mission_points=n_points,
        obs_layout=ObsLayout(16, 3),
    )


SIZES: dict[str, dict[str, Any]] = {
    "small": {"n_agents": 6, "n_points": 100, "zone": (20.0, 30.0), "n_obstacles": 12},
    "large": {"n_agents": 1000, "n_points": 10_000, "zone": (400.0, 400.0), "n_obstacles": 1000},
}


def time_plan(
    brief: MissionBrief, repeats: int, seed: int = 0, params: GmpParams | None = None
) -> dict[str, Any]:
    """Median wall time of `plan_mission` over ``repeats`` runs (same seed each run)."""
    totals, steps = [], []
    plan = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = plan_mission(
            brief, PaperStrategy(), np.random.default_rng(seed), params or GmpParams(), seed
        )
        totals.append(time.perf_counter() - t0)
        steps.append(plan.timings)
    step_med = {k: statistics.median(s[k] for s in steps) for k in steps[0]}
    return {
        "median_s": statistics.median(totals),
        "min_s": min(totals),
        "runs": repeats,
        "steps_s": step_med,
        "n_samples": len(plan.samples),
        "n_points": len(plan.mission_points),
        "n_agents": brief.n_agents,
    }


def run_planner_bench(
    repeats_small: int = 21, repeats_large: int = 3, sizes: tuple[str, ...] = ("small", "large")
) -> dict[str, Any]:
    """Time the given sizes; each entry has ``median_s``, ``target_s`` and ``ok``."""
    unknown = set(sizes) - set(SIZES)
    if unknown:
        raise ValueError(f"sizes: unknown {sorted(unknown)}; allowed {sorted(SIZES)}")
    out: dict[str, Any] = {}
    for name, reps in (("small", repeats_small), ("large", repeats_large)):
        if name not in sizes:
            continue
        brief = bench_brief(**SIZES[name])
        plan_mission(brief, PaperStrategy(), np.random.default_rng(0))  # warm caches/imports
        r = time_plan(brief, reps)
        r["target_s"] = TARGETS_S[name]
        r["ok"] = bool(r["median_s"] < TARGETS_S[name])
        out[name] = r
    return out


def format_planner_bench(result: dict[str, Any]) -> str:
    """A short table of the bench result."""
    lines = [
        "GMP full plan (sample, k-means, mission points, distribute+arrange, tasks, missions)",
        (
            f"{'size':<6} {'UAVs':>5} {'points':>6} {'samples':>7} {'median':>10} {'target':>8}"
            f"  ok   slowest step"
        ),
    ]
    for name, r in result.items():
        slow = max(r["steps_s"], key=r["steps_s"].get)
        lines.append(
            f"{name:<6} {r['n_agents']:>5} {r['n_points']:>6} {r['n_samples']:>7} "
            f"{1000 * r['median_s']:>8.1f}ms {1000 * r['target_s']:>6.0f}ms  "
            f"{'yes' if r['ok'] else 'NO ':<4} {slow} {1000 * r['steps_s'][slow]:.1f} ms"
        )
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(format_planner_bench(run_planner_bench()))
