"""Route strategies: the paper's, 2-opt, balanced, min-max local search and MiniMax auction."""

import numpy as np
import pytest
from swarmzoo.planners.ordering import route_length
from swarmzoo.planners.routing_api import RouteContext
from swarmzoo.planners.strategies import (
    AuctionMinMaxStrategy,
    BalancedStrategy,
    MinMaxStrategy,
    PaperStrategy,
    TwoOptStrategy,
)

ALL = [PaperStrategy, TwoOptStrategy, BalancedStrategy, MinMaxStrategy, AuctionMinMaxStrategy]
CTX = RouteContext(speed_mps=0.5, scan_time_s=8.0, seed=0)


def makespan(points, depots, routes, ctx=CTX):
    return max(
        route_length(points, depots[i], r) / ctx.speed_mps + ctx.scan_time_s * len(r)
        for i, r in enumerate(routes)
    )


def clustered_case(seed, k=36, n=6):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 20, k), rng.uniform(0, 30, k)])
    depots = np.column_stack([np.linspace(1.0, 4.0, n), np.full(n, 1.0)])
    return pts, depots


def test_paper_strategy_toy_routes():
    depots = np.array([[0.0, 0.0], [10.0, 0.0]])
    pts = np.array([[3.0, 0.0], [1.0, 0.0], [9.0, 0.0], [6.0, 0.0], [2.0, 1.0]])
    routes = PaperStrategy().plan_routes(pts, depots, CTX)
    # Eq. 4: {0, 1, 4} to depot 0, {2, 3} to depot 1; chains from each depot.
    assert [r.tolist() for r in routes] == [[1, 4, 0], [2, 3]]


@pytest.mark.parametrize("cls", ALL)
@pytest.mark.parametrize("k,n", [(0, 3), (2, 5), (20, 1), (37, 6)])
def test_every_point_exactly_once_and_deterministic(cls, k, n):
    rng = np.random.default_rng(k * 10 + n)
    pts, depots = rng.uniform(0, 20, (k, 2)), rng.uniform(0, 20, (n, 2))
    routes = cls().plan_routes(pts, depots, CTX)
    assert len(routes) == n
    assert all(r.dtype.kind == "i" for r in routes)
    flat = np.concatenate(routes) if routes else np.zeros(0)
    assert sorted(flat.tolist()) == list(range(k))
    again = cls().plan_routes(pts, depots, RouteContext(0.5, 8.0, seed=0))
    assert all(np.array_equal(a, b) for a, b in zip(routes, again))


def test_two_opt_never_longer_than_paper_per_uav():
    pts, depots = clustered_case(1, k=80, n=4)
    paper = PaperStrategy().plan_routes(pts, depots, CTX)
    better = TwoOptStrategy().plan_routes(pts, depots, CTX)
    for i in range(4):
        assert sorted(paper[i].tolist()) == sorted(better[i].tolist())  # same allocation
        assert (
            route_length(pts, depots[i], better[i]) <= route_length(pts, depots[i], paper[i]) + 1e-9
        )


def test_balanced_equal_counts():
    pts, depots = clustered_case(2)
    counts = [len(r) for r in BalancedStrategy().plan_routes(pts, depots, CTX)]
    assert counts == [6] * 6
    assert max(len(r) for r in PaperStrategy().plan_routes(pts, depots, CTX)) > 6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_minmax_beats_paper_and_balanced_on_clustered_depots(seed):
    pts, depots = clustered_case(seed)
    paper = makespan(pts, depots, PaperStrategy().plan_routes(pts, depots, CTX))
    balanced = makespan(pts, depots, BalancedStrategy().plan_routes(pts, depots, CTX))
    routes = MinMaxStrategy().plan_routes(pts, depots, CTX)
    assert sorted(np.concatenate(routes).tolist()) == list(range(36))
    mm = makespan(pts, depots, routes)
    assert mm <= balanced + 1e-9 and mm <= paper
    assert mm < 0.7 * paper  # clustered takeoff: the paper's Eq. 4 loads one UAV with most points
    auc = makespan(pts, depots, AuctionMinMaxStrategy().plan_routes(pts, depots, CTX))
    assert auc < 0.7 * paper


def test_auction_toy_splits_line_between_ends():
    depots = np.array([[0.0, 0.0], [10.0, 0.0]])
    pts = np.array([[1.0, 0], [2.0, 0], [3.0, 0], [7.0, 0], [8.0, 0], [9.0, 0]])
    routes = AuctionMinMaxStrategy().plan_routes(pts, depots, RouteContext(1.0, 0.0, 0))
    assert [r.tolist() for r in routes] == [[0, 1, 2], [5, 4, 3]]


