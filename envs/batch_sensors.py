"""The sensors of ``B`` worlds, computed for every drone of every world in one set of calls.

Each world keeps a `swarmzoo.envs.sensors.SensorSuite` (its obstacle index, target camera and,
for large worlds, its own coverage grid). Which path computes a world's sensors is the rule of
`swarmzoo.envs.sensors.sensor_path`, the one the suite follows too. Worlds on its `BATCH` path
(at most `DRONE_TREE_MIN_N` drones and `BRUTE_FORCE_MAX_CIRCLES` obstacles, in a batch of
several worlds: every Table I scenario of the vector env) are computed together here, by the
compiled kernels the one-world suite runs (`swarmzoo.envs.sensor_kernels`), looping over the
worlds inside one call:

- **lidar**: every ray of every drone against its own world's obstacles (a row of a ``(B, M)``
  array, padded with circles of ``r**2 = -inf`` that are never hit) and other flying drones,
  then its zone's walls (`sensor_kernels.lidar_batch`).
- **teammates**: the nearest flying teammates of each drone within its own world
  (`sensor_kernels.nearest_teammates_batch`).
- **coverage**: `swarmzoo.envs.batch_coverage.BatchCoverage` (`sensor_kernels.coverage_batch`).
- **target camera**: the range test for every drone at once; the worlds with a drone within
  range (few) run `SensorSuite.target_visible` on their own.

The ray directions (``cos`` / ``sin``) are computed by numpy for all worlds at once, as the suite
computes them for one, so a world reads the same sensors whatever the batch around it. The other
worlds call their `SensorSuite` one world at a time, which computes them on the path
`sensor_path` gives one world: `TREE` (large swarms or many obstacles: the drones are already
vectorised, KD-tree pairs) or `DENSE` (a batch of one world, the PettingZoo env: the suite's own
compiled kernels, the same numbers in fewer calls).
`tests/test_env_vector.py` checks the batch against one-world envs bit for bit, and
`tests/test_env_sensor_kernels.py` the kernels against the numpy formulas.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.envs.batch_coverage import BatchCoverage
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.sensor_kernels import lidar_batch, nearest_teammates_batch
from swarmzoo.envs.sensors import BATCH, SensorSuite, sensor_path


class BatchSensors:
    """Lidar, teammates, coverage and target camera of ``B`` worlds of ``n`` drones.

    A batch of one world (the PettingZoo env) that `sensor_path` does not batch (it never
    batches a lone world) hands every call straight to that world's suite, whose answer needs
    no gathering.
    """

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
        self._worlds = np.arange(B)
        self.batched = np.zeros(B, dtype=bool)  # world b's lidar and coverage: the batch kernels
        self._mates_batched = sensor_path(n, None, B) == BATCH  # every world's teammates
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
        self._all_batched = self._any_batched = False
        self._lone: SensorSuite | None = None  # the suite of a one-world batch's world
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
            c = s.circles
            self.batched[b] = sensor_path(self.n, c, self.B) == BATCH
            self.half[b] = s.half_size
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
        self._all_batched = bool(self.batched.all())
        self._any_batched = bool(self.batched.any())
        self._lone = self.suites[0] if self.B == 1 and not self._any_batched else None
        self._refresh_fraction(np.array([b]))

    def coverage_fraction(self) -> np.ndarray:
        """``(B,)`` seen free cells / free cells (do not write; updated by `update_coverage`)."""
        return self._frac

    def _refresh_fraction(self, worlds: np.ndarray) -> None:
        """Re-read the coverage fractions of worlds ``worlds``: from the batch grids' counts
        for the batched worlds, from their own suites for the others."""
        g = self.coverage_grids
        if self._any_batched:
            self._frac[worlds] = g.n_seen[worlds] / g.n_free_safe[worlds]
            if g.any_empty:
                self._frac[g.n_free == 0] = 1.0
        if not self._all_batched:
            for _, b in self._own_rows(worlds):
                self._frac[b] = self.suites[b].coverage_fraction

    def _own_rows(self, worlds: np.ndarray) -> list[tuple[int, int]]:
        """``(row, world)`` of the worlds of ``worlds`` whose lidar and coverage their own suite
        computes (rows: positions in ``worlds``)."""
        if not self._any_batched:
            return list(enumerate(worlds.tolist()))
        rows = np.flatnonzero(~self.batched[worlds])
        return list(zip(rows.tolist(), worlds[rows].tolist()))

    def coverage(self, b: int) -> np.ndarray:
        """World ``b``'s ``(ny, nx)`` seen cells."""
        if self.batched[b]:
            return self.coverage_grids.coverage(b)
        return self.suites[b].coverage

    # ---- lidar ------------------------------------------------------------------------------

    def lidar(
        self, pos: np.ndarray, yaw: np.ndarray, flying: np.ndarray, ix: np.ndarray | None = None
    ) -> np.ndarray:
        """``(b, n, n_rays)`` ranges against obstacles, walls and the other flying drones, for
        worlds ``ix`` (all when None; the arrays hold those worlds' rows)."""
        if self._all_batched:
            return self._lidar_batch(pos, yaw, flying, slice(None) if ix is None else ix)
        if self._lone is not None:
            return self._lone.lidar(pos[0], yaw[0], flying[0])[None]
        worlds = self._worlds if ix is None else np.asarray(ix)
        out = np.empty((len(pos), self.n, self.n_rays))
        if self._any_batched:
            k = np.flatnonzero(self.batched[worlds])
            if k.size:
                out[k] = self._lidar_batch(pos[k], yaw[k], flying[k], worlds[k])
        for j, b in self._own_rows(worlds):
            out[j] = self.suites[b].lidar(pos[j], yaw[j], flying[j])
        return out

    def _lidar_batch(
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
        if self._mates_batched:
            return nearest_teammates_batch(pos3, alive, m)
        if self._lone is not None:
            return self._lone.nearest_teammates(pos3[0], alive[0])[None]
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
        if self._lone is not None:
            self._lone.update_coverage(pos[0], yaw[0], flying[0])
            self._frac[0] = self._lone.coverage_fraction
            return
        worlds = self._worlds if ix is None else np.asarray(ix)
        if self._any_batched:
            local = np.flatnonzero(self.batched[worlds] & np.logical_or.reduce(flying, axis=1))
            self.coverage_grids.update(
                local, worlds[local], pos, yaw, flying, (self._ox, self._oy, self._or2)
            )
        if not self._all_batched:
            for j, b in self._own_rows(worlds):
                if flying[j].any():
                    self.suites[b].update_coverage(pos[j], yaw[j], flying[j])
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
        if self._lone is not None:
            if not has_target[0]:
                return np.zeros(flying.shape, dtype=bool)
            return self._lone.target_visible(pos3[0], yaw[0], targets[0], flying[0])[None]
        # The range test of every drone at once: only worlds with a drone in range ask the camera.
        worlds = self._worlds if ix is None else np.asarray(ix)
        out = np.zeros(flying.shape, dtype=bool)
        rel = targets[:, None, :] - pos3
        d2 = np.add.reduce(rel * rel, axis=2)
        r = self.detection_range
        near = flying & (d2 <= r * r) & has_target[:, None]
        for j in np.flatnonzero(np.logical_or.reduce(near, axis=1)).tolist():
            out[j] = self.suites[worlds[j]].target_visible(pos3[j], yaw[j], targets[j], flying[j])
        return out
