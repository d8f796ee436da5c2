"""Vectorised 2D ray casting against circles and the zone walls.

These kernels serve the lidar (rays all round a drone) and the camera (rays across its field of
view, whose free length bounds what the coverage map marks as seen). Everything is batched over
drones and rays with numpy broadcasting; candidate circles per drone come from `CircleIndex`
(all circles when there are few, a static `cKDTree` query when there are many), so the cost per
drone does not grow with the number of obstacles in the zone.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# Above this many circles, candidates come from a KD-tree query instead of "all of them".
BRUTE_FORCE_MAX_CIRCLES = 48


def ray_circle_distances(
    wx: np.ndarray, wy: np.ndarray, cc: np.ndarray, dx: np.ndarray, dy: np.ndarray
) -> np.ndarray:
    """Distance along each ray to the nearest circle it hits (``inf`` when none).

    Args:
        wx, wy: ``(N, k)`` candidate circle centres relative to drone ``n``'s ray origin.
        cc: ``(N, k)`` ``wx**2 + wy**2 - r**2``; ``+inf`` marks a padding slot (never hit).
        dx, dy: ``(N, R)`` unit ray directions.

    Returns:
        ``(N, R)`` distances; 0 for a ray that starts inside a circle.

    Along the ray ``p + t d`` the circle is hit where ``t**2 - 2 b t + cc = 0`` with ``b = w.d``:
    ``t = b -/+ sqrt(b**2 - cc)``. No real root or both roots behind the origin is a miss.
    """
    if wx.shape[1] == 0:
        return np.full(dx.shape, np.inf)
    b = wx[:, None, :] * dx[:, :, None]
    b += wy[:, None, :] * dy[:, :, None]
    disc = b * b
    disc -= cc[:, None, :]
    miss = disc < 0.0
    np.maximum(disc, 0.0, out=disc)
    np.sqrt(disc, out=disc)
    far = b + disc  # far root
    miss |= far < 0.0
    b -= disc  # near root
    np.maximum(b, 0.0, out=b)
    b[miss] = np.inf
    return b.min(axis=2)


def wall_distances(
    px: np.ndarray, py: np.ndarray, dx: np.ndarray, dy: np.ndarray, width: float, height: float
) -> np.ndarray:
    """Distance from ``(px, py)`` (``(N, 1)``) along ``(dx, dy)`` (``(N, R)``) to the zone boundary."""
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 0.0, width - px, px) / np.abs(dx)
        ty = np.where(dy > 0.0, height - py, py) / np.abs(dy)
    # A ray parallel to a wall gives +inf (or NaN for 0/0 on the wall, which fmin skips); a
    # negative distance means the origin is outside the zone and is clamped to 0.
    t = np.fmin(tx, ty)
    np.maximum(t, 0.0, out=t)
    return t


class CircleIndex:
    """Static circles (obstacles) with a fast "which circles can a ray of length L reach" query.

    Circles are stored with one padding slot at index ``M`` (``r**2 = -inf``, so ``cc = +inf``) that
    KD-tree queries return for "no more neighbours".
    """

    def __init__(self, circles: np.ndarray, brute_force_max: int = BRUTE_FORCE_MAX_CIRCLES) -> None:
        circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
        self.n = len(circles)
        self.x = np.append(circles[:, 0], 0.0)
        self.y = np.append(circles[:, 1], 0.0)
        self.r2 = np.append(circles[:, 2] ** 2, -np.inf)
        self.max_r = float(circles[:, 2].max()) if self.n else 0.0
        self.tree = cKDTree(circles[:, :2]) if self.n > brute_force_max else None
        self._k = min(self.n, 8)

    def candidates(self, pos: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(wx, wy, cc)`` each ``(N, k)``: circles that may lie within ``reach`` of each point.

        Every circle whose boundary comes within ``reach`` of ``pos[n]`` is included (others may be
        too, which costs time but never changes a result).
        """
        px = pos[:, 0:1]
        py = pos[:, 1:2]
        if self.tree is None:
            wx = self.x[None, :-1] - px
            wy = self.y[None, :-1] - py
            cc = wx * wx + wy * wy - self.r2[None, :-1]
            return wx, wy, cc
        idx = self._query(pos, reach + self.max_r + 1e-9)
        wx = self.x[idx] - px
        wy = self.y[idx] - py
        cc = wx * wx + wy * wy - self.r2[idx]
        return wx, wy, cc

    def _query(self, pos: np.ndarray, bound: float) -> np.ndarray:
        """``(N, k)`` indices of the nearest circles within ``bound``, padded with ``M``.

        ``k`` starts small and doubles (and stays grown) whenever some point has ``k`` circles
        within the bound, so no circle in range is ever dropped.
        """
        while True:
            k = self._k
            d, idx = self.tree.query(pos, k=k, distance_upper_bound=bound)
            if k == 1:
                d, idx = d[:, None], idx[:, None]
            if k >= self.n or not np.isfinite(d[:, -1]).any():
                return idx
            self._k = min(self.n, 2 * k)
