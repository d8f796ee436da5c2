"""Coverage-aware scan selection: which mission points need their 360° TurnInYaw.

Beyond the paper, which scans every mission point. A drone flying between its points faces the
direction of travel, so its forward camera already sweeps a corridor about as wide as the camera
sector (2 x 3.05 m x sin 42° ≈ 4 m at full range); on a dense set of mission points much of a
point's scan disk has been seen on the way in or out. A 360° scan costs 4 s of turning plus the
step overhead (5.2 s with the default `GmpParams`), which is where most of a route's time goes.

`select_scans` predicts, with the env's own sensor model (`swarmzoo.envs.sensors.SensorSuite`
built from the brief: the camera sector, its detection range and obstacle occlusion, on the same
0.25 m grid the env scores), what the team's cameras see

1. along every planned leg, flown as the AMP flies it: the path planner's collision-free
   polyline between consecutive points, sampled every ``step_m`` with the camera facing along
   the segment;
2. by a 360° scan at each mission point (``n_scan_yaws`` headings).

It then picks scans greedily (lazy greedy on the marginal gain, which only shrinks as scans are
chosen, so the lazy evaluation is exact): the scan that adds the most unseen free cells first,
every scan while the predicted coverage is below ``coverage_target``, and past it only the scans
that still add at least ``min_gain_frac`` of their own disk. Every other point is flown through
without turning. `best_look` then shrinks each chosen scan to the shortest yaw sweep that sees
the cells it was chosen for (which leaves the predicted coverage unchanged).

What the prediction ignores, and why a margin is kept: the drone's yaw lags behind a turn of the
path (rate limited, which in fact adds side views), the flight controller separates from
teammates and obstacles, and the env snaps poses to its stencil bins. The defaults keep the
predicted coverage at least 3 points above the Explore goal.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from dataclasses import dataclass

import numpy as np
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.geometry import wrap_angle
from swarmzoo.envs.sensors import SensorSuite
from swarmzoo.planners.paths import PathPlanner


def _sample_polyline(path: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses every ``step_m`` along ``path (L, 2)`` with yaw along each segment."""
    pos, yaw = [], []
    for a, b in itertools.pairwise(path):
        d = b - a
        length = float(np.hypot(*d))
        if length < 1e-9:
            continue
        n = max(1, math.ceil(length / step_m))
        t = np.arange(n + 1) / n
        pos.append(a[None, :] + t[:, None] * d[None, :])
        yaw.append(np.full(n + 1, math.atan2(d[1], d[0])))
    if not pos:
        return np.zeros((0, 2)), np.zeros(0)
    return np.vstack(pos), np.concatenate(yaw)


_BATCH = 2048  # poses per sensor update


