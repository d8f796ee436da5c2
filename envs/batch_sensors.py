"""The sensors of ``B`` worlds, computed for every drone of every world in one set of calls.

Each world keeps a `swarmzoo.envs.sensors.SensorSuite` (its obstacle index, target camera and,
for large worlds, its own coverage grid). Worlds in the *dense* regime of `SensorSuite` (at most
`DRONE_TREE_MIN_N` drones and `BRUTE_FORCE_MAX_CIRCLES` obstacles: every Table I scenario) are
computed together here:

- **lidar**: every drone against its own world's obstacles and other flying drones. The
  (drone, circle) candidates of all worlds are screened by the reach test of `SensorSuite`
  (``D**2 - r**2 <= R**2 + 2 R r_max``), and only the pairs within reach are solved for every ray
  (the ray-circle formula of `swarmzoo.envs.lidar.dense_ray_hits`, term for term), then reduced
  per drone with ``fmin.reduceat``; walls by `swarmzoo.envs.lidar.wall_distances`' formula with
  each world's zone.
- **teammates**: the nearest flying teammates of each drone within its own world (the dense
  path of `SensorSuite.nearest_teammates`, over a ``(B, n, n)`` distance array).
- **coverage**: `swarmzoo.envs.batch_coverage.BatchCoverage`, whose camera rays are cast here.
- **target camera**: the range test for every drone at once; the worlds with a drone within
  range (few) run `SensorSuite.target_visible` on their own.

Every value is computed with the same floating-point operations, in the same order, as the
one-world `SensorSuite` computes it (min-reductions are exact whatever their order), so a world
reads the same sensors whatever the batch around it. Worlds outside the dense regime (large
swarms) call their `SensorSuite` one world at a time: their drones are already vectorised. So does
a batch of one world (the PettingZoo env): the suite's kernels compute the same numbers in fewer
numpy calls. `tests/test_env_vector.py` checks the two paths against each other bit for bit.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.envs.batch_coverage import BatchCoverage, max_zone_of
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.lidar import cone_rays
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
        self._lidar_cc = np.zeros(B)
        self._cam_cc = np.zeros(B)
        suite = self._suite((1.0, 1.0), np.zeros((0, 3)))
        self.detection_range = float(suite.detection_range)
        self.cell_size = suite.cell_size
        self.coverage_grids = BatchCoverage(
            B, ph.camera.hfov_rad, self.detection_range, ph.coverage_cell, max_zone_of(cfg)
        )
        self._diag = np.arange(n)
        self._all_dense = False
        self._frac = np.zeros(B)
        self._mate_ix: dict[int, tuple[np.ndarray, np.ndarray]] = {}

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
            self._lidar_cc[b] = s._lidar_reach_cc
            self._cam_cc[b] = s._cam_reach_cc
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
        m, n, R = self._m, self.n, self.n_rays
        nb = len(pos)
        d = np.cos(yaw[None, :, :, None] + self._ray_phase)  # (2, b, n, R): cos, sin
        cx = np.concatenate((self._ox[idx], pos[..., 0]), axis=1)  # (b, K) circles per world
        cy = np.concatenate((self._oy[idx], pos[..., 1]), axis=1)
        rd2 = self.drone_radius * self.drone_radius
        r2 = np.concatenate((self._or2[idx], np.where(flying, rd2, -np.inf)), axis=1)
        wx = cx[:, None, :] - pos[:, :, 0:1]  # (b, n, K)
        wy = cy[:, None, :] - pos[:, :, 1:2]
        cc = wx * wx
        cc += wy * wy
        cc -= r2[:, None, :]
        cc[:, self._diag, m + self._diag] = np.inf  # a drone is not its own obstacle
        fan = (yaw.reshape(-1), 0.0, 2.0 * np.pi / R, True)
        ranges = _ray_pairs(
            wx, wy, cc, self._lidar_cc[idx], d[0].reshape(nb * n, R), d[1].reshape(nb * n, R), fan
        ).reshape(nb, n, R)
        np.minimum(ranges, self._walls(pos, d, self.half[idx]), out=ranges)
        np.minimum(ranges, self.lidar_range, out=ranges)
        return ranges

    @staticmethod
    def _walls(pos: np.ndarray, d: np.ndarray, half: np.ndarray) -> np.ndarray:
        """`swarmzoo.envs.lidar.wall_distances` with one zone per world: ``(b, n, R)``."""
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t = np.abs(inv)
            t *= half.T[:, :, None, None]
            inv *= (pos - half[:, None, :]).transpose(2, 0, 1)[..., None]
            t -= inv
        t = np.fmin(t[0], t[1])
        np.maximum(t, 0.0, out=t)
        return t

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
        out = np.zeros((B, n, m, 4))
        if n <= 1 or m == 0:
            return out
        if n > DRONE_TREE_MIN_N:
            worlds = range(self.B) if ix is None else np.asarray(ix).tolist()
            for j, b in enumerate(worlds):
                out[j] = self.suites[b].nearest_teammates(pos3[j], alive[j])
            return out
        diff = pos3[:, None, :, :] - pos3[:, :, None, :]  # (B, n, n, 3): j - i
        d2 = np.add.reduce(diff * diff, axis=3)
        all_alive = bool(np.logical_and.reduce(alive, axis=None))
        if not all_alive:
            np.copyto(d2, np.inf, where=~alive[:, None, :])
        d2[:, self._diag, self._diag] = np.inf
        k = min(m, n - 1)
        order = np.argsort(d2, axis=2, kind="stable")[:, :, :k]
        bi, ii = self._mate_ix.get(B) or self._mate_ix.setdefault(
            B, (np.arange(B)[:, None, None], np.arange(n)[None, :, None])
        )
        if all_alive:  # every slot holds a teammate: skip the validity mask
            out[:, :, :k, :3] = diff[bi, ii, order]
            out[:, :, :k, 3] = 1.0
            return out
        valid = np.isfinite(d2[bi, ii, order])
        rel = diff[bi, ii, order]
        out[:, :, :k, :3] = rel * valid[..., None]
        out[:, :, :k, 3] = valid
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
        worlds = None if ix is None else np.asarray(ix)
        if self._all_dense:
            local, drone = np.nonzero(flying)
            world = local if worlds is None else worlds[local]
        else:
            worlds = np.arange(self.B) if worlds is None else worlds
            dense = self.dense[worlds]
            local, drone = np.nonzero(flying & dense[:, None])
            world = worlds[local]
        self.coverage_grids.update(
            world,
            pos[local, drone],
            yaw[local, drone],
            lambda rows, org, yb: self._camera_rays(world[rows], org, yb, rows),
        )
        if not self._all_dense:
            for j in np.flatnonzero(~dense).tolist():
                if flying[j].any():
                    self.suites[worlds[j]].update_coverage(pos[j], yaw[j], flying[j])
        self._refresh_fraction(worlds)

    def _camera_rays(
        self, world: np.ndarray, origins: np.ndarray, yb: np.ndarray, rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Free length of each camera ray of the drones at ``origins`` (snapped) of ``world``,
        for those with an obstacle within camera reach: ``(rows among the given, free_len)``."""
        if self._m == 0:
            return None
        wx = self._ox[world] - origins[:, 0:1]  # (r, M)
        wy = self._oy[world] - origins[:, 1:2]
        cc = wx * wx + wy * wy - self._or2[world]
        near = cc <= self._cam_cc[world][:, None]
        has = np.flatnonzero(np.logical_or.reduce(near, axis=1))
        if has.size == 0:
            return None
        g = self.coverage_grids
        fan = (g.yaw_bins[yb[has]], g.ray_start, g.ray_step, False)
        free = _ray_pairs(
            wx[has, None, :],
            wy[has, None, :],
            cc[has, None, :],
            self._cam_cc[world[has]],
            g.ray_dx[yb[has]],
            g.ray_dy[yb[has]],
            fan,
        )
        return rows[has], free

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


