"""Progressive-nearest ordering (the paper's step 2), 2-opt / or-opt and route length."""

import itertools

import numpy as np
import pytest
from swarmzoo.planners.ordering import order_progressive_nearest, route_length, two_opt


def test_nn_chain_obvious_line():
    pts = np.array([[5.0, 0.0], [1.0, 0.0], [3.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    assert order_progressive_nearest(pts, np.array([0.0, 0.0])).tolist() == [1, 3, 2, 4, 0]
    assert order_progressive_nearest(pts, np.array([6.0, 0.0])).tolist() == [0, 4, 2, 3, 1]


def test_nn_chain_follows_nearest_not_start_distance():
    # From (0,0): nearest is A=(1,0); from A the nearest is B=(2,0) (1.0 away), although C=(1,1.2)
    # is nearer the start than B: a chain, not a sort by distance from the takeoff point.
    pts = np.array([[2.0, 0.0], [1.0, 0.0], [1.0, 1.2]])
    assert order_progressive_nearest(pts, np.zeros(2)).tolist() == [1, 0, 2]


@pytest.mark.parametrize("n", [5, 40, 2500])
def test_nn_chain_is_a_greedy_permutation(n):
    rng = np.random.default_rng(n)
    pts = rng.uniform(0, 10, (n, 2))
    start = np.array([5.0, 5.0])
    order = order_progressive_nearest(pts, start)
    assert sorted(order.tolist()) == list(range(n))
    # Greedy property: each step goes to the nearest point not yet visited.
    cur, left = start, set(range(n))
    for j in order[: min(n, 60)]:
        d = {i: np.sum((pts[i] - cur) ** 2) for i in left}
        assert d[int(j)] <= min(d.values()) + 1e-12
        left.remove(int(j))
        cur = pts[j]


def test_route_length_open_path():
    pts = np.array([[3.0, 4.0], [3.0, 0.0]])
    assert route_length(pts, np.zeros(2), np.array([0, 1])) == pytest.approx(9.0)
    assert route_length(pts, np.zeros(2), np.array([1, 0])) == pytest.approx(7.0)
    assert route_length(pts, np.zeros(2), np.array([], dtype=int)) == 0.0


def test_two_opt_untangles_a_crossing():
    # Square visited in a crossing order: start (0,0) -> (1,1) -> (1,0) -> (0,1) crosses itself.
    pts = np.array([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0], [0.0, 2.0], [1.0, 2.0]])
    start = np.array([0.0, 0.0])
    bad = np.array([0, 2, 1, 3, 4])
    good = two_opt(pts, start, bad)
    assert sorted(good.tolist()) == [0, 1, 2, 3, 4]
    assert route_length(pts, start, good) < route_length(pts, start, bad) - 0.5
    best = min(route_length(pts, start, np.array(p)) for p in itertools.permutations(range(5)))
    assert route_length(pts, start, good) == pytest.approx(best)


def test_two_opt_reaches_brute_force_optimum_on_small_random_cases():
    rng = np.random.default_rng(4)
    for _ in range(5):
        pts = rng.uniform(0, 10, (7, 2))
        start = rng.uniform(0, 10, 2)
        order = two_opt(pts, start, order_progressive_nearest(pts, start))
        best = min(route_length(pts, start, np.array(p)) for p in itertools.permutations(range(7)))
        # 2-opt + or-opt is a local search; on 7 points it should be within 5% of the optimum.
        assert route_length(pts, start, order) <= 1.05 * best + 1e-9


def test_two_opt_never_longer_and_respects_fixed_end():
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 20, (60, 2))
    start, end = np.array([0.0, 0.0]), np.array([20.0, 20.0])
    init = rng.permutation(60)
    out = two_opt(pts, start, init)
    assert sorted(out.tolist()) == list(range(60))
    assert route_length(pts, start, out) <= route_length(pts, start, init)
    closed = two_opt(pts, start, init, end=end)
    tour = lambda o: route_length(pts, start, o) + np.hypot(*(pts[o[-1]] - end))
    assert tour(closed) <= tour(out) + 1e-9


def test_two_opt_rejects_repeats():
    with pytest.raises(ValueError, match="order"):
        two_opt(np.zeros((3, 2)), np.zeros(2), np.array([0, 0, 1]))


@pytest.mark.parametrize("n,budget", [(150, 2.0), (1700, 0.5)])
def test_two_opt_long_routes_sweeps_and_windows(n, budget):
    # n=150 uses per-segment sweeps, n=1700 consecutive windows with fixed ends.
    rng = np.random.default_rng(n)
    pts = rng.uniform(0, 100, (n, 2))
    start = np.zeros(2)
    init = order_progressive_nearest(pts, start)
    out = two_opt(pts, start, init, time_budget_s=budget)
    assert sorted(out.tolist()) == list(range(n))
    assert route_length(pts, start, out) < 0.97 * route_length(pts, start, init)
