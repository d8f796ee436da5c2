"""Geometry of the sensors against hand-computed cases and brute-force references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.sensors import DRONE_TREE_MIN_N, SensorSuite, detection_range

CAM = CameraModel()
HALF_HFOV = CAM.hfov_rad / 2.0
HALF_VFOV = CAM.vfov_rad / 2.0


def suite(
    zone=(10.0, 10.0), obstacles=(), n_rays=4, lidar_range=5.0, drone_radius=0.3, **kw
) -> SensorSuite:
    return SensorSuite(
        zone, np.asarray(obstacles, dtype=float), CAM, n_rays, lidar_range, drone_radius, **kw
    )


def ones(n: int) -> np.ndarray:
    return np.ones(n, dtype=bool)


# --- reference implementations (slow, obviously correct) --------------------------------------
def ref_ray(p, theta, circles, zone, max_range):
    """One ray: nearest of walls and circles by solving each intersection separately."""
    dx, dy = math.cos(theta), math.sin(theta)
    best = max_range
    for comp, pc, size in ((dx, p[0], zone[0]), (dy, p[1], zone[1])):
        if comp > 0:
            best = min(best, (size - pc) / comp)
        elif comp < 0:
            best = min(best, -pc / comp)
    for cx, cy, r in circles:
        wx, wy = cx - p[0], cy - p[1]
        if wx * wx + wy * wy <= r * r:
            return 0.0
        b = wx * dx + wy * dy
        disc = b * b - (wx * wx + wy * wy - r * r)
        if disc >= 0 and b > 0:
            best = min(best, b - math.sqrt(disc))
    return best


def ref_lidar(pos, yaw, active, obstacles, zone, n_rays, max_range, drone_r):
    out = np.empty((len(pos), n_rays))
    for n in range(len(pos)):
        circles = [tuple(o) for o in obstacles]
        circles += [
            (pos[j, 0], pos[j, 1], drone_r) for j in range(len(pos)) if j != n and active[j]
        ]
        for k in range(n_rays):
            out[n, k] = ref_ray(pos[n], yaw[n] + 2 * math.pi * k / n_rays, circles, zone, max_range)
    return out


def segment_clear(p, q, obstacles):
    for cx, cy, r in obstacles:
        s = np.subtract(q, p)
        w = np.subtract((cx, cy), p)
        t = np.clip(np.dot(w, s) / max(np.dot(s, s), 1e-18), 0.0, 1.0)
        if np.hypot(*(w - t * s)) < r:
            return False
    return True


def ref_sector(s: SensorSuite, pos, yaw, obstacles):
    """Free cells whose centre is in range, in the horizontal FOV and in line of sight."""
    ny, nx = s.free_mask.shape
    c = s.cell_size
    seen = np.zeros((ny, nx), dtype=bool)
    for iy in range(ny):
        for ix in range(nx):
            q = ((ix + 0.5) * c, (iy + 0.5) * c)
            d = math.hypot(q[0] - pos[0], q[1] - pos[1])
            bearing = math.atan2(q[1] - pos[1], q[0] - pos[0]) - yaw
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            if (
                d <= s.detection_range
                and abs(bearing) <= HALF_HFOV
                and segment_clear(pos, q, obstacles)
            ):
                seen[iy, ix] = s.free_mask[iy, ix]
    return seen


# --- lidar ---------------------------------------------------------------------------------
def test_lidar_hand_computed_circle_walls_and_no_hit():
    s = suite(obstacles=[(4.0, 1.0, 0.2)])
    r = s.lidar(np.array([[1.0, 1.0]]), np.array([0.0]), ones(1))
    # ray 0 (+x) hits the circle at 4 - 0.2 - 1 = 2.8; +y: wall at 9 m > range 5; -x, -y: walls at 1 m
    np.testing.assert_allclose(r, [[2.8, 5.0, 1.0, 1.0]], atol=1e-12)


def test_lidar_oblique_ray_and_oblique_wall():
    s = suite(obstacles=[(3.0, 3.5, 1.0)], n_rays=8, lidar_range=20.0)
    r = s.lidar(
        np.array([[1.0, 1.0], [2.0, 3.0]]), np.array([math.pi / 4, 0.0]), np.array([True, False])
    )
    # drone 0, ray 0 at 45 deg: w = (2, 2.5), b = 4.5/sqrt2, cc = 10.25 - 1, t = b - sqrt(b^2 - cc)
    b = 4.5 / math.sqrt(2.0)
    assert r[0, 0] == pytest.approx(b - math.sqrt(b * b - 9.25), abs=1e-12)
    # drone 1 at (2, 3) is 1.118 m from the centre (outside); its 45 deg ray: w = (1, 0.5), cc = 0.25
    b1 = 1.5 / math.sqrt(2.0)
    assert r[1, 1] == pytest.approx(b1 - math.sqrt(b1 * b1 - (1.25 - 1.0)), abs=1e-12)
    # drone 1 ray 3 at 135 deg: no circle, walls x=0 after 2/cos45 = 2.83, y=10 after 7/sin45
    assert r[1, 3] == pytest.approx(2.0 * math.sqrt(2.0), abs=1e-12)


def test_lidar_sees_other_active_drones_never_itself():
    s = suite()
    pos = np.array([[1.0, 1.0], [1.0, 5.0]])
    r = s.lidar(pos, np.zeros(2), ones(2))
    assert r[0, 1] == pytest.approx(4.0 - 0.3)  # +y ray of drone 0 hits drone 1's hull
    assert r[1, 3] == pytest.approx(4.0 - 0.3)  # and back
    assert r[0, 0] == pytest.approx(5.0)  # +x: free up to the range, not 0 (itself ignored)
    r = s.lidar(pos, np.zeros(2), np.array([True, False]))
    assert r[0, 1] == pytest.approx(5.0)  # an inactive drone is invisible
    assert r[1, 3] == pytest.approx(4.0 - 0.3)  # but it still senses the active one


def test_lidar_no_hit_reads_max_range():
    s = suite(lidar_range=3.0, n_rays=16)
    np.testing.assert_array_equal(s.lidar(np.array([[5.0, 5.0]]), np.array([0.3]), ones(1)), 3.0)


def test_lidar_inside_a_circle_reads_zero():
    s = suite(obstacles=[(5.0, 5.0, 0.5)])
    np.testing.assert_array_equal(s.lidar(np.array([[5.1, 5.0]]), np.array([0.0]), ones(1)), 0.0)


@pytest.mark.parametrize(
    "n_drones,n_obst", [(6, 12), (DRONE_TREE_MIN_N + 30, 12), (6, 150), (200, 300)]
)
def test_lidar_matches_reference_dense_and_tree_paths(n_drones, n_obst):
    rng = np.random.default_rng(n_drones * 1000 + n_obst)
    zone = (25.0, 30.0) if n_drones < 100 else (60.0, 60.0)
    obstacles = np.c_[
        rng.uniform(0, zone[0], n_obst),
        rng.uniform(0, zone[1], n_obst),
        rng.uniform(0.1, 0.6, n_obst),
    ]
    s = suite(zone=zone, obstacles=obstacles, n_rays=16, lidar_range=4.0)
    pos = rng.uniform(0.2, 1.0, (n_drones, 2)) * zone
    yaw = rng.uniform(-math.pi, math.pi, n_drones)
    active = rng.random(n_drones) < 0.8
    got = s.lidar(pos, yaw, active)
    rows = slice(None) if n_drones < 100 else slice(0, 60)
    want = ref_lidar(pos, yaw, active, obstacles, zone, 16, 4.0, 0.3)
    np.testing.assert_allclose(got[rows], want[rows], atol=1e-9)
    assert (got < 4.0).any() and (got == 4.0).any()  # the case exercises both hits and misses


# --- target camera -------------------------------------------------------------------------
def test_detection_range_from_marker_size():
    f = 640.0 / math.tan(math.radians(42.0))
    assert detection_range(CAM) == pytest.approx(f * 0.15 / 35.0)
    assert detection_range(CAM) == pytest.approx(3.05, abs=0.01)


def visible(s, pos, yaw, target, active=None):
    pos = np.atleast_2d(np.asarray(pos, dtype=float))
    act = ones(len(pos)) if active is None else np.asarray(active)
    return s.target_visible(
        pos,
        np.atleast_1d(np.asarray(yaw, dtype=float)),
        None if target is None else np.asarray(target, float),
        act,
    )


def test_target_in_front_visible_hidden_behind_obstacle():
    assert visible(suite(), [1, 1, 1.3], 0.0, [3, 1, 1.3]).tolist() == [True]
    assert visible(suite(obstacles=[(2, 1, 0.2)]), [1, 1, 1.3], 0.0, [3, 1, 1.3]).tolist() == [
        False
    ]
    # the same obstacle 0.25 m beside the line of sight does not block it
    assert visible(suite(obstacles=[(2, 1.25, 0.2)]), [1, 1, 1.3], 0.0, [3, 1, 1.3]).tolist() == [
        True
    ]
    # many obstacles (KD-tree path), one on the line of sight
    rng = np.random.default_rng(3)
    far = np.c_[rng.uniform(5, 10, 80), rng.uniform(5, 10, 80), np.full(80, 0.2)]
    assert visible(
        suite(obstacles=np.r_[far, [[2, 1, 0.2]]]), [1, 1, 1.3], 0.0, [3, 1, 1.3]
    ).tolist() == [False]
    assert visible(suite(obstacles=far), [1, 1, 1.3], 0.0, [3, 1, 1.3]).tolist() == [True]


def test_target_horizontal_fov_and_range():
    s = suite()
    for deg, want in ((40.0, True), (-40.0, True), (44.0, False), (-44.0, False), (180.0, False)):
        a = math.radians(deg)
        assert visible(
            s, [5, 5, 1.3], 0.0, [5 + 2 * math.cos(a), 5 + 2 * math.sin(a), 1.3]
        ).tolist() == [want], deg
    r = detection_range(CAM)
    assert visible(s, [1, 5, 1.3], 0.0, [1 + r - 0.01, 5, 1.3]).tolist() == [True]
    assert visible(s, [1, 5, 1.3], 0.0, [1 + r + 0.01, 5, 1.3]).tolist() == [False]
    # the heading matters: facing away (yaw = pi) the same target is not seen
    assert visible(s, [1, 5, 1.3], math.pi, [3, 5, 1.3]).tolist() == [False]


def test_target_vertical_fov_and_3d_range():
    s = suite()
    up_ok, up_bad = 2.0 * math.tan(math.radians(24.0)), 2.0 * math.tan(math.radians(30.0))
    assert visible(s, [1, 5, 1.0], 0.0, [3, 5, 1.0 + up_ok]).tolist() == [True]
    assert visible(s, [1, 5, 1.0], 0.0, [3, 5, 1.0 + up_bad]).tolist() == [False]
    assert visible(s, [1, 5, 2.5], 0.0, [3, 5, 2.5 - up_bad]).tolist() == [False]
    # horizontal distance 2.9 < range but 3D distance sqrt(2.9^2 + 1.2^2) = 3.14 > 3.05 (within vfov)
    assert visible(s, [1, 5, 0.1], 0.0, [3.9, 5, 1.3]).tolist() == [False]


def test_target_only_active_drones_and_none_target():
    s = suite()
    pos = [[1, 1, 1.3], [1, 1, 1.3]]
    assert visible(s, pos, [0.0, 0.0], [3, 1, 1.3], active=[False, True]).tolist() == [False, True]
    assert visible(s, pos, [0.0, 0.0], None).tolist() == [False, False]


# --- coverage ------------------------------------------------------------------------------
def angle_outside_fov(pos, yaw, q):
    bearing = math.atan2(q[1] - pos[1], q[0] - pos[0]) - yaw
    bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
    return abs(bearing) - HALF_HFOV


@pytest.mark.parametrize(
    "pos,yaw,obstacles",
    [
        ((3.1, 4.2), 0.3, []),
        ((5.0, 5.0), 2.0, [(6.0, 4.2, 0.3)]),
        ((0.4, 7.7), -1.2, [(1.5, 6.0, 0.2), (0.8, 5.5, 0.5)]),
    ],
)
def test_camera_sector_matches_brute_force_reference(pos, yaw, obstacles):
    s = suite(zone=(9.0, 10.0), obstacles=obstacles)
    n_new = s.update_coverage(np.array([pos]), np.array([yaw]), ones(1))
    got = s.coverage.copy()
    ref = ref_sector(s, pos, yaw, obstacles)
    assert n_new == got.sum() > 50
    assert not (got & ~s.free_mask).any()
    c = s.cell_size
    for iy, ix in zip(*np.nonzero(got & ~ref)):  # extra cells: only just outside the exact sector
        q = ((ix + 0.5) * c, (iy + 0.5) * c)
        d = math.hypot(q[0] - pos[0], q[1] - pos[1])
        assert d <= s.detection_range + c
        assert angle_outside_fov(pos, yaw, q) <= math.atan2(c, d)
    assert (got & ref).sum() >= 0.95 * ref.sum()


def test_cells_behind_obstacle_stay_unseen_and_in_front_are_seen():
    obstacle = (2.5, 5.0, 0.4)
    s = suite(obstacles=[obstacle])
    pos, c = (1.0, 5.0), s.cell_size
    s.update_coverage(np.array([pos]), np.array([0.0]), ones(1))
    cov = s.coverage
    half_shadow = math.asin(0.4 / 1.5)
    behind = front = 0
    for iy, ix in np.ndindex(cov.shape):
        q = ((ix + 0.5) * c, (iy + 0.5) * c)
        d = math.hypot(q[0] - pos[0], q[1] - pos[1])
        bearing = abs(math.atan2(q[1] - pos[1], q[0] - pos[0]))
        if d > 1.5 + 0.4 and d < s.detection_range and bearing < half_shadow - math.atan2(c, d):
            assert not cov[iy, ix], q  # deep in the obstacle's shadow
            behind += 1
        margin = math.atan2(c, d)
        in_fov = d < s.detection_range - c and bearing < HALF_HFOV - margin
        if in_fov and (d < 1.5 - 0.4 - c or bearing > half_shadow + margin):
            assert cov[iy, ix], q  # clear line of sight: in front of or beside the obstacle
            front += 1
    assert behind >= 10 and front >= 20  # the test covers both regions


def test_coverage_counts_free_cells_only_and_resets():
    # 2 x 2 m zone, 0.5 m cells: the cell centred (0.75, 0.75) is inside the obstacle
    s = suite(zone=(2.0, 2.0), obstacles=[(0.75, 0.75, 0.1)], cell_size=0.5)
    assert s.free_mask.shape == (4, 4) and s.free_mask.sum() == 15 and not s.free_mask[1, 1]
    total = 0
    for yaw in np.linspace(-math.pi, math.pi, 12, endpoint=False):
        total += s.update_coverage(
            np.array([[1.6, 1.6], [0.3, 1.7]]), np.array([yaw, -yaw]), ones(2)
        )
    assert total == s.coverage.sum() == 15
    assert s.coverage_fraction == pytest.approx(1.0)
    assert not s.coverage[1, 1]
    assert s.update_coverage(np.array([[1.6, 1.6]]), np.array([0.0]), ones(1)) == 0  # nothing new
    s.reset()
    assert s.coverage.sum() == 0 and s.coverage_fraction == 0.0


def test_coverage_ignores_inactive_drones_and_grid_orientation():
    s = suite(zone=(10.0, 6.0))
    assert s.free_mask.shape == (24, 40)  # rows are y, columns are x
    assert s.update_coverage(np.array([[2.0, 3.0]]), np.array([0.0]), np.array([False])) == 0
    s.update_coverage(np.array([[2.0, 3.0]]), np.array([math.pi / 2]), ones(1))  # looking +y
    cov = s.coverage
    assert cov[int(5.0 / 0.25), int(2.0 / 0.25)]  # (2, 5): 2 m ahead
    assert not cov[int(1.0 / 0.25), int(2.0 / 0.25)]  # (2, 1): behind


def test_coverage_tree_path_equals_dense_path():
    rng = np.random.default_rng(7)
    zone = (20.0, 30.0)
    obstacles = np.c_[rng.uniform(0, 20, 12), rng.uniform(0, 30, 12), np.full(12, 0.2)]
    n = DRONE_TREE_MIN_N + 8
    pos = rng.uniform(0, 1, (n, 2)) * zone
    yaw = rng.uniform(-math.pi, math.pi, n)
    active = rng.random(n) < 0.9
    big, small = suite(zone=zone, obstacles=obstacles), suite(zone=zone, obstacles=obstacles)
    n_big = big.update_coverage(pos, yaw, active)
    n_small = sum(
        small.update_coverage(pos[i : i + 8], yaw[i : i + 8], active[i : i + 8])
        for i in range(0, n, 8)
    )
    assert n_big == n_small == big.coverage.sum() > 0
    np.testing.assert_array_equal(big.coverage, small.coverage)


# --- teammates -----------------------------------------------------------------------------
def test_nearest_teammates_order_values_and_padding():
    s = suite(n_teammates=3)
    pos = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [0.0, 1.0, 2.0], [0.0, 0.0, 3.5]])
    t = s.nearest_teammates(pos, ones(4))
    assert t.shape == (4, 3, 4)
    # from drone 0: drone 2 at sqrt(2), drone 3 at 2.5, drone 1 at 3
    np.testing.assert_allclose(t[0], [[0, 1, 1, 1], [0, 0, 2.5, 1], [3, 0, 0, 1]])
    t = s.nearest_teammates(pos, np.array([True, False, True, False]))
    np.testing.assert_allclose(t[0], [[0, 1, 1, 1], [0, 0, 0, 0], [0, 0, 0, 0]])
    np.testing.assert_allclose(t[2], [[0, -1, -1, 1], [0, 0, 0, 0], [0, 0, 0, 0]])
    assert suite(n_teammates=3).nearest_teammates(pos[:1], ones(1)).sum() == 0


@pytest.mark.parametrize("p_active", [0.7, 0.03])
def test_nearest_teammates_tree_path_matches_brute_force(p_active):
    rng = np.random.default_rng(11)
    n = DRONE_TREE_MIN_N + 40
    pos = np.c_[rng.uniform(0, 50, (n, 2)), rng.uniform(0, 3, n)]
    active = rng.random(n) < p_active
    active[:2] = True, False
    t = suite(n_teammates=4).nearest_teammates(pos, active)
    for i in range(n):
        d = np.linalg.norm(pos - pos[i], axis=1)
        d[i] = np.inf
        d[~active] = np.inf
        order = np.argsort(d)[:4]
        valid = np.isfinite(d[order])
        np.testing.assert_allclose(t[i, :, :3], (pos[order] - pos[i]) * valid[:, None])
        np.testing.assert_array_equal(t[i, :, 3], valid)
    assert (t[:, :, 3] == 0).any() == (p_active < 0.5)  # the sparse case exercises the padding


# --- validation ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"n_rays": 0}, "n_rays"),
        ({"lidar_range": -1.0}, "lidar_range"),
        ({"obstacles": [(1.0, 1.0)]}, "obstacles"),
        ({"obstacles": [(1.0, 1.0, -0.2)]}, "obstacle"),
        ({"zone": (0.0, 5.0)}, "zone_size"),
        ({"cell_size": 0.0}, "cell_size"),
    ],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        suite(**kwargs)