#: Below this many (drone, circle, ray) triples `_ray_pairs` solves them all by broadcasting
#: (fewer, larger numpy calls); the result is the same (see `_ray_dense`).
DENSE_MAX_ELEMENTS = 4096
#: Angular margin (rad) added to each circle's tangent cone: a ray farther than this outside the
#: cone misses the circle by far more than rounding, so skipping it cannot change a minimum.
CONE_MARGIN_RAD = 1e-7


def _ray_pairs(
    wx: np.ndarray,
    wy: np.ndarray,
    cc: np.ndarray,
    reach_cc: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    fan: tuple[np.ndarray, float, float, bool],
) -> np.ndarray:
    """Nearest hit per ray, solving only the (drone, circle) pairs within reach and, of each
    pair, only the rays inside the circle's tangent cone.

    ``wx, wy, cc``: ``(b, n, K)`` candidate circles per drone (`dense_ray_hits`' quantities:
    centre offset and ``D**2 - r**2``), ``reach_cc``: ``(b,)`` reach bound on ``cc``;
    ``dx, dy``: ``(b * n, R)`` ray directions; ``fan = (heading (b * n,), start, step, wrap)``:
    ray ``k`` of drone ``f`` points at ``heading[f] + start + step * k`` (``wrap``: a full
    circle, indices modulo ``R``). Each solved ray uses `dense_ray_hits`' formula term for term;
    the rays skipped miss the circle (outside its cone by more than `CONE_MARGIN_RAD`).
    Returns ``(b * n, R)``: the distance to the nearest circle each ray hits in front (``inf``
    for none; every ray of a drone that starts inside a circle reads 0).
    """
    nb, n, K = cc.shape
    R = dx.shape[1]
    if nb * n * K * R <= DENSE_MAX_ELEMENTS:
        # Circles out of every drone's reach cannot change a clipped result: drop them first.
        keep = np.logical_or.reduce(cc <= reach_cc[:, None, None], axis=(0, 1)).nonzero()[0]
        if len(keep) == 0:
            return np.full((nb * n, R), np.inf)
        if len(keep) < K:
            wx, wy, cc = wx[..., keep], wy[..., keep], cc[..., keep]
        return _ray_dense(wx, wy, cc, dx, dy)
    out = np.full(nb * n * R, np.inf)
    sel = cc <= reach_cc[:, None, None]
    drone = np.nonzero(sel.reshape(nb * n, -1))[0]
    if drone.size == 0:
        return out.reshape(nb * n, R)
    pwx, pwy, pcc = wx[sel], wy[sel], cc[sel]
    heading, start, step, wrap = fan
    d2 = pwx * pwx + pwy * pwy
    inside = pcc < 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.arcsin(np.minimum(np.sqrt((d2 - pcc) / d2), 1.0)) + CONE_MARGIN_RAD
    half[inside | ~np.isfinite(half)] = np.pi
    rel = np.arctan2(pwy, pwx) - heading[drone] - start
    if wrap:
        rel = np.remainder(rel, 2.0 * np.pi)
    else:
        rel = np.remainder(rel + start + np.pi, 2.0 * np.pi) - np.pi - start
    cone = cone_rays(rel / step, half / step, R, clip=not wrap)
    if cone is not None:
        rep, k = cone
        if wrap:
            k %= R
        f = drone[rep]
        flat = f * R + k
        dxf, dyf = dx.reshape(-1)[flat], dy.reshape(-1)[flat]
        b = pwx[rep] * dxf
        b += pwy[rep] * dyf
        disc = b * b
        disc -= pcc[rep]
        with np.errstate(invalid="ignore"):
            np.sqrt(disc, out=disc)  # NaN where the ray misses; fmin below skips NaN
        front = b >= 0.0
        b -= disc
        b[~front] = np.nan
        np.fmin.at(out, flat, b)
    out = out.reshape(nb * n, R)
    if inside.any():  # some drone starts inside a circle (rare)
        out[np.unique(drone[inside])] = 0.0
    return out


def _ray_dense(
    wx: np.ndarray, wy: np.ndarray, cc: np.ndarray, dx: np.ndarray, dy: np.ndarray
) -> np.ndarray:
    """`_ray_pairs` for small batches: every ray against every candidate circle (the formula of
    `swarmzoo.envs.lidar.dense_ray_hits`). Circles out of reach or outside a ray's cone cannot
    change a result that the caller clips to the sensor's range, so both paths agree."""
    nb, n, _ = cc.shape
    R = dx.shape[1]
    b = wx[..., None] * dx.reshape(nb, n, 1, R)
    b += wy[..., None] * dy.reshape(nb, n, 1, R)
    disc = b * b
    disc -= cc[..., None]
    with np.errstate(invalid="ignore"):
        np.sqrt(disc, out=disc)  # NaN where the ray misses; fmin below skips NaN
    front = b >= 0.0
    b -= disc
    out = np.fmin.reduce(b, axis=2, where=front, initial=np.inf).reshape(nb * n, R)
    if np.minimum.reduce(cc, axis=None) < 0.0:  # some drone starts inside a circle (rare)
        out[np.logical_or.reduce(cc < 0.0, axis=2).reshape(-1)] = 0.0
    return out
