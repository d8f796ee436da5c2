"""Target detection by the forward camera: range, field of view, line of sight, and the options.

The camera looks level along the drone's yaw. A target is detected when it lies within the
camera's detection range (3D distance), within ``hfov/2`` of the heading horizontally and
``vfov/2`` of the horizon vertically, and the straight segment from the drone to the target is not
cut by an obstacle cylinder (obstacles are taller than the flight altitude, so the test is 2D).

The `CameraModel` options (derivations in its docstring; all off by default) add: a facing
direction of the marker with a maximum viewing angle (deterministic); a detection probability
that falls with range and Gaussian noise on the reported offset (both drawn from the generator
the caller passes, the env's own seeded one: a fixed number of draws per call while the option
is on, so the stream never depends on what was seen; with the options off nothing is drawn).
"""

from __future__ import annotations

import math

import numpy as np
from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.geometry import wrap_angle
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


def _check_rng(rng, camera: CameraModel) -> None:
    if rng is None:
        opt = "sure_marker_px" if camera.sure_marker_px is not None else "position_noise_px"
        raise ValueError(
            f"camera.{opt}: this camera option draws random numbers, so the caller "
            f"(the env) must pass its seeded generator as rng="
        )
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected numpy.random.Generator, got {type(rng).__name__}")


class TargetCamera:
    """Visibility test of one target from many drones."""

    def __init__(self, camera: CameraModel, obstacles: CircleIndex) -> None:
        self.camera = camera
        self.range = detection_range(camera)
        self.half_hfov = camera.hfov_rad / 2.0
        self.half_vfov = camera.vfov_rad / 2.0
        self.facing_rad = (
            None if camera.marker_facing_deg is None else math.radians(camera.marker_facing_deg)
        )
        self.cos_max_view = (
            None
            if camera.max_view_angle_deg is None
            else math.cos(math.radians(camera.max_view_angle_deg))
        )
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

    def visible(
        self,
        pos3: np.ndarray,
        yaw: np.ndarray,
        target3: np.ndarray | None,
        active: np.ndarray,
        rng: np.random.Generator | None = None,
        facing_rad: float | None = None,
    ) -> np.ndarray:
        """``(N,)`` bool: drone ``n`` (active) sees the target this step.

        ``facing_rad``: the marker's facing (yaw of its normal) for this target, overriding
        ``camera.marker_facing_deg``; with neither the marker is seen from any direction.
        ``rng``: the env's generator, needed only when ``camera.sure_marker_px`` is set (one
        uniform per drone per call).
        """
        out = self._geometric(pos3, yaw, target3, active, facing_rad)
        if self.camera.sure_marker_px is not None:
            _check_rng(rng, self.camera)
            u = rng.random(len(pos3))  # always N draws: the stream does not depend on `out`
            if np.count_nonzero(out):
                out &= u < self.detect_prob(
                    np.linalg.norm(np.asarray(target3, dtype=np.float64)[None, :] - pos3, axis=1)
                )
        return out

    def detect_prob(self, dist: np.ndarray) -> np.ndarray:
        """Probability of reading the marker at 3D distance ``dist`` (within the range and
        field of view): 1 without ``sure_marker_px``, else the ramp in the marker's pixel span
        (`CameraModel`)."""
        cam = self.camera
        d = np.maximum(np.asarray(dist, dtype=np.float64), 1e-9)
        if cam.sure_marker_px is None:
            return np.ones_like(d)
        span = cam.focal_px * cam.marker_size_m / d
        return np.clip(
            (span - cam.min_marker_px) / (cam.sure_marker_px - cam.min_marker_px), 0.0, 1.0
        )

    def observe(
        self,
        pos3: np.ndarray,
        yaw: np.ndarray,
        target3: np.ndarray | None,
        active: np.ndarray,
        rng: np.random.Generator | None = None,
        facing_rad: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(visible (N,) bool, offset (N, 3))``: the detection of `visible` and the target's
        offset from the drone as the camera reports it (zeros where not visible; with
        ``camera.position_noise_px`` > 0 plus the pose-estimate noise of `CameraModel`, drawn
        from ``rng``: N x 3 normals per call)."""
        pos3 = np.asarray(pos3, dtype=np.float64)
        vis = self.visible(pos3, yaw, target3, active, rng, facing_rad)
        rel = np.zeros((len(pos3), 3))
        if target3 is None:
            return vis, rel
        rel = np.asarray(target3, dtype=np.float64)[None, :] - pos3
        sigma = self.camera.position_noise_px
        if sigma > 0:
            _check_rng(rng, self.camera)
            z = rng.standard_normal((len(pos3), 3))
            d = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
            f, s = self.camera.focal_px, self.camera.marker_size_m
            s_lat, s_depth = d * sigma / f, d * d * sigma / (f * s)
            u = rel / d[:, None]
            along = np.einsum("nk,nk->n", z, u)
            rel = rel + s_lat[:, None] * z + ((s_depth - s_lat) * along)[:, None] * u
        rel[~vis] = 0.0
        return vis, rel

    def _geometric(
        self,
        pos3: np.ndarray,
        yaw: np.ndarray,
        target3: np.ndarray | None,
        active: np.ndarray,
        facing_rad: float | None,
    ) -> np.ndarray:
        """Range, field of view, viewing angle and line of sight (no random draw)."""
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
        bearing = wrap_angle(bearing)
        elevation = np.arctan2(rel[:, 2], horiz)
        ok = (np.abs(bearing) <= self.half_hfov) & (np.abs(elevation) <= self.half_vfov)
        facing = self.facing_rad if facing_rad is None else float(facing_rad)
        if facing is not None and self.cos_max_view is not None:
            # Angle between the marker's (level) normal and the line marker -> camera.
            dist = np.sqrt(d2[cand])
            cos_view = -(rel[:, 0] * math.cos(facing) + rel[:, 1] * math.sin(facing)) / np.maximum(
                dist, 1e-12
            )
            ok &= cos_view >= self.cos_max_view - 1e-12
        cand = cand[ok]
        if cand.size == 0:
            return out
        ox, oy, r2 = self._blockers_near(target3[:2])
        out[cand] = ~segment_blocked(pos3[cand, :2], target3[:2], ox, oy, r2)
        return out