class CoveragePredictor:
    """Cells the camera would see from given poses, on the env's coverage grid."""

    def __init__(self, brief: MissionBrief, range_margin_m: float = 0.0) -> None:
        cam = brief.camera
        if range_margin_m > 0:
            # A shorter detection range (the range is f * marker / min_px, so raise min_px).
            r = cam.detection_range_m
            if not range_margin_m < r:
                raise ValueError(
                    f"range_margin_m: {range_margin_m!r}, expected < the camera's "
                    f"detection range {r:.2f} m"
                )
            cam = dataclasses.replace(
                cam, min_marker_px=cam.min_marker_px * r / (r - range_margin_m)
            )
        self.suite = SensorSuite(
            brief.zone_size,
            brief.obstacles,
            cam,
            n_rays=1,
            lidar_range=1.0,
            drone_radius=brief.drone_radius_m,
        )
        self.n_free = int(self.suite.free_mask.sum())
        self.shape = self.suite.free_mask.shape
        self.cell = float(self.suite.cell_size)
        self.reach = math.ceil(self.suite.detection_range / self.cell) + 2  # cells

    def seen(self, pos: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Flat indices of the free cells seen from the poses ``pos (n, 2)``, ``yaw (n,)``."""
        self.suite.reset()
        pos = np.asarray(pos, dtype=np.float64).reshape(-1, 2)
        if len(pos) == 0:
            return np.zeros(0, dtype=np.intp)
        yaw = np.asarray(yaw, dtype=np.float64)
        for k in range(0, len(pos), _BATCH):  # batches bound the stencil arrays' memory
            self.suite.update_coverage(
                pos[k : k + _BATCH],
                yaw[k : k + _BATCH],
                np.ones(len(pos[k : k + _BATCH]), dtype=bool),
            )
        # Only the window around the poses can hold seen cells: read that, not the whole grid.
        ny, nx = self.shape
        lo = np.maximum(np.floor(pos.min(axis=0) / self.cell).astype(int) - self.reach, 0)
        hi = np.minimum(
            np.floor(pos.max(axis=0) / self.cell).astype(int) + self.reach + 1, (nx, ny)
        )
        win = self.suite.coverage[lo[1] : hi[1], lo[0] : hi[0]]
        r, c = np.nonzero(win)
        return (r + lo[1]) * nx + (c + lo[0])

    def centres(self, flat: np.ndarray) -> np.ndarray:
        """``(n, 2)`` xy centres of flat cell indices."""
        r, c = np.divmod(np.asarray(flat, dtype=np.intp), self.shape[1])
        return np.stack([(c + 0.5) * self.cell, (r + 0.5) * self.cell], axis=1)


def leg_poses(
    brief: MissionBrief,
    points: np.ndarray,
    routes: list[np.ndarray],
    planner: PathPlanner,
    step_m: float = 0.25,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Camera poses along every route: takeoff point -> first point -> ... -> last point.

    Returns ``(pos (n, 2), yaw (n,), arrival_yaw (K,), departure_yaw (K,))``: the heading of
    the last path segment into point ``j`` and of the first one out of it (NaN where there is
    none: a route's last point, points in no route).
    """
    pos, yaw = [np.zeros((0, 2))], [np.zeros(0)]
    arrival = np.full(len(points), np.nan)
    departure = np.full(len(points), np.nan)
    for i, route in enumerate(routes):
        seq = [np.asarray(brief.takeoff_points[i], dtype=np.float64)]
        seq += [np.asarray(points[j], dtype=np.float64) for j in route]
        prev = None
        for j, a, b in zip(route, seq[:-1], seq[1:]):
            try:
                path = np.asarray(planner.plan(a, b), dtype=np.float64)
            except ValueError:
                path = np.array([a, b])  # the AMP falls back to the straight segment too
            if path.ndim != 2 or len(path) < 2:
                path = np.array([a, b])
            p, y = _sample_polyline(path, step_m)
            pos.append(p)
            yaw.append(y)
            if len(y):
                arrival[j] = y[-1]
                if prev is not None:
                    departure[prev] = y[0]
            prev = j
    return np.vstack(pos), np.concatenate(yaw), arrival, departure


def best_look(
    pred: CoveragePredictor,
    point: np.ndarray,
    fresh: np.ndarray,
    arrival_yaw: float,
    departure_yaw: float = math.nan,
    n_headings: int = 36,
) -> tuple[float, float]:
    """The quickest yaw sweep at ``point`` whose views see every cell of ``fresh``.

    The camera's view is predicted at ``n_headings`` evenly spaced headings. A look is a
    circular run of headings that together see all of ``fresh`` (cells no heading sees are
    ignored: no turn there would see them), widened by one heading step at each end for the
    yaw tolerance of the turn, and flown in either direction. Its cost is the total turning:
    from ``arrival_yaw`` to the start, the sweep, and from the end to ``departure_yaw`` (the
    next leg's heading, NaN for none), because the camera faces the next leg only once the
    drone has turned back (the leg views `leg_poses` predicts assume it does). Returns
    ``(start_yaw, sweep)``: face ``start_yaw``, then turn the signed ``sweep``; when a plain full
    turn from the arrival heading costs no more, ``(nan, 2 pi)``.
    """
    step = 2.0 * math.pi / n_headings
    yaws = step * np.arange(n_headings)
    fresh = np.asarray(fresh, dtype=np.intp)
    sees = np.zeros((n_headings, len(fresh)), dtype=bool)
    p = np.asarray(point, dtype=np.float64).reshape(1, 2)
    for h, y in enumerate(yaws):
        sees[h] = np.isin(fresh, pred.seen(p, np.array([y])))
    sees = sees[:, np.logical_or.reduce(sees, axis=0)]
    arr = float(arrival_yaw) if math.isfinite(arrival_yaw) else 0.0
    dep = float(departure_yaw)

    def turn(a: float, b: float) -> float:
        return abs(wrap_angle(b - a)) if math.isfinite(a) and math.isfinite(b) else 0.0

    if sees.shape[1] == 0:
        return wrap_angle(dep if math.isfinite(dep) else arr), 0.0
    best: tuple[float, float, float] | None = None  # (cost, start_yaw, sweep)
    for s0 in range(n_headings):
        acc = np.zeros(sees.shape[1], dtype=bool)
        for length in range(1, n_headings + 1):
            acc |= sees[(s0 + length - 1) % n_headings]
            if acc.all():
                break
        if length + 2 >= n_headings:
            continue  # as good as a full turn
        a = float(yaws[s0] - step)
        sweep = (length + 1) * step
        z = a + sweep
        for start, signed in ((a, sweep), (z, -sweep)):
            cost = turn(arr, start) + sweep + turn(start + signed, dep)
            if best is None or cost < best[0] - 1e-9:
                best = (cost, wrap_angle(start), signed)
    full = 2.0 * math.pi + turn(arr, dep)  # a plain full turn from the arrival heading
    if best is None or full <= best[0]:
        return math.nan, 2.0 * math.pi
    return best[1], best[2]


@dataclass(frozen=True)
class ScanChoice:
    """Per mission point: scan or fly through, and the look to make when scanning.

    Attributes:
        scan: ``(K,)`` bool, True = the point gets a TurnInYaw.
        start_yaw: ``(K,)`` absolute yaw to face first (NaN = a plain full turn, or no scan).
        sweep: ``(K,)`` signed turn after facing ``start_yaw`` (2 pi for a full turn).
    """

    scan: np.ndarray
    start_yaw: np.ndarray
    sweep: np.ndarray


def select_scans(
    brief: MissionBrief,
    points: np.ndarray,
    routes: list[np.ndarray],
    planner: PathPlanner,
    coverage_target: float | None = None,
    min_gain_frac: float = 0.15,
    targeted: bool = True,
    step_m: float = 0.25,
    n_scan_yaws: int = 36,
    range_margin_m: float = 0.25,
) -> ScanChoice:
    """Which mission points to scan, and how (see the module docstring).

    Args:
        brief: the mission brief (zone, obstacles, camera, takeoff points).
        points: ``(K, 2)`` mission points.
        routes: one ordered index array per UAV (takeoff point ``i`` starts route ``i``).
        planner: the path planner the AMPs fly with (same clearance).
        coverage_target: predicted team coverage to reach before scans may be skipped;
            default ``min(1, brief.coverage_goal + 0.03)``; capped at 99% of what scanning
            every point would reach in the prediction.
        min_gain_frac: past the target, a scan is still made when it adds at least this
            fraction of its own disk's free cells.
        targeted: turn only as far as the point's still-unseen cells need (`best_look`)
            rather than a full 360°.
        step_m: pose spacing along the legs.
        n_scan_yaws: headings sampled for a scan.
        range_margin_m: the prediction uses a detection range this much shorter than the
            camera's, for the drone's tracking error (it stops up to the AMP's 0.2 m position
            tolerance short of a point, and path following deviates by about as much).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    k = len(pts)
    if coverage_target is None:
        coverage_target = min(1.0, float(brief.coverage_goal) + 0.03)
    if not 0.0 <= coverage_target <= 1.0:
        raise ValueError(f"coverage_target: {coverage_target!r}, expected in [0, 1]")
    if not 0.0 <= min_gain_frac <= 1.0:
        raise ValueError(f"min_gain_frac: {min_gain_frac!r}, expected in [0, 1]")
    if not (step_m > 0 and math.isfinite(step_m)):
        raise ValueError(f"step_m: {step_m!r}, expected a finite number > 0")
    if isinstance(n_scan_yaws, bool) or int(n_scan_yaws) < 8:
        raise ValueError(f"n_scan_yaws: {n_scan_yaws!r}, expected an int >= 8")
    n_yaw = int(n_scan_yaws)
    scan = np.zeros(k, dtype=bool)
    start_yaw, sweep = np.full(k, np.nan), np.zeros(k)
    if k == 0:
        return ScanChoice(scan, start_yaw, sweep)
    pred = CoveragePredictor(brief, range_margin_m)
    seen = np.zeros(pred.shape[0] * pred.shape[1], dtype=bool)
    leg_pos, leg_yaw, arrival, departure = leg_poses(brief, pts, routes, planner, step_m)
    seen[pred.seen(leg_pos, leg_yaw)] = True
    yaws = 2.0 * math.pi * np.arange(n_yaw) / n_yaw
    disks = [pred.seen(np.repeat(p[None, :], n_yaw, axis=0), yaws) for p in pts]
    n_seen = int(seen.sum())
    reachable = seen.copy()
    for d in disks:
        reachable[d] = True
    target = min(coverage_target * pred.n_free, 0.99 * int(reachable.sum()))
    # Lazy greedy: heap of (-gain, point); a popped gain is re-evaluated before it is used.
    heap = [(-int(np.count_nonzero(~seen[d])), i) for i, d in enumerate(disks)]
    heapq.heapify(heap)
    fresh_at: dict[int, np.ndarray] = {}
    while heap:
        neg, i = heapq.heappop(heap)
        fresh = disks[i][~seen[disks[i]]]
        if len(fresh) != -neg:
            heapq.heappush(heap, (-len(fresh), i))
            continue
        if len(fresh) == 0:
            break
        if n_seen >= target and len(fresh) < min_gain_frac * len(disks[i]):
            continue  # past the target, too little gain; it only shrinks, so never again
        scan[i] = True
        fresh_at[i] = fresh
        seen[fresh] = True
        n_seen += len(fresh)
    for i, fresh in fresh_at.items():
        # The look must see what was fresh when the point was chosen: later choices relied on
        # it, and the cells it does not need were seen before (so coverage is unchanged).
        if targeted:
            start_yaw[i], sweep[i] = best_look(pred, pts[i], fresh, arrival[i], departure[i], n_yaw)
        else:
            sweep[i] = 2.0 * math.pi
    return ScanChoice(scan, start_yaw, sweep)
