"""Eq. 4 nearest-UAV assignment and the capacity-balanced assignment."""

import numpy as np
import pytest
from swarmzoo.planners import allocation
from swarmzoo.planners.allocation import assign_balanced, assign_nearest


def test_eq4_two_depot_toy():
    depots = np.array([[0.0, 0.0], [10.0, 0.0]])
    points = np.array([[1.0, 1.0], [4.9, 0.0], [5.1, 0.0], [9.0, 3.0], [2.0, -4.0]])
    assert assign_nearest(points, depots).tolist() == [0, 0, 1, 1, 0]


def test_eq4_tie_goes_to_lower_index_and_edge_cases():
    depots = np.array([[10.0, 0.0], [0.0, 0.0]])
    assert assign_nearest(np.array([[5.0, 3.0]]), depots).tolist() == [0]
    assert assign_nearest(np.zeros((0, 2)), depots).shape == (0,)
    assert assign_nearest(np.ones((3, 2)), depots[:1]).tolist() == [0, 0, 0]


def test_eq4_matches_brute_force():
    rng = np.random.default_rng(0)
    pts, dep = rng.uniform(0, 50, (500, 2)), rng.uniform(0, 50, (17, 2))
    brute = np.linalg.norm(pts[:, None] - dep[None], axis=2).argmin(axis=1)
    assert np.array_equal(assign_nearest(pts, dep), brute)


def test_balanced_gives_equal_counts_where_nearest_does_not():
    depots = np.array([[0.0, 0.0], [1.0, 0.0], [20.0, 0.0]])
    rng = np.random.default_rng(1)
    points = rng.uniform(0, 3, (30, 2))  # all nearest to depots 0/1
    assert np.bincount(assign_nearest(points, depots), minlength=3)[2] == 0
    labels = assign_balanced(points, depots)
    assert np.bincount(labels, minlength=3).tolist() == [10, 10, 10]


def test_balanced_minimises_total_distance_on_toy():
    depots = np.array([[0.0, 0.0], [10.0, 0.0]])
    points = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [9.0, 0.0]])
    # Cap 2 each: {1, 2} to depot 0 and {3, 9} to depot 1 costs 1+2+7+1 = 11, the optimum.
    assert assign_balanced(points, depots).tolist() == [0, 0, 1, 1]


def test_balanced_fewer_points_than_depots_and_sparse_path():
    dep = np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 0.0]])
    labels = assign_balanced(np.array([[8.0, 0.0], [1.0, 0.0]]), dep)
    assert labels.tolist() == [2, 0]


def test_balanced_large_lp_path_is_capacity_feasible_and_near_optimal(monkeypatch):
    rng = np.random.default_rng(2)
    pts, dep = rng.uniform(0, 100, (400, 2)), rng.uniform(0, 100, (40, 2))
    cost = lambda lab: np.linalg.norm(pts - dep[lab], axis=1).sum()
    dense = assign_balanced(pts, dep)
    monkeypatch.setattr(allocation, "_DENSE_MAX_ENTRIES", 0)  # force the sparse LP
    sparse = assign_balanced(pts, dep)
    counts = np.bincount(sparse, minlength=40)
    assert counts.max() <= 10 and counts.sum() == 400
    assert cost(dense) <= cost(sparse) + 1e-9  # the dense assignment is the exact optimum
    assert cost(sparse) <= 1.01 * cost(dense)


def test_allocation_rejects_bad_shapes():
    with pytest.raises(ValueError, match="depots"):
        assign_nearest(np.zeros((2, 2)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="points"):
        assign_balanced(np.zeros((2, 3)), np.zeros((1, 2)))
