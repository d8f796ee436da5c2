"""Target detection by the forward camera: range, field of view and line of sight.

The camera looks level along the drone's yaw. A target is detected when it lies within the
camera's detection range (3D distance), within ``hfov/2`` of the heading horizontally and
``vfov/2`` of the horizon vertically, and the straight segment from the drone to the target is not
cut by an obstacle cylinder (obstacles are taller than the flight altitude, so the test is 2D).
"""

from __future__ import annotations

import math

import numpy as np
from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.lidar import CircleIndex


def detection_range(camera: CameraModel) -> float:
    """Farthest distance (m) at which the camera recognises a target marker.

    Pinhole model: a marker of side ``s`` at distance ``d`` spans ``f * s / d`` pixels, where the
    focal length in pixels is ``f = (width_px / 2) / tan(hfov / 2)``. ArUco detection needs at least
    ``min_marker_px`` pixels across the marker, hence ``d_max = f * s / min_marker_px``. For the
    AR.Drone 2.0 front camera (1280 px wide, 84° hfov: f ≈ 711 px), a 0.15 m marker and 35 px this
    gives ≈ 3.05 m. The formula lives in `CameraModel.detection_range_m`; this is its sensor-side name.
    """
    return float(camera.detection_range_m)


def segment_blocked(
    pos: np.ndarray, target_xy: np.ndarray, ox: np.ndarray, oy: np.ndarray, r2: np.ndarray
) -> np.ndarray:
    """``(n,)`` bool: the segment ``pos[i] -> target_xy`` passes within ``r`` of some circle.

    ``ox, oy, r2``: ``(m,)`` circle centres and squared radii.
    """
    if len(ox) == 0:
        return np.zeros(len(pos), dtype=bool)
    sx = target_xy[0] - pos[:, 0:1]  # (n, 1) segment vector
    sy = target_xy[1] - pos[:, 1:2]
    wx = ox[None, :] - pos[:, 0:1]  # (n, m) circle centre relative to the drone
    wy = oy[None, :] - pos[:, 1:2]
    seg2 = sx * sx + sy * sy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * sx + wy * sy) / seg2
    t = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)  # closest point of the segment, as a fraction
    ex = wx - t * sx
    ey = wy - t * sy
    return (ex * ex + ey * ey < r2[None, :]).any(axis=1)


class TargetCamera:
    """Visibility test of one target from many drones."""

    def __init__(self, camera: CameraModel, obstacles: CircleIndex) -> None:
        self.range = detection_range(camera)
        self.half_hfov = camera.hfov_rad / 2.0
        self.half_vfov = camera.vfov_rad / 2.0
        self._obstacles = obstacles
        self._cached_target: tuple[float, float] | None = None
        self._blockers: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros(0),) * 3

    def _blockers_near(self, target_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Obstacles that can cut a segment of length <= range ending at the target (cached)."""
        key = (float(target_xy[0]), float(target_xy[1]))
        if key != self._cached_target:
            obs = self._obstacles
            idx = np.arange(obs.n) if obs.brute_force else obs.near(target_xy, self.range)
            self._blockers = (obs.x[idx], obs.y[idx], obs.r2[idx])
            self._cached_target = key
        return self._blockers

    def visible(self, pos3: np.ndarray, yaw: np.ndarray, target3: np.ndarray | None, active: np.ndarray) -> np.ndarray:
        """``(N,)`` bool: drone ``n`` (active) sees the target this step."""
        out = np.zeros(len(pos3), dtype=bool)
        if target3 is None or len(pos3) == 0:
            return out
        target3 = np.asarray(target3, dtype=np.float64)
        rel = target3[None, :] - pos3
        d2 = np.add.reduce(rel * rel, axis=1)
        cand = (active & (d2 <= self.range * self.range)).nonzero()[0]
        if cand.size == 0:
            return out
        rel = rel[cand]
        horiz = np.hypot(rel[:, 0], rel[:, 1])
        bearing = np.arctan2(rel[:, 1], rel[:, 0]) - yaw[cand]
        bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
        elevation = np.arctan2(rel[:, 2], horiz)
        ok = (np.abs(bearing) <= self.half_hfov) & (np.abs(elevation) <= self.half_vfov)
        cand = cand[ok]
        if cand.size == 0:
            return out
        ox, oy, r2 = self._blockers_near(target3[:2])
        out[cand] = ~segment_blocked(pos3[cand, :2], target3[:2], ox, oy, r2)
        return out
