"""Vectorised 2D ray casting against circles and the zone walls.

These kernels serve the lidar (a fan of rays all round each drone) and the camera (a fan across
its field of view, whose free length bounds what the coverage map marks as seen), on the
KD-tree path of `swarmzoo.envs.sensors.sensor_path` (many drones or many circles):

- `fan_pair_hits`: from a sparse list of (drone, circle) pairs (from KD-tree queries), only the
  rays that actually hit each circle (those inside its tangent cone) are expanded and solved, then
  scattered into the ranges with ``np.minimum.at``. Cost grows with the number of nearby pairs,
  not with drones x circles x rays, which keeps large swarms in large zones cheap.
- `wall_distances`: every ray against the zone's boundary.

The dense path (few drones, few circles: every ray of every drone against every circle) runs
compiled (`swarmzoo.envs.sensor_kernels`), because numpy's per-call overhead dominates arrays
that small; `tests/test_env_sensor_kernels.py` holds its numpy formula and checks the kernels
against it bit for bit. `CircleIndex` holds the static circles for both paths.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.geometry import wrap_angle

# Up to this many circles, the dense path tests every circle; above it, a KD-tree selects them.
BRUTE_FORCE_MAX_CIRCLES = 48


def fan_pair_hits(
    n: int,
    i: np.ndarray,
    wx: np.ndarray,
    wy: np.ndarray,
    r2: np.ndarray,
    yaw: np.ndarray,
    start: float,
    step: float,
    n_rays: int,
    wrap: bool,
) -> np.ndarray:
    """Nearest hit per ray for ray fans ``yaw[n] + start + step * k`` (``k < n_rays``).

    Args:
        n: number of fans (drones); the result has ``n`` rows.
        i: ``(P,)`` fan of each (fan, circle) pair.
        wx, wy: ``(P,)`` circle centre relative to the fan's origin; ``r2``: ``(P,)`` squared radius.
        yaw: ``(n,)`` heading of each fan.
        wrap: the fan is a full circle (``step * n_rays == 2 pi``): ray indices wrap around.

    Returns:
        ``(n, n_rays)`` distances, ``inf`` when a ray hits nothing; 0 for a fan inside a circle.

    A circle at distance ``D > r`` is hit exactly by the rays within ``asin(r / D)`` of its
    bearing (its tangent cone); only those rays are solved.
    """
    out = np.full(n * n_rays, np.inf)
    if len(i) == 0:
        return out.reshape(n, n_rays)
    d2 = wx * wx + wy * wy
    inside = d2 <= r2
    inside_rows = i[inside] if inside.any() else None
    if inside_rows is not None:
        keep = ~inside
        i, wx, wy, r2, d2 = i[keep], wx[keep], wy[keep], r2[keep], d2[keep]
    rel = np.arctan2(wy, wx) - yaw[i]
    if not wrap:
        rel = wrap_angle(rel)
    u = (rel - start) / step
    half = np.arcsin(np.sqrt(r2 / d2)) / step
    cone = cone_rays(u, half, n_rays, clip=not wrap)
    if cone is not None:
        rep, k = cone
        fan = i[rep]
        theta = yaw[fan] + (start + step * k)
        b = wx[rep] * np.cos(theta) + wy[rep] * np.sin(theta)
        disc = b * b - (d2 - r2)[rep]
        np.maximum(disc, 0.0, out=disc)  # rays on the tangent itself: rounding may go negative
        t = b - np.sqrt(disc)
        if wrap:
            k %= n_rays
        np.minimum.at(out, fan * n_rays + k, t)
    out = out.reshape(n, n_rays)
    if inside_rows is not None:
        out[inside_rows] = 0.0
    return out


def cone_rays(
    u: np.ndarray, half: np.ndarray, n_rays: int, clip: bool
) -> tuple[np.ndarray, np.ndarray] | None:
    """The rays inside each pair's cone: pair ``p`` spans ray positions ``u[p] +/- half[p]`` (in
    ray steps). Returns ``(rep, k)``: for every ray to solve, its pair and its ray index (not
    wrapped; ``clip`` keeps indices in ``[0, n_rays)`` for a fan that is not a full circle), or
    None when no ray falls in any cone."""
    lo = np.ceil(u - half).astype(np.intp)
    hi = np.floor(u + half).astype(np.intp)
    if clip:
        np.maximum(lo, 0, out=lo)
        np.minimum(hi, n_rays - 1, out=hi)
    cnt = hi - lo + 1
    np.clip(cnt, 0, n_rays, out=cnt)
    total = int(cnt.sum())
    if not total:
        return None
    rep = np.repeat(np.arange(len(u)), cnt)
    return rep, lo[rep] + (np.arange(total) - (np.cumsum(cnt) - cnt)[rep])


def wall_distances(pos: np.ndarray, d: np.ndarray, half_size: np.ndarray) -> np.ndarray:
    """Distance from each origin along each ray to the boundary of the zone ``[0, W] x [0, H]``.

    Args:
        pos: ``(n, 2)`` ray origins; d: ``(2, n, R)`` unit directions (``d[0]`` x, ``d[1]`` y);
        half_size: ``(W / 2, H / 2)``.

    Per axis the distance is ``h / |d| - (p - h) / d`` (the zone is ``h +/- h``). A component that
    is exactly 0 gives +inf or NaN (never a hit; ``fmin`` skips NaN). An origin outside the zone
    reads 0.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t = np.abs(inv)
        t *= half_size[:, None, None]
        inv *= (pos - half_size).T[:, :, None]
        t -= inv
    t = np.fmin(t[0], t[1])
    np.maximum(t, 0.0, out=t)
    return t


class CircleIndex:
    """Static circles (obstacles): arrays for the dense path and a `cKDTree` for the sparse one."""

    def __init__(self, circles: np.ndarray) -> None:
        circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
        self.n = len(circles)
        self.x = np.ascontiguousarray(circles[:, 0])
        self.y = np.ascontiguousarray(circles[:, 1])
        self.r2 = circles[:, 2] ** 2
        self.max_r = float(circles[:, 2].max()) if self.n else 0.0
        self.tree = cKDTree(circles[:, :2]) if self.n else None
        self.brute_force = self.n <= BRUTE_FORCE_MAX_CIRCLES

    def pairs(self, drone_tree: cKDTree, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(i, j, d)``: drone ``i`` (index into the tree's points), circle ``j`` whose boundary
        may come within ``reach`` of it (centre within ``reach + max_r``), centre distance ``d``."""
        if self.tree is None:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), np.zeros(0)
        sdm = drone_tree.sparse_distance_matrix(
            self.tree, reach + self.max_r + 1e-9, output_type="ndarray"
        )
        return sdm["i"].astype(np.intp), sdm["j"].astype(np.intp), sdm["v"]

    def near(self, point: np.ndarray, reach: float) -> np.ndarray:
        """Indices of circles whose boundary may come within ``reach`` of one ``point``."""
        if self.tree is None:
            return np.zeros(0, dtype=np.intp)
        return np.asarray(
            self.tree.query_ball_point(point, reach + self.max_r + 1e-9), dtype=np.intp
        )