def _multiset(arrs):
    rows = np.vstack([np.asarray(a).reshape(-1, 2) for a in arrs if len(a)])
    return sorted(map(tuple, np.round(rows, 9).tolist()))


@pytest.mark.parametrize("cls", ALL)
def test_reassign_keeps_every_point_exactly_once(cls):
    rng = np.random.default_rng(7)
    lost = rng.uniform(0, 20, (9, 2))
    positions = rng.uniform(0, 20, (3, 2))
    remaining = [rng.uniform(0, 20, (m, 2)) for m in (4, 0, 6)]
    out = cls().reassign(lost, positions, remaining, CTX)
    assert len(out) == 3
    assert _multiset(out) == _multiset(remaining + [lost])
    assert cls().reassign(np.zeros((0, 2)), positions, remaining, CTX)[2].shape == (6, 2)
    assert cls().reassign(lost, np.zeros((0, 2)), [], CTX) == []


def test_paper_reassign_gives_lost_points_to_nearest_survivor_and_rechains():
    positions = np.array([[0.0, 0.0], [10.0, 0.0]])
    remaining = [np.array([[0.0, 3.0]]), np.array([[10.0, 3.0]])]
    lost = np.array([[1.0, 0.0], [9.0, 1.0], [2.0, 0.0]])
    out = PaperStrategy().reassign(lost, positions, remaining, CTX)
    assert out[0].tolist() == [[1.0, 0.0], [2.0, 0.0], [0.0, 3.0]]
    assert out[1].tolist() == [[9.0, 1.0], [10.0, 3.0]]


def test_minmax_reassign_balances_lost_work():
    positions = np.array([[0.0, 0.0], [20.0, 0.0]])
    remaining = [np.zeros((0, 2)), np.zeros((0, 2))]
    lost = np.column_stack([np.linspace(9.0, 11.0, 8), np.zeros(8)])  # all in the middle
    out = MinMaxStrategy().reassign(lost, positions, remaining, RouteContext(1.0, 5.0, 0))
    assert [len(r) for r in out] == [4, 4]


def test_large_paper_plan_is_fast():
    import time

    rng = np.random.default_rng(0)
    pts, depots = rng.uniform(0, 300, (10_000, 2)), rng.uniform(0, 300, (1000, 2))
    t = time.perf_counter()
    routes = PaperStrategy().plan_routes(pts, depots, CTX)
    assert time.perf_counter() - t < 1.0
    assert sum(len(r) for r in routes) == 10_000


def test_lawnmower_strips_by_depot_x_and_boustrophedon():
    from swarmzoo.planners.lawnmower import lawnmower_routes

    depots = np.array([[17.0, 1.0], [1.0, 1.0]])
    routes = lawnmower_routes((20.0, 30.0), depots, np.zeros((0, 3)), 2.5, 0.5)
    left, right = routes[1], routes[0]  # depot 1 is leftmost, so it gets strip [0, 10]
    assert np.all((left[:, 0] >= 0) & (left[:, 0] <= 10)) and np.all(right[:, 0] >= 10)
    assert len(left) == 2 * 4  # ceil(10 / 2.5) lanes, two end points each
    xs = np.unique(left[:, 0])
    assert np.allclose(np.diff(xs), 2.5)
    # Alternating up/down lanes starting at the bottom (the depot is low).
    assert left[0, 1] == 0.5 and left[1, 1] == 29.5 and left[2, 1] == 29.5 and left[3, 1] == 0.5
    # The right drone's depot is right of its strip centre: it starts with the rightmost lane.
    assert right[0, 0] == right[:, 0].max()


def test_lawnmower_waypoints_leave_inflated_obstacles():
    from swarmzoo.planners.lawnmower import lawnmower_routes

    obs = np.array([[1.25, 0.5, 0.2]])  # sits on the first lane's start
    (route,) = lawnmower_routes((5.0, 10.0), np.array([[0.0, 0.0]]), obs, 2.5, 0.5)
    assert np.all(np.linalg.norm(route - obs[0, :2], axis=1) >= 0.7)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"speed_mps": 0.0}, "speed_mps"),
        ({"speed_mps": float("nan")}, "speed_mps"),
        ({"scan_time_s": -1.0}, "scan_time_s"),
        ({"scan_time_s": float("inf")}, "scan_time_s"),
        ({"seed": "7"}, "seed"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
    ],
)
def test_route_context_rejects_bad_values_by_name(kw, field):
    with pytest.raises(ValueError, match=f"RouteContext.{field}"):
        RouteContext(**kw)
    assert RouteContext(seed=np.int64(3)).seed == 3
