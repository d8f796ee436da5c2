"""All drone sensors of the env in one object: lidar, target camera, coverage map, teammates.

`SensorSuite` is built once per world (zone and obstacles are static) and queried every step with
the drones' poses. Every query is vectorised over drones; neighbour lookups use a static obstacle
`cKDTree` (built once, used when there are many obstacles) and a per-step drone `cKDTree` only
when the swarm is large (below the threshold, all-pairs compiled loops are faster), so the cost
per drone stays flat as swarms and zones grow. Which of these paths computes a sensor is
`sensor_path`'s rule, the one rule the suite and the batched sensors of many worlds
(`swarmzoo.envs.batch_sensors.BatchSensors`) both follow.

Geometry conventions: world frame x right, y up; yaw 0 = +x, counter-clockwise; lidar ray ``i`` at
``yaw + 2*pi*i/n_rays``; obstacles are vertical cylinders given as circles ``(x, y, r)``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.camera import TargetCamera, detection_range
from swarmzoo.envs.coverage import CoverageGrid
from swarmzoo.envs.lidar import CircleIndex, fan_pair_hits, wall_distances
from swarmzoo.envs.sensor_kernels import lidar_dense, nearest_teammates_dense

__all__ = [
    "BATCH",
    "DENSE",
    "DRONE_TREE_MIN_N",
    "TREE",
    "SensorSuite",
    "detection_range",
    "sensor_path",
]

# With more drones than this (or more obstacles than `lidar.BRUTE_FORCE_MAX_CIRCLES`), neighbour
# queries go through KD-trees and sparse (drone, circle) pairs; below, all-pairs compiled loops
# are faster (measured: numpy call overhead dominates for small arrays).
DRONE_TREE_MIN_N = 32

#: The paths that compute a sensor (`sensor_path`); all three give the same numbers.
BATCH, DENSE, TREE = "batch", "dense", "tree"


def sensor_path(n_drones: int, circles: CircleIndex | None = None, n_worlds: int = 1) -> str:
    """How a sensor of a world of ``n_drones`` drones is computed, in a batch of ``n_worlds``.

    ``circles``: the world's obstacles, for the sensors whose rays they stop (lidar, camera
    coverage); None for the teammates sensor (drones only). Returns

    - `TREE` with more than `DRONE_TREE_MIN_N` drones, or more obstacles than
      `swarmzoo.envs.lidar.CircleIndex.brute_force` allows: KD-tree (drone, circle) and drone
      pairs, in numpy (`SensorSuite`), whose cost grows with the pairs near each other, not with
      drones x circles x rays;
    - else `BATCH` in a batch of several worlds: the compiled kernels that loop over every such
      world of the batch in one call (`swarmzoo.envs.batch_sensors.BatchSensors`);
    - else `DENSE`: the one-world compiled kernels (`SensorSuite`), every ray against every
      circle and all drone pairs.

    The compiled kernels of `BATCH` and `DENSE` run the same loop per world, so a world reads
    the same sensors whatever the batch around it (`tests/test_env_vector.py`).
    """
    if n_drones > DRONE_TREE_MIN_N or (circles is not None and not circles.brute_force):
        return TREE
    return BATCH if n_worlds > 1 else DENSE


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

    All per-step methods take arrays over all ``N`` drones plus an ``active`` mask; inactive
    drones are invisible to the others and see nothing (their lidar rows are still computed).
    Construction validates its arguments; per-step inputs come from the env's own world state
    and are not re-validated (that would cost more than the sensing at small swarm sizes).
    Coverage accuracy and the stencil method are described in `swarmzoo.envs.coverage`.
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
        obstacles = np.asarray(obstacles, dtype=np.float64)
        if obstacles.size == 0:
            obstacles = np.zeros((0, 3))
        if obstacles.ndim != 2 or obstacles.shape[1] != 3:
            raise ValueError(f"SensorSuite: obstacles has shape {obstacles.shape}, expected (M, 3)")
        if (obstacles[:, 2] < 0).any():
            raise ValueError("SensorSuite: obstacle radii must be >= 0")
        self.zone_size = (w, h)
        self.obstacles = obstacles
        self.n_rays = int(n_rays)
        self.lidar_range = float(lidar_range)
        self.drone_radius = float(drone_radius)
        self.n_teammates = int(n_teammates)
        offsets = 2.0 * np.pi * np.arange(self.n_rays) / self.n_rays
        self._ray_phase = np.stack((offsets, offsets - np.pi / 2.0))[:, None, :]  # (2, 1, R)
        self.half_size = np.array([w / 2.0, h / 2.0])  # (W / 2, H / 2): the walls' formula
        self.circles = CircleIndex(obstacles)
        self._camera = TargetCamera(camera, self.circles)
        # The camera's recognition range (derived from the marker size in CameraModel, see
        # camera.detection_range) is also how far the coverage map counts ground as seen.
        self.detection_range = self._camera.range
        self._grid = CoverageGrid(
            (w, h), obstacles, camera.hfov_rad, self.detection_range, cell_size
        )
        self.cell_size = self._grid.cell_size
        self.free_mask = self._grid.free_mask
        self._pair_reach = max(self.lidar_range, self.detection_range + self.cell_size)
        self._pairs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._tree_key: np.ndarray | None = None
        self._tree: cKDTree | None = None
        self._rows: dict[int, np.ndarray] = {}

    # --- shared helpers -------------------------------------------------------------------
    def _drone_tree(self, pos: np.ndarray) -> cKDTree:
        """2D KD-tree of all drones, reused while the positions do not change (one per step)."""
        if self._tree is None or self._tree_key is None or not np.array_equal(self._tree_key, pos):
            self._tree_key = pos.copy()
            self._tree = cKDTree(self._tree_key)
            self._pairs = None
        return self._tree

    def _obstacle_pairs(self, pos: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """(drone, obstacle) pairs within ``reach`` (+ radius), one tree query per step for all uses."""
        tree = self._drone_tree(pos)
        if self._pairs is None:
            self._pairs = self.circles.pairs(tree, self._pair_reach)
        i, j, d = self._pairs
        if reach >= self._pair_reach:
            return i, j
        keep = d <= reach + self.circles.max_r + 1e-9
        return i[keep], j[keep]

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
        yaw = np.asarray(yaw, dtype=np.float64)
        active = np.asarray(active, dtype=bool)
        grid = self._grid
        if sensor_path(len(pos), self.circles) == DENSE:  # every ray against every obstacle
            return grid.update_dense(pos, yaw, active, self.circles)
        all_pos = pos
        if not np.logical_and.reduce(active):
            pos, yaw = pos[active], yaw[active]
        if len(pos) == 0 or self.circles.n == 0:
            return grid.update(pos, yaw, None)
        # Pairs from the true positions, with a margin for the snap to the stencil origin.
        pi, pj = self._obstacle_pairs(all_pos, self.detection_range + grid.cell_size)
        local = np.cumsum(active) - 1
        keep = active[pi]
        pi, pj = local[pi[keep]], pj[keep]

        def occlusion(origins: np.ndarray, yb: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
            if len(pi) == 0:
                return None
            c = self.circles
            wx = c.x[pj] - origins[pi, 0]
            wy = c.y[pj] - origins[pi, 1]
            free_len = fan_pair_hits(
                len(origins),
                pi,
                wx,
                wy,
                c.r2[pj],
                grid.yaw_bins[yb],
                grid.ray_start,
                grid.ray_step,
                grid.n_rays,
                wrap=False,
            )
            rows = np.unique(pi)
            return rows, free_len[rows]

        return grid.update(pos, yaw, occlusion)

    # --- lidar ----------------------------------------------------------------------------
    def lidar(self, pos: np.ndarray, yaw: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``(N, n_rays)`` ranges against obstacles, walls and the other active drones."""
        pos = np.ascontiguousarray(np.asarray(pos, dtype=np.float64)[:, :2])
        yaw = np.asarray(yaw, dtype=np.float64)
        active = np.asarray(active, dtype=bool)
        n = len(pos)
        if n == 0:
            return np.zeros((0, self.n_rays))
        # cos of (angle, angle - pi/2) = (dx, dy) in one call
        d = np.cos(yaw[None, :, None] + self._ray_phase)
        if sensor_path(n, self.circles) == DENSE:  # one compiled loop
            c = self.circles
            rd2 = self.drone_radius * self.drone_radius
            return lidar_dense(
                pos, active, c.x, c.y, c.r2, rd2, d[0], d[1], self.half_size, self.lidar_range
            )
        else:
            ranges = self._lidar_pairs(pos, yaw, active)
        np.minimum(ranges, wall_distances(pos, d, self.half_size), out=ranges)
        np.minimum(ranges, self.lidar_range, out=ranges)
        return ranges

    def _lidar_pairs(self, pos: np.ndarray, yaw: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Rays against the obstacles and active drones found near each drone by KD-trees."""
        c = self.circles
        tree = self._drone_tree(pos)
        oi, oj = self._obstacle_pairs(pos, self.lidar_range)
        dp = tree.query_pairs(self.lidar_range + self.drone_radius + 1e-9, output_type="ndarray")
        di = np.concatenate((dp[:, 0], dp[:, 1]))
        dj = np.concatenate((dp[:, 1], dp[:, 0]))
        keep = active[dj]
        di, dj = di[keep], dj[keep]
        i = np.concatenate((oi, di))
        wx = np.concatenate((c.x[oj], pos[dj, 0])) - pos[i, 0]
        wy = np.concatenate((c.y[oj], pos[dj, 1])) - pos[i, 1]
        r2 = np.concatenate((c.r2[oj], np.full(len(dj), self.drone_radius * self.drone_radius)))
        step = 2.0 * np.pi / self.n_rays
        return fan_pair_hits(len(pos), i, wx, wy, r2, yaw, 0.0, step, self.n_rays, wrap=True)

    # --- camera ---------------------------------------------------------------------------
    def target_visible(
        self,
        pos3: np.ndarray,
        yaw: np.ndarray,
        target3: np.ndarray | None,
        active: np.ndarray,
        rng: np.random.Generator | None = None,
        facing_rad: float | None = None,
    ) -> np.ndarray:
        """``(N,)`` bool: the active drone's camera detects the target (range, FOV, line of
        sight; with the camera's options also viewing angle and detection probability).

        ``rng`` (the env's seeded generator) is needed only when the camera draws random numbers
        (``camera.deterministic`` is False); ``facing_rad`` overrides the camera's
        ``marker_facing_deg`` for this target. The defaults reproduce the v1 sensor exactly.
        """
        return self._camera.visible(
            np.asarray(pos3, dtype=np.float64),
            np.asarray(yaw, dtype=np.float64),
            target3,
            np.asarray(active, dtype=bool),
            rng,
            facing_rad,
        )

    def target_observation(
        self,
        pos3: np.ndarray,
        yaw: np.ndarray,
        target3: np.ndarray | None,
        active: np.ndarray,
        rng: np.random.Generator | None = None,
        facing_rad: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(visible (N,), offset (N, 3))``: `target_visible` plus the target's offset from each
        drone as its camera reports it (zeros where not visible; noisy with
        ``camera.position_noise_px``), for the observation's ``target`` field."""
        return self._camera.observe(
            np.asarray(pos3, dtype=np.float64),
            np.asarray(yaw, dtype=np.float64),
            target3,
            np.asarray(active, dtype=bool),
            rng,
            facing_rad,
        )

    @property
    def camera_is_deterministic(self) -> bool:
        """True when the camera needs no generator (no detection ramp, no position noise)."""
        return self._camera.camera.deterministic

    # --- teammates ------------------------------------------------------------------------
    def nearest_teammates(self, pos3: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``(N, n_teammates, 4)`` rows ``dx, dy, dz, valid`` of the nearest other active drones.

        Sorted by 3D distance; rows beyond the number of active teammates are all zero.
        """
        pos3 = np.asarray(pos3, dtype=np.float64)
        active = np.asarray(active, dtype=bool)
        n, m = len(pos3), self.n_teammates
        if sensor_path(n) == DENSE:  # all pairs, compiled
            return nearest_teammates_dense(pos3, active, m)
        out = np.zeros((n, m, 4))
        if m == 0:
            return out
        rows = self._rows.get(n)
        if rows is None:
            rows = self._rows[n] = np.arange(n)[:, None]
        act = np.flatnonzero(active)
        if act.size == 0:
            return out
        kq = min(m + 1, act.size)
        _, idx = cKDTree(pos3[act]).query(pos3, k=kq)
        gid = act[idx.reshape(n, kq)]
        # Drop the drone itself (at most one slot per row): slot c is taken from column
        # c + (number of self slots in columns <= c).
        k = min(m, kq)
        is_self = gid == rows
        cols = np.arange(k) + np.cumsum(is_self, axis=1)[:, :k]
        valid = cols < kq  # fewer active drones than slots: the last one may run out
        np.minimum(cols, kq - 1, out=cols)
        gid = gid[rows, cols]
        valid &= gid != rows
        rel = pos3[gid] - pos3[:, None, :]
        out[:, :k, :3] = rel * valid[:, :, None]
        out[:, :k, 3] = valid
        return out
