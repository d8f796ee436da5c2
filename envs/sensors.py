"""All drone sensors of the env in one object: lidar, target camera, coverage map, teammates.

`SensorSuite` is built once per world (zone and obstacles are static) and queried every step with
the drones' poses. Every query is vectorised over drones; neighbour lookups use a static obstacle
`cKDTree` (built once, used when there are many obstacles) and a per-step drone `cKDTree` only
when the swarm is large (below the threshold, all-pairs broadcasting is faster), so the cost per
drone stays flat as swarms and zones grow.

Geometry conventions: world frame x right, y up; yaw 0 = +x, counter-clockwise; lidar ray ``i`` at
``yaw + 2*pi*i/n_rays``; obstacles are vertical cylinders given as circles ``(x, y, r)``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.camera import TargetCamera, detection_range
from swarmzoo.envs.coverage import CoverageGrid
from swarmzoo.envs.lidar import CircleIndex, ray_circle_distances, wall_distances

__all__ = ["SensorSuite", "detection_range", "DRONE_TREE_MIN_N"]

# With more drones than this, drone-drone queries go through a per-step cKDTree.
DRONE_TREE_MIN_N = 48


def _as_array(name: str, value: object, shape_tail: tuple[int, ...], n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail or (n is not None and len(arr) != n):
        want = ("N",) + shape_tail if n is None else (n,) + shape_tail
        raise ValueError(f"SensorSuite: {name} has shape {arr.shape}, expected {want}")
    return arr


class SensorSuite:
    """Lidar, target detection, camera coverage and teammate sensing for a static world.

    Args:
        zone_size: ``(W, H)`` of the zone ``[0, W] x [0, H]`` in metres.
        obstacles: ``(M, 3)`` circles ``(x, y, r)``.
        camera: the camera model; its ``detection_range_m`` (derived from the marker size, see
            `swarmzoo.envs.camera.detection_range`) bounds both target detection and coverage.
        n_rays: lidar rays per drone.
        lidar_range: lidar maximum range (m); a ray that hits nothing reads this.
        drone_radius: hull radius (m) of a drone as seen by the others' lidar.
        cell_size: coverage grid cell (m).
        n_teammates: rows returned by `nearest_teammates`.
    """

    def __init__(
        self,
        zone_size: tuple[float, float],
        obstacles: np.ndarray,
        camera: CameraModel,
        n_rays: int,
        lidar_range: float,
        drone_radius: float,
        cell_size: float = 0.25,
        n_teammates: int = 3,
    ) -> None:
        w, h = (float(v) for v in zone_size)
        if not (w > 0 and h > 0):
            raise ValueError(f"SensorSuite: zone_size must be positive, got {zone_size}")
        if int(n_rays) < 1:
            raise ValueError(f"SensorSuite: n_rays must be >= 1, got {n_rays}")
        if not lidar_range > 0:
            raise ValueError(f"SensorSuite: lidar_range must be > 0, got {lidar_range}")
        if not drone_radius >= 0:
            raise ValueError(f"SensorSuite: drone_radius must be >= 0, got {drone_radius}")
        if not cell_size > 0:
            raise ValueError(f"SensorSuite: cell_size must be > 0, got {cell_size}")
        if int(n_teammates) < 0:
            raise ValueError(f"SensorSuite: n_teammates must be >= 0, got {n_teammates}")
        obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        if (obstacles[:, 2] < 0).any():
            raise ValueError("SensorSuite: obstacles radii must be >= 0")
        self.zone_size = (w, h)
        self.obstacles = obstacles
        self.n_rays = int(n_rays)
        self.lidar_range = float(lidar_range)
        self.drone_radius = float(drone_radius)
        self.n_teammates = int(n_teammates)
        self._ray_offsets = 2.0 * np.pi * np.arange(self.n_rays) / self.n_rays
        self._circles = CircleIndex(obstacles)
        self._camera = TargetCamera(camera, self._circles)
        self.detection_range = self._camera.range
        self._grid = CoverageGrid((w, h), self._circles, obstacles, camera.hfov_rad, self.detection_range, cell_size)
        self.cell_size = self._grid.cell_size
        self.free_mask = self._grid.free_mask
        self._drone_k = 8  # starting k of drone-tree lidar queries; grows on overflow

    # --- coverage -------------------------------------------------------------------------
    @property
    def coverage(self) -> np.ndarray:
        """``(ny, nx)`` bool, seen free cells (a view; do not write)."""
        return self._grid.coverage

    @property
    def coverage_fraction(self) -> float:
        """Seen free cells / free cells."""
        return self._grid.fraction

    def reset(self) -> None:
        """Clear the coverage grid (start of an episode)."""
        self._grid.reset()

    def update_coverage(self, pos: np.ndarray, yaw: np.ndarray, active: np.ndarray) -> int:
        """Mark the free cells the active drones' cameras see; returns how many are new."""
        pos = np.asarray(pos, dtype=np.float64)[:, :2]
        active = np.asarray(active, dtype=bool)
        if active.all():
            return self._grid.update(pos, np.asarray(yaw, dtype=np.float64))
        return self._grid.update(pos[active], np.asarray(yaw, dtype=np.float64)[active])

    # --- lidar ----------------------------------------------------------------------------
    def lidar(self, pos: np.ndarray, yaw: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``(N, n_rays)`` ranges against obstacles, walls and the other active drones."""
        pos = np.asarray(pos, dtype=np.float64)[:, :2]
        yaw = np.asarray(yaw, dtype=np.float64)
        active = np.asarray(active, dtype=bool)
        n = len(pos)
        if n == 0:
            return np.zeros((0, self.n_rays))
        ang = yaw[:, None] + self._ray_offsets[None, :]
        dx = np.cos(ang)
        dy = np.sin(ang)
        ox, oy, oc = self._circles.candidates(pos, self.lidar_range)
        qx, qy, qc = self._drone_candidates(pos, active)
        wx = np.concatenate((ox, qx), axis=1)
        wy = np.concatenate((oy, qy), axis=1)
        cc = np.concatenate((oc, qc), axis=1)
        ranges = ray_circle_distances(wx, wy, cc, dx, dy)
        w, h = self.zone_size
        np.minimum(ranges, wall_distances(pos[:, 0:1], pos[:, 1:2], dx, dy, w, h), out=ranges)
        np.minimum(ranges, self.lidar_range, out=ranges)
        return ranges

    def _drone_candidates(self, pos: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(wx, wy, cc)`` of the other active drones as circles, per drone (``+inf`` cc = none)."""
        n = len(pos)
        r2 = self.drone_radius * self.drone_radius
        if n <= DRONE_TREE_MIN_N:
            wx = pos[None, :, 0] - pos[:, 0:1]
            wy = pos[None, :, 1] - pos[:, 1:2]
            cc = wx * wx + wy * wy - r2
            cc[:, ~active] = np.inf
            np.fill_diagonal(cc, np.inf)
            return wx, wy, cc
        act = np.flatnonzero(active)
        if act.size == 0:
            return np.zeros((n, 0)), np.zeros((n, 0)), np.zeros((n, 0))
        tree = cKDTree(pos[act])
        bound = self.lidar_range + self.drone_radius + 1e-9
        while True:
            k = min(self._drone_k, act.size)
            d, idx = tree.query(pos, k=k, distance_upper_bound=bound)
            if k == 1:
                d, idx = d[:, None], idx[:, None]
            # k neighbours within range (one of them may be the drone itself): maybe more; grow.
            if k >= act.size or not np.isfinite(d[:, -1]).any():
                break
            self._drone_k = 2 * self._drone_k
        gid = np.append(act, -1)[idx]  # global id, -1 = padding
        ax = np.append(pos[act, 0], 0.0)
        ay = np.append(pos[act, 1], 0.0)
        wx = ax[idx] - pos[:, 0:1]
        wy = ay[idx] - pos[:, 1:2]
        cc = wx * wx + wy * wy - r2
        cc[(gid < 0) | (gid == np.arange(n)[:, None])] = np.inf
        return wx, wy, cc

    # --- camera ---------------------------------------------------------------------------
    def target_visible(
        self, pos3: np.ndarray, yaw: np.ndarray, target3: np.ndarray | None, active: np.ndarray
    ) -> np.ndarray:
        """``(N,)`` bool: the active drone's camera detects the target (range, FOV, line of sight)."""
        return self._camera.visible(
            np.asarray(pos3, dtype=np.float64), np.asarray(yaw, dtype=np.float64), target3, np.asarray(active, dtype=bool)
        )

    # --- teammates ------------------------------------------------------------------------
    def nearest_teammates(self, pos3: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``(N, n_teammates, 4)`` rows ``dx, dy, dz, valid`` of the nearest other active drones.

        Sorted by 3D distance; rows beyond the number of active teammates are all zero.
        """
        pos3 = np.asarray(pos3, dtype=np.float64)
        active = np.asarray(active, dtype=bool)
        n, m = len(pos3), self.n_teammates
        out = np.zeros((n, m, 4))
        if n == 0 or m == 0:
            return out
        rows = np.arange(n)[:, None]
        if n <= DRONE_TREE_MIN_N:
            diff = pos3[None, :, :] - pos3[:, None, :]
            d2 = np.einsum("ijk,ijk->ij", diff, diff)
            d2[:, ~active] = np.inf
            np.fill_diagonal(d2, np.inf)
            k = min(m, n - 1)
            if k <= 0:
                return out
            order = np.argsort(d2, axis=1, kind="stable")[:, :k]
            valid = np.isfinite(d2[rows, order])
            rel = diff[rows, order]
        else:
            act = np.flatnonzero(active)
            if act.size == 0:
                return out
            kq = min(m + 1, act.size)
            d, idx = cKDTree(pos3[act]).query(pos3, k=kq)
            if kq == 1:
                d, idx = d[:, None], idx[:, None]
            gid = act[idx]
            keep = gid != rows  # drop the drone itself (at most one slot per row)
            order = np.argsort(~keep, axis=1, kind="stable")[:, : min(m, kq)]
            gid = gid[rows, order]
            valid = keep[rows, order]
            rel = pos3[gid] - pos3[:, None, :]
            k = gid.shape[1]
        out[:, :k, :3] = np.where(valid[:, :, None], rel, 0.0)
        out[:, :k, 3] = valid
        return out
