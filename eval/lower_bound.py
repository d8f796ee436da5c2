"""A provable lower bound on the makespan (mission time) of a scenario instance.

The bound uses only what every policy is told (the `MissionBrief`: takeoff points, zone,
obstacles, speed and acceleration limits, camera range, coverage goal, home radius) plus, for Find
Target, the true target position (fine for a bound: a policy can at best be lucky enough to fly
straight to it). Each policy's optimality gap is ``mission_time / bound`` (>= 1 always).

Facts about the env that the argument uses (``swarmzoo.envs``):

* a drone's horizontal velocity is set each step from the last one changed by at most
  ``max_accel * dt`` and clipped to ``max_speed`` (the command's norm is clipped), and the drone
  then moves by ``velocity * dt``; drones start at rest. `Kinematics` turns that into the least
  number of steps to fly a distance. A drone that must land ends with a step no faster than
  ``land_speed`` (the env only lands a drone that is nearly still);
* a coverage cell is marked only if its centre lies within ``R_c = range + cell*sqrt(2)/2`` of a
  flying drone's position after a step (see ``swarmzoo.envs.coverage``); a target is detected
  only within ``R_t = range`` (3D distance, so the horizontal distance is at most that too);
* Explore succeeds only once at least ``ceil(goal * n_free)`` free cells are marked and every
  drone not failed by an injected fault has landed (a crashed drone fails the mission, so no
  success ever has a crashed drone); Find Target only once the target has been detected and
  every such drone has landed within ``home_radius`` of its takeoff point. The adversarial tests
  (``tests/test_integrity_adversaries.py``: ram a wall after the detection, land away from home,
  crash a drone early, fly straight at the published target) check that no success beats it.

Take-off and landing cost no horizontal time (a drone moves in its take-off step), so vertical
motion adds nothing to the bound.
Straight lines ignore obstacles, cones, occlusion and yaw limits: each only makes the real task
longer, so dropping them keeps the bound valid (and loose by as much).

Explore, ``max`` of:

1. **reach + sweep** (``"sweep"``): within time ``T`` drone ``i`` flies a path of length
   ``L <= s(T)`` starting at its takeoff point ``p_i``. The cells it marks have centres within
   ``R_c`` of the path, so (a) they lie in the disc of radius ``s(T) + R_c`` around ``p_i`` and
   (b) since each such cell (side ``c``) lies wholly within ``R_c + c/sqrt(2)`` of the path and
   the ``r``-neighbourhood of a curve of length ``L`` has area at most ``2 r L + pi r^2``, there
   are at most ``(2 r L + pi r^2) / c^2`` of them. The swarm marks at most
   ``min(|union of discs|, sum_i min(cells in disc i, sweep cap))`` cells by ``T``; the smallest
   ``T`` for which that reaches the required count is a bound. With one drone per corner far from
   the rest this is the "farthest required cell" bound; with many cells per drone it is the
   "area per swath" bound.
2. **shared tour** (``"mst"``): pick patches (free cells within ``rho`` of centres ``q_j``,
   pairwise more than ``2 (R_c + rho)`` apart, so disjoint). Marking any cell of patch ``j`` needs a drone
   within ``R_c + rho`` of ``q_j``. Between visits to two patches a drone flies at least
   ``|q_j - q_k| - 2 (R_c + rho)``, and from a depot to a first patch at least
   ``min_i |p_i - q_j| - (R_c + rho)`` (clipped at 0). The union of all drones' paths therefore
   connects the merged depot and every visited patch, so the total length is at least the minimum
   spanning tree of those shrunk distances. Up to ``n_free - required`` cells may stay unseen, so
   some small patches may be skipped; removing ``k`` patches lowers the MST by at most the sum of
   the ``k`` largest distances of a patch to its ``k``-th nearest other node (one of its ``k``
   nearest is kept). The longest drone path is at least the total over ``N`` drones.

Find Target (``"find"``): the finder ``f`` must come within ``R_t`` of the target ``x``, then land
within ``home_radius`` of its takeoff point: it flies at least ``(|p_f - x| - R_t)^+ +
(|p_f - x| - R_t - home_radius)^+`` from rest. The bound is the minimum of that over the drones
(any could be the finder); the drones that stay home need no time. ``time_to_find_s`` has its own
bound, the minimum of the outbound leg alone.

A failing drone only removes flying capacity, so counting it as a full-time flyer keeps the bound
valid; but a drone that fails need not land, so with ``may_fail`` no landing is required (and the
Find Target finder may fail right after the detection: the bound is then the detection time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist


@dataclass(frozen=True)
class Kinematics:
    """The env's horizontal velocity tracker, as limits on distance flown per step.

    The env sets each step's velocity from the previous one changed by at most ``accel * dt``
    and clipped to ``speed``, then moves the drone by ``velocity * dt`` (pymunk), starting from
    rest. So in step ``j`` (1-based) a drone moves at most ``dt * min(speed, j * accel * dt)``;
    if it must also land at the end (speed at most ``end_speed`` in the last step ``k``) also at
    most ``dt * (end_speed + (k - j) * accel * dt)``. ``dt = 0`` gives the continuous limits
    (``accel = inf`` ignores acceleration). Times are whole steps: a bound ``k * dt``.
    """

    speed: float
    accel: float = math.inf
    dt: float = 0.0
    end_speed: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"Kinematics.speed must be a finite number > 0, got {self.speed!r}")
        if not self.accel > 0:
            raise ValueError(f"Kinematics.accel must be > 0, got {self.accel!r}")
        if not (math.isfinite(self.dt) and self.dt >= 0):
            raise ValueError(f"Kinematics.dt must be a finite number >= 0, got {self.dt!r}")
        if self.end_speed is not None and not self.end_speed >= 0:
            raise ValueError(f"Kinematics.end_speed must be >= 0 or None, got {self.end_speed!r}")

    def landing(self, end_speed: float) -> Kinematics:
        """The same limits for a flight that ends in a landing at most ``end_speed`` fast."""
        return Kinematics(self.speed, self.accel, self.dt, float(end_speed))

    def _continuous_time(self, d: float) -> float:
        v, a = self.speed, self.accel
        if not math.isfinite(a):
            return d / v
        u = v if self.end_speed is None else min(self.end_speed, v)
        # Accelerate 0 -> peak, cruise, decelerate peak -> u (u = v: no deceleration).
        d_up, d_down = v * v / (2 * a), (v * v - u * u) / (2 * a)
        if d >= d_up + d_down:
            return v / a + (v - u) / a + (d - d_up - d_down) / v
        # Triangle profile: peak p with p^2/2a + (p^2 - u^2)/2a = d, but never below u.
        p = math.sqrt(max(a * d + u * u / 2.0, 0.0))
        if p <= u:  # too short to reach u: plain acceleration
            return math.sqrt(2.0 * d / a)
        return p / a + (p - u) / a

    def _steps_distance(self, k: int) -> float:
        j = np.arange(1, k + 1, dtype=np.float64)
        per = np.minimum(self.speed, j * self.accel * self.dt)
        if self.end_speed is not None:
            per = np.minimum(per, self.end_speed + (k - j) * self.accel * self.dt)
        return float(self.dt * per.sum())

    def time_for(self, distance: float) -> float:
        """Least time (s) to fly ``distance`` from rest (whole steps when ``dt > 0``)."""
        d = max(0.0, float(distance))
        if self.dt == 0.0:
            return self._continuous_time(d)
        if d == 0.0:
            return 0.0
        # The distance per step is at most speed * dt: start the search there.
        lo, hi = 0, max(1, math.ceil(d / (self.speed * self.dt)))
        while self._steps_distance(hi) < d:
            lo, hi = hi, 2 * hi
        while hi - lo > 1:  # invariant: distance(lo) < d <= distance(hi)
            mid = (lo + hi) // 2
            if self._steps_distance(mid) >= d:
                hi = mid
            else:
                lo = mid
        return hi * self.dt

    def distance_in(self, t: float) -> float:
        """Farthest a drone can fly from rest within time ``t``."""
        t = max(0.0, float(t))
        if self.dt > 0.0:
            return self._steps_distance(math.floor(t / self.dt + 1e-9))
        lo, hi = 0.0, self.speed * t
        for _ in range(80):  # invert the continuous time_for
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self._continuous_time(mid) <= t else (lo, mid)
        return lo


@dataclass(frozen=True)
class LowerBound:
    """The bound (s) and the components it is the maximum of (s), for reports."""

    value_s: float
    components: dict[str, float] = field(default_factory=dict)
    time_to_find_s: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        return {
            "value_s": self.value_s,
            "components": dict(self.components),
            "time_to_find_s": self.time_to_find_s,
        }


def cell_centres(free_mask: np.ndarray, cell_size: float) -> np.ndarray:
    """``(n_free, 2)`` centres ``(x, y)`` of the free cells (row iy = y, column ix = x)."""
    iy, ix = np.nonzero(np.asarray(free_mask, dtype=bool))
    return np.column_stack([(ix + 0.5) * cell_size, (iy + 0.5) * cell_size])


def required_cells(n_free: int, goal: float) -> int:
    """Least number of marked cells with ``marked / n_free >= goal``."""
    if not (0.0 <= goal <= 1.0):
        raise ValueError(f"coverage goal must be in [0, 1], got {goal!r}")
    need = math.ceil(goal * n_free - 1e-6)  # float slack: never ask for one cell too many
    return int(min(max(need, 0), n_free))


def sweep_distance(
    depots: np.ndarray,
    centres: np.ndarray,
    cell_size: float,
    r_cov: float,
    need: int,
    resolution: float = 0.05,
) -> float:
    """Least per-drone path length ``s`` such that the reach + sweep count can reach ``need``.

    Distances are binned at ``resolution`` metres, rounding counts *up* (a cell counts as
    reachable at bin ``k`` if it is reachable before ``(k + 1) * resolution``), and the result is
    the largest bin still short of ``need``: never above the exact threshold, at most two bins
    below it.
    """
    if need <= 0:
        return 0.0
    depots = np.asarray(depots, dtype=np.float64).reshape(-1, 2)
    # Union: path length before *some* drone can mark cell j.
    d_union = cKDTree(depots).query(centres)[0] - r_cov
    n_bins = math.floor(max(float(d_union.max()), 0.0) / resolution) + 2
    union_hist = np.bincount(_bins(d_union, resolution, n_bins), minlength=n_bins)
    union_cum = np.cumsum(union_hist)
    # Per drone: cells drone i alone can reach, as cumulative counts per bin (chunked).
    max_d = float(np.hypot(np.ptp(centres[:, 0]), np.ptp(centres[:, 1]))) + float(
        np.max(cdist(depots, centres[[0]]))
    )
    n_bins_i = math.floor(max(max_d, 0.0) / resolution) + 2
    per_cum = np.zeros((len(depots), n_bins_i), dtype=np.int64)
    chunk = max(1, 4_000_000 // max(len(centres), 1))
    for i0 in range(0, len(depots), chunk):
        d = cdist(depots[i0 : i0 + chunk], centres) - r_cov
        b = _bins(d, resolution, n_bins_i)
        offs = (np.arange(len(b)) * n_bins_i)[:, None]
        hist = np.bincount((b + offs).ravel(), minlength=len(b) * n_bins_i)
        per_cum[i0 : i0 + chunk] = np.cumsum(hist.reshape(len(b), n_bins_i), axis=1)
    r_sweep = r_cov + cell_size / math.sqrt(2.0)
    cell_area = cell_size * cell_size

    def count(k: int) -> int:
        """Upper bound on the cells the swarm marks with paths of length ``k * resolution``."""
        s = k * resolution
        cap = math.floor((2.0 * r_sweep * s + math.pi * r_sweep**2) / cell_area)
        per = per_cum[:, min(k, n_bins_i - 1)]
        union = int(union_cum[min(k, n_bins - 1)])
        return min(union, int(np.minimum(per, cap).sum()))

    if count(0) >= need:
        return 0.0
    lo, hi = 0, n_bins
    while count(hi) < need:  # the sweep cap can bind beyond the farthest cell
        lo, hi = hi, 2 * hi
    while hi - lo > 1:  # invariant: count(lo) < need <= count(hi)
        mid = (lo + hi) // 2
        if count(mid) >= need:
            hi = mid
        else:
            lo = mid
    return lo * resolution


def _bins(d: np.ndarray, resolution: float, n_bins: int) -> np.ndarray:
    """Bin index ``floor(d / resolution)``, clipped to ``[0, n_bins - 1]``."""
    return np.clip(np.floor(d / resolution), 0, n_bins - 1).astype(np.intp)


def _greedy_patch_centres(
    candidates: np.ndarray, depots: np.ndarray, sep: float, max_patches: int
) -> np.ndarray:
    """Farthest-point-first picks from ``candidates`` pairwise more than ``sep`` apart."""
    score = cKDTree(depots).query(candidates)[0]  # first pick: farthest from every depot
    nearest = np.full(len(candidates), np.inf)
    chosen: list[int] = []
    while len(chosen) < max_patches:
        j = int(np.argmax(score))
        if not np.isfinite(score[j]) or (chosen and nearest[j] <= sep):
            break
        chosen.append(j)
        nearest = np.minimum(nearest, np.linalg.norm(candidates - candidates[j], axis=1))
        score = np.where(nearest > sep, nearest, -np.inf)
    return candidates[np.asarray(chosen, dtype=np.intp)]


def mst_distance(
    depots: np.ndarray,
    centres: np.ndarray,
    r_cov: float,
    rho: float,
    n_skip: int,
    max_patches: int = 200,
    max_candidates: int = 5000,
) -> float:
    """Shared-tour bound on the *total* path length of the swarm for patch radius ``rho``.

    Any set of patch centres gives a valid bound; for speed they are picked from at most
    ``max_candidates`` free cells and at most ``max_patches`` are used.
    """
    if len(centres) == 0:
        return 0.0
    depots = np.asarray(depots, dtype=np.float64).reshape(-1, 2)
    reach = r_cov + rho
    stride = max(1, math.ceil(len(centres) / max_candidates))
    # Centres more than 2 * reach apart: disjoint patches and positive tour edges.
    q = _greedy_patch_centres(centres[::stride], depots, 2.0 * reach, max_patches)
    m = len(q)
    if m == 0:
        return 0.0
    # Patch sizes decide how many patches may go unseen.
    sizes = np.asarray(cKDTree(centres).query_ball_point(q, rho, return_length=True))
    k = int(np.searchsorted(np.cumsum(np.sort(sizes)), n_skip, side="right"))
    if k >= m:
        return 0.0
    w = np.zeros((m + 1, m + 1))
    w[1:, 1:] = np.maximum(cdist(q, q) - 2.0 * reach, 0.0)
    dep = np.maximum(cKDTree(depots).query(q)[0] - reach, 0.0)
    w[0, 1:] = dep
    w[1:, 0] = dep
    eps = 1e-9  # csgraph drops zero weights; shift all edges and undo the shift exactly
    tree = minimum_spanning_tree(np.triu(w + eps, 1)).sum() - eps * m
    tree = max(float(tree), 0.0)
    if k == 0:
        return tree
    # Removing a patch costs at most its distance to its k-th nearest other node.
    others = np.sort(w[1:, :] + np.where(np.eye(m, m + 1, 1) > 0, np.inf, 0.0), axis=1)
    attach = others[:, k - 1]
    return max(tree - float(np.sort(attach)[::-1][:k].sum()), 0.0)


def explore_bound(
    depots: np.ndarray,
    free_mask: np.ndarray,
    cell_size: float,
    camera_range: float,
    goal: float,
    kin: Kinematics,
) -> LowerBound:
    """Explore makespan bound (module docstring, items 1 and 2)."""
    depots = np.asarray(depots, dtype=np.float64).reshape(-1, 2)
    centres = cell_centres(free_mask, cell_size)
    n_free = len(centres)
    need = required_cells(n_free, goal)
    r_cov = camera_range + cell_size * math.sqrt(2.0) / 2.0
    s_sweep = sweep_distance(depots, centres, cell_size, r_cov, need)
    n_skip = n_free - need
    best_mst = 0.0
    for rho in (0.0, 0.5 * camera_range, camera_range, 2.0 * camera_range):
        best_mst = max(best_mst, mst_distance(depots, centres, r_cov, rho, n_skip))
    comps = {
        "sweep": kin.time_for(s_sweep),
        "mst": kin.time_for(best_mst / len(depots)),
    }
    return LowerBound(max(comps.values()), comps)


def find_target_bound(
    depots: np.ndarray,
    target_xy: np.ndarray,
    camera_range: float,
    home_radius: float,
    kin: Kinematics,
    *,
    may_fail: bool = False,
) -> LowerBound:
    """Find Target makespan bound (module docstring); ``kin`` for flights ending in a landing."""
    depots = np.asarray(depots, dtype=np.float64).reshape(-1, 2)
    d = np.linalg.norm(depots - np.asarray(target_xy, dtype=np.float64).ravel()[:2], axis=1)
    out = np.maximum(d - camera_range, 0.0)
    back = np.maximum(d - camera_range - home_radius, 0.0)
    rest = Kinematics(kin.speed, kin.accel, kin.dt)  # the outbound leg need not stop
    find = min(rest.time_for(o) for o in out)
    total = find if may_fail else min(kin.time_for(o + b) for o, b in zip(out, back))
    return LowerBound(total, {"find": total}, time_to_find_s=find)


def lower_bound(
    brief: Any,
    *,
    target: np.ndarray | None = None,
    free_mask: np.ndarray | None = None,
    cell_size: float = 0.25,
    land_speed: float | None = None,
    may_fail: bool = False,
) -> LowerBound:
    """The makespan bound of one scenario instance.

    Args:
        brief: the `MissionBrief` of the episode (after reset).
        target: the true target position (Find Target only; required there).
        free_mask: the env's ``(ny, nx)`` free-cell grid (Explore); recomputed from the brief's
            obstacles with ``swarmzoo.envs.coverage.free_cells`` when omitted.
        cell_size: side of a coverage cell (m).
        land_speed: the env's landing speed; with it (and ``may_fail`` False) every flight ends
            with a slow step. ``None`` drops that (weaker, still valid).
        may_fail: the scenario may fail drones (fault injection): no landing is required.
    """
    kin = Kinematics(float(brief.max_speed_mps), float(brief.max_accel_mps2), float(brief.dt))
    if land_speed is not None and not may_fail:  # 2d mode: "landed" reads "stopped", same limit
        kin = kin.landing(land_speed)
    rng = float(brief.camera.detection_range_m)
    if brief.mission == "find_target":
        if target is None:
            raise ValueError("lower_bound: find_target needs the true target position")
        return find_target_bound(
            brief.takeoff_points, target, rng, brief.home_radius_m, kin, may_fail=may_fail
        )
    if brief.mission == "explore":
        if free_mask is None:
            from swarmzoo.envs.coverage import free_cells

            free_mask = free_cells(tuple(brief.zone_size), brief.obstacles, cell_size)
        return explore_bound(
            brief.takeoff_points, free_mask, cell_size, rng, brief.coverage_goal, kin
        )
    raise ValueError(f"lower_bound: unknown mission {brief.mission!r}")


def lower_bound_from_env(env: Any) -> LowerBound:
    """`lower_bound` of an env right after ``reset``.

    Target and coverage grid come from its snapshot; the landing speed and whether faults are
    injected from its scenario config (an env without a ``config`` gets the weaker defaults:
    no landing limit, drones may fail).
    """
    base = env.unwrapped
    snap = base.snapshot()
    cfg = getattr(base, "config", None)
    physics = getattr(cfg, "physics", None)
    land = getattr(physics, "land_speed", None)
    may_fail = True if cfg is None else bool(getattr(cfg, "faults", ()))
    return lower_bound(
        base.brief,
        target=snap.get("target"),
        free_mask=snap.get("free_mask"),
        cell_size=float(snap.get("cell_size", 0.25)),
        land_speed=None if land is None else float(land),
        may_fail=may_fail,
    )
