"""Visibility-graph path planner: collision-free, straight when clear, shortest on known cases."""

import itertools

import numpy as np
import pytest
from swarmzoo.planners.paths import PathPlanner


def tangent_arc_length(start, goal, centre, radius):
    """Shortest path from start to goal around one disc (both outside it)."""
    a, b = np.asarray(start) - centre, np.asarray(goal) - centre
    d1, d2 = np.hypot(*a), np.hypot(*b)
    theta = np.arccos(np.clip(a @ b / (d1 * d2), -1, 1))
    wrap = theta - np.arccos(radius / d1) - np.arccos(radius / d2)
    if wrap <= 0:
        return float(np.hypot(*(b - a)))
    return float(np.sqrt(d1**2 - radius**2) + np.sqrt(d2**2 - radius**2) + radius * wrap)


def assert_path_free(planner, path, step=0.01):
    lo = planner.clearance - 1e-9
    w, h = planner.zone_size
    for p, q in itertools.pairwise(path):
        n = max(2, int(np.ceil(np.hypot(*(q - p)) / step)) + 1)
        s = p + np.linspace(0, 1, n)[:, None] * (q - p)
        assert np.all(s >= lo) and np.all(s[:, 0] <= w - lo) and np.all(s[:, 1] <= h - lo)
        if len(planner.centres):
            d = np.linalg.norm(s[:, None, :] - planner.centres[None], axis=2)
            assert np.all(d >= planner.radii[None] * (1 - 1e-5))


def test_straight_line_when_clear():
    pp = PathPlanner(np.array([[5.0, 8.0, 0.2]]), (10, 10), 0.5)
    path = pp.plan([1.0, 1.0], [9.0, 2.0])
    assert path.shape == (2, 2)
    assert np.allclose(path, [[1, 1], [9, 2]])
    assert pp.path_length([1.0, 1.0], [9.0, 2.0]) == pytest.approx(np.hypot(8, 1))
    assert pp.is_segment_free([1.0, 1.0], [9.0, 2.0])
    assert not pp.is_segment_free([1.0, 8.0], [9.0, 8.0])


@pytest.mark.parametrize("n_sides", [8, 12])
@pytest.mark.parametrize("goal", [(9.0, 5.0), (8.0, 6.5), (7.0, 3.6)])
def test_single_disc_matches_tangent_arc_within_polygon_bound(n_sides, goal):
    obs = np.array([[5.0, 5.0, 1.0]])
    pp = PathPlanner(obs, (10, 10), 0.5, n_sides=n_sides)
    start = np.array([1.0, 5.0])
    path = pp.plan(start, goal)
    assert_path_free(pp, path)
    length = pp.path_length(start, goal)
    assert length == pytest.approx(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    r = 1.5
    exact = tangent_arc_length(start, goal, obs[0, :2], r)
    # The graph path avoids the disc (so it is no shorter than the taut string around it) and is
    # no longer than the taut string around the polygon's circumcircle, radius R / cos(pi / n).
    upper = tangent_arc_length(start, goal, obs[0, :2], r / np.cos(np.pi / n_sides) * (1 + 1e-6))
    assert exact - 1e-6 <= length <= upper + 1e-9
    assert upper > exact  # the bound is not vacuous: the path really goes around


def test_narrow_gap_is_not_squeezed_through():
    # Two discs whose inflated radii overlap: the path goes around both, not between.
    obs = np.array([[5.0, 4.4, 0.3], [5.0, 5.6, 0.3]])
    pp = PathPlanner(obs, (10, 10), 0.35)
    path = pp.plan([1.0, 5.0], [9.0, 5.0])
    assert_path_free(pp, path)
    assert np.max(np.abs(path[:, 1] - 5.0)) > 0.9


def test_paths_stay_inside_walls():
    # Obstacle close to the bottom wall: the gap below is narrower than 2 * clearance.
    obs = np.array([[5.0, 0.9, 0.2]])
    pp = PathPlanner(obs, (10, 10), 0.5)
    path = pp.plan([1.0, 0.6], [9.0, 0.6])
    assert_path_free(pp, path)
    assert path[:, 1].max() > 1.6  # had to go over the obstacle


def test_random_maps_all_paths_free_and_not_shorter_than_straight():
    rng = np.random.default_rng(3)
    m = 12
    obs = np.column_stack([rng.uniform(2, 18, m), rng.uniform(2, 28, m), np.full(m, 0.2)])
    pp = PathPlanner(obs, (20, 30), 0.55)
    for _ in range(40):
        s, g = rng.uniform(0.6, 19.4, 2) * [1, 1.5], rng.uniform(0.6, 19.4, 2) * [1, 1.5]
        if not (pp._points_free(s)[0] and pp._points_free(g)[0]):
            continue
        path = pp.plan(s, g)
        assert pp.last_reachable
        assert_path_free(pp, path)
        assert np.allclose(path[0], s) and np.allclose(path[-1], g)
        assert pp.path_length(s, g) >= np.hypot(*(g - s)) - 1e-9


def test_start_inside_inflated_obstacle_is_pushed_out_first():
    pp = PathPlanner(np.array([[5.0, 5.0, 0.2]]), (10, 10), 0.5)
    path = pp.plan([5.3, 5.0], [9.0, 5.0])
    assert np.allclose(path[0], [5.3, 5.0])
    assert np.hypot(*(path[1] - [5.0, 5.0])) >= 0.7 - 1e-9
    assert_path_free(pp, path[1:])


def test_big_map_builds_fast_and_paths_are_free():
    import time

    rng = np.random.default_rng(4)
    m = 300
    obs = np.column_stack([rng.uniform(2, 78, m), rng.uniform(2, 78, m), np.full(m, 0.2)])
    t = time.perf_counter()
    pp = PathPlanner(obs, (80, 80), 0.5)
    assert time.perf_counter() - t < 3.0
    for _ in range(10):
        s, g = rng.uniform(1, 79, 2), rng.uniform(1, 79, 2)
        if not (pp._points_free(s)[0] and pp._points_free(g)[0]):
            continue
        path = pp.plan(s, g)
        assert_path_free(pp, path, step=0.05)
        assert pp.path_length(s, g) <= 1.2 * np.hypot(*(g - s)) + 3.0


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="obstacles"):
        PathPlanner(np.zeros((2, 2)), (10, 10), 0.5)
    with pytest.raises(ValueError, match="clearance"):
        PathPlanner(np.zeros((0, 3)), (10, 10), 6.0)
