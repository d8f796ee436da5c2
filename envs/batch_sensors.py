"""The sensors of ``B`` worlds, computed for every drone of every world in one set of calls.

Each world keeps a `swarmzoo.envs.sensors.SensorSuite` (its obstacle index, target camera and,
for large worlds, its own coverage grid). Worlds in the *dense* regime of `SensorSuite` (at most
`DRONE_TREE_MIN_N` drones and `BRUTE_FORCE_MAX_CIRCLES` obstacles: every Table I scenario) are
computed together here, by the compiled kernels the one-world suite runs
(`swarmzoo.envs.sensor_kernels`), looping over the worlds inside one call:

- **lidar**: every ray of every drone against its own world's obstacles (a row of a ``(B, M)``
  array, padded with circles of ``r**2 = -inf`` that are never hit) and other flying drones,
  then its zone's walls (`sensor_kernels.lidar_batch`).
- **teammates**: the nearest flying teammates of each drone within its own world
  (`sensor_kernels.nearest_teammates_batch`).
- **coverage**: `swarmzoo.envs.batch_coverage.BatchCoverage` (`sensor_kernels.coverage_batch`).
- **target camera**: the range test for every drone at once; the worlds with a drone within
  range (few) run `SensorSuite.target_visible` on their own.

The ray directions (``cos`` / ``sin``) are computed by numpy for all worlds at once, as the suite
computes them for one, so a world reads the same sensors whatever the batch around it. Worlds
outside the dense regime (large swarms) call their `SensorSuite` one world at a time: their
drones are already vectorised (KD-tree pairs). So does a batch of one world (the PettingZoo env).
`tests/test_env_vector.py` checks the batch against one-world envs bit for bit, and
`tests/test_env_sensor_kernels.py` the kernels against the numpy formulas.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.envs.batch_coverage import BatchCoverage
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.sensor_kernels import lidar_batch, nearest_teammates_batch
from swarmzoo.envs.sensors import DRONE_TREE_MIN_N, SensorSuite


class BatchSensors:
    """Lidar, teammates, coverage and target camera of ``B`` worlds of ``n`` drones."""

    def __init__(self, n_worlds: int, n: int, cfg: ScenarioConfig) -> None:
        ph = cfg.physics
        self.B, self.n, self.ph = B, n, _ = int(n_worlds), int(n), ph
        self.n_rays = int(ph.lidar_rays)
        self.lidar_range = float(ph.lidar_range)
        self.drone_radius = float(ph.drone_radius)
        self.n_teammates = int(ph.n_teammates)
        off = 2.0 * np.pi * np.arange(self.n_rays) / self.n_rays
        self._ray_phase = np.stack((off, off - np.pi / 2.0))[:, None, None, :]  # (2, 1, 1, R)
        self.suites: list[SensorSuite | None] = [None] * B
        self._keys: list[tuple | None] = [None] * B
        self.dense = np.zeros(B, dtype=bool)
        self.half = np.ones((B, 2))
        self._m = 0
        self._ox = np.zeros((B, 0))
        self._oy = np.zeros((B, 0))
        self._or2 = np.zeros((B, 0))
        suite = self._suite((1.0, 1.0), np.zeros((0, 3)))
        self.detection_range = float(suite.detection_range)
        self.cell_size = suite.cell_size
        self.coverage_grids = BatchCoverage(
            B, ph.camera.hfov_rad, self.detection_range, ph.coverage_cell, cfg.largest_zone
        )
        self._all_dense = False
        self._frac = np.zeros(B)

    def _suite(self, zone: tuple[float, float], obstacles: np.ndarray) -> SensorSuite:
        ph = self.ph
        return SensorSuite(
            zone,
            obstacles,
            ph.camera,
            ph.lidar_rays,
            ph.lidar_range,
            ph.drone_radius,
            ph.coverage_cell,
            ph.n_teammates,
        )

    # ---- worlds -----------------------------------------------------------------------------

    def set_world(self, b: int, zone: tuple[float, float], obstacles: np.ndarray) -> None:
        """World ``b`` starts an episode in ``zone`` with ``obstacles`` (nothing seen yet)."""
        key = (zone, obstacles.tobytes())
        if key != self._keys[b]:
            s = self.suites[b] = self._suite(zone, obstacles)
            self._keys[b] = key
            c = s._circles
            # A single world runs its suite's own kernels (the same numbers, fewer calls).
            self.dense[b] = s._dense(self.n) and self.B > 1
            self.half[b] = s._half_size
            if c.n > self._m:
                grow = c.n - self._m
                self._ox = np.pad(self._ox, ((0, 0), (0, grow)))
                self._oy = np.pad(self._oy, ((0, 0), (0, grow)))
                self._or2 = np.pad(self._or2, ((0, 0), (0, grow)), constant_values=-np.inf)
                self._m = c.n
            # Padding slots: r**2 = -inf gives cc = +inf, never within reach, never hit.
            self._ox[b], self._oy[b], self._or2[b] = 0.0, 0.0, -np.inf
            self._ox[b, : c.n], self._oy[b, : c.n], self._or2[b, : c.n] = c.x, c.y, c.r2
            self.coverage_grids.set_world(b, zone, s.free_mask)
        else:
            self.coverage_grids.reset_world(b)
        self.suites[b].reset()
        self._all_dense = bool(self.dense.all())
        self._refresh_fraction(np.array([b]))

    def coverage_fraction(self) -> np.ndarray:
        """``(B,)`` seen free cells / free cells (do not write; updated by `update_coverage`)."""
        return self._frac

    def _refresh_fraction(self, worlds: np.ndarray | None = None) -> None:
        g = self.coverage_grids
        if worlds is None:
            np.divide(g.n_seen, g.n_free_safe, out=self._frac)
        else:
            self._frac[worlds] = g.n_seen[worlds] / g.n_free_safe[worlds]
        if g.any_empty:
            self._frac[g.n_free == 0] = 1.0
        if not self._all_dense:
            for b in np.flatnonzero(~self.dense).tolist():
                if self.suites[b] is not None:
                    self._frac[b] = self.suites[b].coverage_fraction

    def coverage(self, b: int) -> np.ndarray:
        """World ``b``'s ``(ny, nx)`` seen cells."""
        if self.dense[b]:
            return self.coverage_grids.coverage(b)
        return self.suites[b].coverage

    # ---- lidar ------------------------------------------------------------------------------

    def lidar(
        self, pos: np.ndarray, yaw: np.ndarray, flying: np.ndarray, ix: np.ndarray | None = None
    ) -> np.ndarray:
        """``(b, n, n_rays)`` ranges against obstacles, walls and the other flying drones, for
        worlds ``ix`` (all when None; the arrays hold those worlds' rows)."""
        sel = slice(None) if ix is None else ix
        if self._all_dense:
            return self._lidar_dense(pos, yaw, flying, sel)
        if self.B == 1:
            return self.suites[0].lidar(pos[0], yaw[0], flying[0])[None]
        dense = self.dense[sel]
        worlds = np.arange(self.B) if ix is None else np.asarray(ix)
        out = np.empty((len(pos), self.n, self.n_rays))
        k = np.flatnonzero(dense)
        if k.size:
            out[k] = self._lidar_dense(pos[k], yaw[k], flying[k], worlds[k])
        for j in np.flatnonzero(~dense).tolist():
            out[j] = self.suites[worlds[j]].lidar(pos[j], yaw[j], flying[j])
        return out

    def _lidar_dense(
        self, pos: np.ndarray, yaw: np.ndarray, flying: np.ndarray, idx: slice | np.ndarray
    ) -> np.ndarray:
        """Worlds ``idx``' lidar (`swarmzoo.envs.sensor_kernels.lidar_batch`: a one-world
        suite's kernel, world after world, against each world's padded obstacle row)."""
        d = np.cos(yaw[None, :, :, None] + self._ray_phase)  # (2, b, n, R): cos, sin
        out = np.empty((len(pos), self.n, self.n_rays))
        lidar_batch(
            np.arange(len(pos)), pos, flying, self._ox[idx], self._oy[idx], self._or2[idx],
            self.drone_radius * self.drone_radius, d[0], d[1], self.half[idx],
            self.lidar_range, out,
        )  # fmt: skip
        return out

    # ---- teammates --------------------------------------------------------------------------

    def nearest_teammates(
        self, pos3: np.ndarray, alive: np.ndarray, ix: np.ndarray | None = None
    ) -> np.ndarray:
        """``(b, n, n_teammates, 4)`` rows ``dx, dy, dz, valid`` of the nearest other alive
        drones of the same world (sorted by 3D distance; missing rows all zero), for worlds
        ``ix`` (all when None)."""
        B, n, m = len(pos3), self.n, self.n_teammates
        if self.B == 1:
            return self.suites[0].nearest_teammates(pos3[0], alive[0])[None]
        if n <= DRONE_TREE_MIN_N:
            return nearest_teammates_batch(pos3, alive, m)
        out = np.zeros((B, n, m, 4))
        worlds = range(self.B) if ix is None else np.asarray(ix).tolist()
        for j, b in enumerate(worlds):
            out[j] = self.suites[b].nearest_teammates(pos3[j], alive[j])
        return out

    # ---- coverage ---------------------------------------------------------------------------

    def update_coverage(
        self, pos: np.ndarray, yaw: np.ndarray, flying: np.ndarray, ix: np.ndarray | None = None
    ) -> None:
        """Mark the free cells the flying drones' cameras see, in worlds ``ix`` (all when
        None; the arrays hold those worlds' rows)."""
        if self.B == 1:
            self.suites[0].update_coverage(pos[0], yaw[0], flying[0])
            self._frac[0] = self.suites[0].coverage_fraction
            return
        worlds = np.arange(self.B) if ix is None else np.asarray(ix)
        dense = self.dense[worlds]
        local = np.flatnonzero(dense & np.logical_or.reduce(flying, axis=1))
        self.coverage_grids.update(
            local, worlds[local], pos, yaw, flying, (self._ox, self._oy, self._or2)
        )
        if not self._all_dense:
            for j in np.flatnonzero(~dense).tolist():
                if flying[j].any():
                    self.suites[worlds[j]].update_coverage(pos[j], yaw[j], flying[j])
        self._refresh_fraction(worlds)

    # ---- target camera ----------------------------------------------------------------------

    def target_visible(
        self,
        pos3: np.ndarray,
        yaw: np.ndarray,
        flying: np.ndarray,
        targets: np.ndarray,
        has_target: np.ndarray,
        ix: np.ndarray | None = None,
    ) -> np.ndarray:
        """``(b, n)`` bool: the flying drone's camera detects its world's target (exact camera;
        see `SensorSuite.target_visible`), for worlds ``ix`` (all when None)."""
        if self.B == 1:
            if not has_target[0]:
                return np.zeros(flying.shape, dtype=bool)
            return self.suites[0].target_visible(pos3[0], yaw[0], targets[0], flying[0])[None]
        worlds = np.arange(self.B) if ix is None else np.asarray(ix)
        out = np.zeros(flying.shape, dtype=bool)
        rel = targets[:, None, :] - pos3
        d2 = np.add.reduce(rel * rel, axis=2)
        r = self.detection_range
        near = flying & (d2 <= r * r) & has_target[:, None]
        for j in np.flatnonzero(np.logical_or.reduce(near, axis=1)).tolist():
            out[j] = self.suites[worlds[j]].target_visible(pos3[j], yaw[j], targets[j], flying[j])
        return out
