"""The compiled dense sensor kernels (`swarmzoo.envs.sensor_kernels`) give, bit for bit, the
numbers of the numpy formulas they replace: lidar (`dense_ray_hits` below + `wall_distances`),
camera coverage (`CoverageGrid.update` with dense occlusion) and nearest teammates (a stable
argsort). Random worlds, with the edge cases: drones inside obstacles, outside the zone, on
axis-aligned headings (near-zero ray components), inactive drones, no obstacles, ties."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.coverage import CoverageGrid
from swarmzoo.envs.lidar import CircleIndex, wall_distances
from swarmzoo.envs.sensor_kernels import coverage_dense, lidar_dense, nearest_teammates_dense
from swarmzoo.envs.sensors import SensorSuite


def dense_ray_hits(
    wx: np.ndarray, wy: np.ndarray, cc: np.ndarray, dx: np.ndarray, dy: np.ndarray
) -> np.ndarray:
    """The numpy formula of the dense path: distance along each ray to the nearest circle it
    hits (``inf`` when none), every ray of every drone against every candidate circle.

    ``wx, wy``: ``(k, n)`` centre of candidate circle ``j`` relative to drone ``n``'s ray origin;
    ``cc``: ``(k, n)`` ``wx**2 + wy**2 - r**2`` (``+inf`` marks a padding slot, never hit);
    ``dx, dy``: ``(n, R)`` unit ray directions. Returns ``(n, R)``; every ray of a drone that
    starts inside a circle reads 0.

    Along the ray ``p + t d`` the circle is hit where ``t**2 - 2 b t + cc = 0``, ``b = w.d``, so
    ``t = b - sqrt(b**2 - cc)``: no real root is a miss, ``b < 0`` is a circle behind the origin.
    """
    if wx.shape[0] == 0:
        return np.full(dx.shape, np.inf)
    b = wx[:, :, None] * dx
    b += wy[:, :, None] * dy
    disc = b * b
    disc -= cc[:, :, None]
    with np.errstate(invalid="ignore"):
        np.sqrt(disc, out=disc)  # NaN where the ray misses; fmin below skips NaN
    front = b >= 0.0
    b -= disc
    out = np.fmin.reduce(b, axis=0, where=front, initial=np.inf)
    if np.minimum.reduce(cc, axis=None) < 0.0:  # some drone starts inside a circle (rare)
        out[np.logical_or.reduce(cc < 0.0, axis=0)] = 0.0
    return out


def _world(rng: np.random.Generator, n_obstacles: int) -> tuple[float, float, np.ndarray]:
    w, h = rng.uniform(4.0, 30.0, 2)
    obs = np.column_stack(
        (
            rng.uniform(0, w, n_obstacles),
            rng.uniform(0, h, n_obstacles),
            rng.uniform(0.05, 1.5, n_obstacles),
        )
    )
    return float(w), float(h), obs


def _poses(rng, n, w, h, obs, k):
    pos = np.column_stack((rng.uniform(-1, w + 1, n), rng.uniform(-1, h + 1, n)))
    if k % 3 == 0 and len(obs):
        pos[0] = obs[0, :2] + rng.normal(0, 0.2, 2)  # often inside the obstacle
    if k % 4 == 0 and n > 1:
        pos[1] = pos[0] + rng.normal(0, 0.2, 2)  # inside a teammate's hull
    yaw = rng.uniform(-np.pi, np.pi, n)
    if k % 5 == 0:
        yaw[:] = 0.0  # rays along the axes: a ~1e-17 component in the wall formula
    active = rng.random(n) < 0.8
    return pos, yaw, active


def _lidar_numpy(pos, yaw, active, obs, n_rays, max_range, radius, half):
    """The numpy formula: every ray against obstacles and other active drones, walls, range."""
    n = len(pos)
    phase = 2.0 * np.pi * np.arange(n_rays) / n_rays
    d = np.cos(yaw[None, :, None] + np.stack((phase, phase - np.pi / 2.0))[:, None, :])
    cx = np.concatenate((obs[:, 0], pos[:, 0]))
    cy = np.concatenate((obs[:, 1], pos[:, 1]))
    r2 = np.concatenate((obs[:, 2] ** 2, np.where(active, radius * radius, -np.inf)))
    wx = cx[:, None] - pos[:, 0]
    wy = cy[:, None] - pos[:, 1]
    cc = wx * wx
    cc += wy * wy
    cc -= r2[:, None]
    cc[len(obs) + np.arange(n), np.arange(n)] = np.inf  # a drone is not its own obstacle
    ranges = dense_ray_hits(wx, wy, cc, d[0], d[1])
    np.minimum(ranges, wall_distances(pos, d, half), out=ranges)
    np.minimum(ranges, max_range, out=ranges)
    return ranges, d


@pytest.mark.parametrize("n_obstacles", [0, 5, 40])
def test_lidar_kernel_matches_the_numpy_formula_bit_for_bit(n_obstacles):
    rng = np.random.default_rng(n_obstacles)
    inside_seen = False
    for trial in range(40):
        w, h, obs = _world(rng, n_obstacles)
        n = int(rng.integers(1, 17))
        n_rays = int(rng.choice([4, 16, 32]))
        max_range, radius = float(rng.uniform(0.5, 6.0)), 0.25
        half = np.array([w / 2.0, h / 2.0])
        for k in range(10):
            pos, yaw, active = _poses(rng, n, w, h, obs, k)
            ref, d = _lidar_numpy(pos, yaw, active, obs, n_rays, max_range, radius, half)
            got = lidar_dense(
                pos, active, obs[:, 0].copy(), obs[:, 1].copy(), obs[:, 2] ** 2,
                radius * radius, d[0], d[1], half, max_range,
            )  # fmt: skip
            assert got.tobytes() == ref.tobytes(), (trial, k)
            inside_seen |= bool((ref == 0.0).all(axis=1).any())
    if n_obstacles:
        assert inside_seen  # the inside-a-circle rule was exercised


def test_suite_lidar_uses_the_kernel_and_still_sees_drones_and_walls():
    """Through `SensorSuite.lidar`: a drone 1 m east of another reads ~0.75 m on ray 0, the
    wall 2 m west reads 2 m on the opposite ray, an inactive drone is invisible."""
    s = SensorSuite((10.0, 10.0), np.zeros((0, 3)), CameraModel(), 4, 5.0, 0.25)
    pos = np.array([[2.0, 5.0], [3.0, 5.0]])
    yaw = np.zeros(2)
    r = s.lidar(pos, yaw, np.array([True, True]))
    assert r[0, 0] == pytest.approx(0.75)
    assert r[0, 2] == pytest.approx(2.0)
    r = s.lidar(pos, yaw, np.array([True, False]))
    assert r[0, 0] == pytest.approx(5.0)  # range: the inactive drone is not seen


def _dense_occlusion(circles: CircleIndex, grid: CoverageGrid):
    """The numpy dense occlusion (every camera ray against every circle) for `CoverageGrid.update`."""

    def occlusion(origins, yb):
        wx = circles.x[:, None] - origins[None, :, 0]
        wy = circles.y[:, None] - origins[None, :, 1]
        cc = wx * wx + wy * wy - circles.r2[:, None]
        return None, dense_ray_hits(wx, wy, cc, grid.ray_dx[yb], grid.ray_dy[yb])

    return occlusion


@pytest.mark.parametrize("n_obstacles", [0, 3, 40])
def test_coverage_kernel_marks_the_same_cells_as_the_numpy_update(n_obstacles):
    rng = np.random.default_rng(10 + n_obstacles)
    for trial in range(12):
        w, h, obs = _world(rng, n_obstacles)
        cell = float(rng.choice([0.1, 0.25, 0.5]))
        hfov, view = np.radians(84.0), float(rng.uniform(1.0, 4.0))
        a = CoverageGrid((w, h), obs, hfov, view, cell)
        b = CoverageGrid((w, h), obs, hfov, view, cell)
        circles = CircleIndex(obs)
        occ = _dense_occlusion(circles, b) if n_obstacles else None
        n = int(rng.integers(1, 17))
        pos = np.column_stack((rng.uniform(0, w, n), rng.uniform(0, h, n)))
        yaw = rng.uniform(-np.pi, np.pi, n)
        for k in range(30):
            pos += rng.normal(0, 0.3, pos.shape)
            if k % 7 == 0:
                pos[0] = (-0.5, h + 0.3)  # outside the zone: snaps to the border
            if k % 5 == 0 and n_obstacles:
                pos[-1] = obs[0, :2]  # inside an obstacle: sees nothing
            yaw += rng.normal(0, 0.5, n)
            active = rng.random(n) < 0.85
            got = a.update_dense(pos, yaw, active, circles)
            ref = b.update(pos[active], yaw[active], occ)
            assert got == ref, (trial, k)
            assert np.array_equal(a.coverage, b.coverage), (trial, k)
            assert a.n_seen == b.n_seen
        assert a.n_seen > 0


def test_coverage_kernel_is_what_the_suite_runs():
    assert coverage_dense is not None
    s = SensorSuite((9.0, 10.0), np.array([[4.5, 5.0, 0.5]]), CameraModel(), 16, 3.0, 0.25)
    new = s.update_coverage(np.array([[1.0, 5.0]]), np.zeros(1), np.array([True]))
    assert new > 0 and s.coverage_fraction == pytest.approx(new / np.count_nonzero(s.free_mask))
    # The cells behind the obstacle (seen from the west) stay unseen.
    g = s.coverage
    row = int(5.0 / s.cell_size)
    col_behind = int(5.3 / s.cell_size)
    assert not g[row, col_behind]
    assert s.update_coverage(np.array([[1.0, 5.0]]), np.zeros(1), np.array([False])) == 0


def _mates_numpy(pos3, active, m):
    n = len(pos3)
    out = np.zeros((n, m, 4))
    if n <= 1 or m == 0:
        return out
    diff = pos3[None, :, :] - pos3[:, None, :]
    d2 = np.add.reduce(diff * diff, axis=2)
    d2[:, ~active] = np.inf
    d2.reshape(-1)[:: n + 1] = np.inf
    k = min(m, n - 1)
    rows = np.arange(n)[:, None]
    order = np.argsort(d2, axis=1, kind="stable")[:, :k]
    valid = np.isfinite(d2[rows, order])
    out[:, :k, :3] = diff[rows, order] * valid[:, :, None]
    out[:, :k, 3] = valid
    return out


def test_teammate_kernel_matches_a_stable_argsort_bit_for_bit():
    rng = np.random.default_rng(3)
    ties = 0
    for trial in range(600):
        n, m = int(rng.integers(1, 33)), int(rng.integers(0, 6))
        pos3 = rng.uniform(0, 10, (n, 3))
        if trial % 3 == 0:
            pos3 = np.round(pos3)  # equal distances: the lower index comes first
            ties += 1
        active = rng.random(n) < rng.uniform(0.3, 1.0)
        ref = _mates_numpy(pos3, active, m)
        got = nearest_teammates_dense(pos3, active, m)
        assert got.shape == ref.shape and got.tobytes() == ref.tobytes(), trial
    assert ties > 100
