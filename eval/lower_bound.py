"""A provable lower bound on the makespan (mission time) of a scenario instance.

The bound uses only what every policy is told (the `MissionBrief`: takeoff points, zone,
obstacles, speed and acceleration limits, camera range, coverage goal, home radius) plus, for Find
Target, the true target position (fine for a bound: a policy can at best be lucky enough to fly
straight to it). Each policy's optimality gap is ``mission_time / bound`` (>= 1 always).

Facts about the env that the argument uses (``swarmzoo.envs``):

* a drone's horizontal speed never exceeds ``v = max_speed_mps`` (the command's norm is clipped)
  and its horizontal acceleration never exceeds ``a = max_accel_mps2``; drones start at rest, so
  by time ``t`` a drone has flown at most ``s(t) = v t - v^2/(2a)`` (``a t^2/2`` while
  ``t < v/a``), and the inverse ``t(s)`` turns distances into times;
* a coverage cell is marked only if its centre lies within ``R_c = range + cell*sqrt(2)/2`` of a
  drone (see ``swarmzoo.envs.coverage``); a target is detected only within ``R_t = range``
  (3D distance, so the horizontal distance is at most that too);
* Explore succeeds only once at least ``ceil(goal * n_free)`` free cells are marked; Find Target
  only once the target has been detected and every surviving drone has landed within
  ``home_radius`` of its takeoff point.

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

The bound assumes every drone survives; a failing drone only removes flying capacity, so the bound
stays valid on failure scenarios.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import cdist


@dataclass(frozen=True)
class Kinematics:
    """Horizontal speed (m/s) and acceleration (m/s^2) limits; ``accel=inf`` ignores it."""

    speed: float
    accel: float = math.inf

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"Kinematics.speed must be a finite number > 0, got {self.speed!r}")
        if not self.accel > 0:
            raise ValueError(f"Kinematics.accel must be > 0, got {self.accel!r}")

    def time_for(self, distance: float) -> float:
        """Least time to fly ``distance`` from rest (speed and acceleration limited)."""
        d = max(0.0, float(distance))
        v, a = self.speed, self.accel
        if not math.isfinite(a):
            return d / v
        d_ramp = v * v / (2.0 * a)
        if d <= d_ramp:
            return math.sqrt(2.0 * d / a)
        return v / a + (d - d_ramp) / v

    def distance_in(self, t: float) -> float:
        """Farthest a drone can fly from rest in time ``t`` (inverse of `time_for`)."""
        t = max(0.0, float(t))
        v, a = self.speed, self.accel
        if not math.isfinite(a):
            return v * t
        if t <= v / a:
            return 0.5 * a * t * t
        return v * t - v * v / (2.0 * a)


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
    need = math.ceil(goal * n_free - 1e-9)
    return int(min(max(need, 0), n_free))


def sweep_distance(
    depots: np.ndarray, centres: np.ndarray, cell_size: float, r_cov: float, need: int
) -> float:
    """Least per-drone path length ``s`` such that the reach + sweep count can reach ``need``.

    Returned from the infeasible side of a bisection, so it never exceeds the true threshold.
    """
    if need <= 0:
        return 0.0
    d = cdist(depots, centres) - r_cov  # (N, n): path length before cell j can be marked by i
    d_sorted = np.sort(d, axis=1)
    d_union = np.sort(d.min(axis=0))
    r_sweep = r_cov + cell_size / math.sqrt(2.0)
    cell_area = cell_size * cell_size

    def count(s: float) -> int:
        per = np.array([np.searchsorted(row, s, side="right") for row in d_sorted])
        cap = math.floor((2.0 * r_sweep * s + math.pi * r_sweep**2) / cell_area)
        union = int(np.searchsorted(d_union, s, side="right"))
        return min(union, int(np.minimum(per, cap).sum()))

    if count(0.0) >= need:
        return 0.0
    lo, hi = 0.0, float(max(d_union[-1], 0.0)) + 1.0
    while count(hi) < need:  # the sweep cap can bind beyond the farthest cell
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if count(mid) >= need:
            hi = mid
        else:
            lo = mid
        if hi - lo < 1e-6:
            break
    return lo


def _greedy_patch_centres(centres: np.ndarray, depots: np.ndarray, sep: float) -> np.ndarray:
    """Farthest-point-first centres (indices into ``centres``) pairwise more than ``sep`` apart."""
    dist_to_set = cdist(centres, depots).min(axis=1)
    chosen: list[int] = []
    # The first pick is the cell farthest from every depot; later picks the farthest from all.
    nearest = np.full(len(centres), np.inf)
    score = dist_to_set.copy()
    while True:
        j = int(np.argmax(score))
        if chosen and nearest[j] <= sep:
            break
        chosen.append(j)
        nearest = np.minimum(nearest, np.linalg.norm(centres - centres[j], axis=1))
        score = np.where(nearest > sep, nearest, -np.inf)
        if not np.isfinite(score).any():
            break
    return np.asarray(chosen, dtype=np.intp)


def mst_distance(
    depots: np.ndarray, centres: np.ndarray, r_cov: float, rho: float, n_skip: int
) -> float:
    """Shared-tour bound on the *total* path length of the swarm for patch radius ``rho``."""
    if len(centres) == 0:
        return 0.0
    reach = r_cov + rho
    # Centres more than 2 * reach apart: disjoint patches and positive tour edges.
    q = centres[_greedy_patch_centres(centres, depots, 2.0 * reach)]
    m = len(q)
    if m == 0:
        return 0.0
    # Patch sizes (disjoint since centres are > 2 rho apart) decide how many may go unseen.
    sizes = np.array(
        [int((np.linalg.norm(centres - qj, axis=1) <= rho).sum()) for qj in q], dtype=np.int64
    )
    k = int(np.searchsorted(np.cumsum(np.sort(sizes)), n_skip, side="right"))
    if k >= m:
        return 0.0
    w = np.zeros((m + 1, m + 1))
    w[1:, 1:] = np.maximum(cdist(q, q) - 2.0 * reach, 0.0)
    dep = np.maximum(cdist(depots, q).min(axis=0) - reach, 0.0)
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
) -> LowerBound:
    """Find Target makespan bound (module docstring)."""
    depots = np.asarray(depots, dtype=np.float64).reshape(-1, 2)
    d = np.linalg.norm(depots - np.asarray(target_xy, dtype=np.float64)[:2], axis=1)
    out = np.maximum(d - camera_range, 0.0)
    back = np.maximum(d - camera_range - home_radius, 0.0)
    total = min(kin.time_for(o + b) for o, b in zip(out, back))
    find = min(kin.time_for(o) for o in out)
    return LowerBound(total, {"find": total}, time_to_find_s=find)


def lower_bound(
    brief: Any,
    *,
    target: np.ndarray | None = None,
    free_mask: np.ndarray | None = None,
    cell_size: float = 0.25,
) -> LowerBound:
    """The makespan bound of one scenario instance.

    Args:
        brief: the `MissionBrief` of the episode (after reset).
        target: the true target position (Find Target only; required there).
        free_mask: the env's ``(ny, nx)`` free-cell grid (Explore); recomputed from the brief's
            obstacles with ``swarmzoo.envs.coverage.free_cells`` when omitted.
        cell_size: side of a coverage cell (m).
    """
    kin = Kinematics(float(brief.max_speed_mps), float(brief.max_accel_mps2))
    rng = float(brief.camera.detection_range_m)
    if brief.mission == "find_target":
        if target is None:
            raise ValueError("lower_bound: find_target needs the true target position")
        return find_target_bound(brief.takeoff_points, target, rng, brief.home_radius_m, kin)
    if brief.mission == "explore":
        if free_mask is None:
            from swarmzoo.envs.coverage import free_cells

            free_mask = free_cells(tuple(brief.zone_size), brief.obstacles, cell_size)
        return explore_bound(
            brief.takeoff_points, free_mask, cell_size, rng, brief.coverage_goal, kin
        )
    raise ValueError(f"lower_bound: unknown mission {brief.mission!r}")


def lower_bound_from_env(env: Any) -> LowerBound:
    """`lower_bound` of an env right after ``reset`` (target and grid from its snapshot)."""
    base = env.unwrapped
    snap = base.snapshot()
    return lower_bound(
        base.brief,
        target=snap.get("target"),
        free_mask=snap.get("free_mask"),
        cell_size=float(snap.get("cell_size", 0.25)),
    )
