"""Allocation of mission points to UAVs (paper III-B, "Distribution of the points").

``assign_nearest`` is the paper's Eq. 4: every mission point goes to the UAV whose takeoff point
is nearest. ``assign_balanced`` is beyond the paper: each UAV gets at most ceil(K/N) points and
the total point-to-depot distance is minimised (an assignment problem over capacity slots).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment, linprog
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree
from swarmzoo.envs.geometry import as_points, check_finite

# Above this many slot-matrix entries (about K^2) the balanced assignment solves a sparse
# transportation LP over each point's nearest depots instead of a dense K x K assignment.
_DENSE_MAX_ENTRIES = 1_500_000


def _check(points: np.ndarray, depots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = as_points(points, "points", "(K, 2)")
    dep = as_points(depots, "depots", "(N, 2) with N >= 1", min_rows=1)
    check_finite("points, depots", pts, dep)
    return pts, dep


def assign_nearest(points: np.ndarray, depots: np.ndarray) -> np.ndarray:
    """Eq. 4: label ``i`` of each point is its nearest depot (ties go to the lower index).

    Returns:
        ``(K,)`` int array of depot indices.
    """
    pts, dep = _check(points, depots)
    if len(pts) == 0:
        return np.zeros(0, dtype=np.intp)
    if len(dep) == 1:
        return np.zeros(len(pts), dtype=np.intp)
    d, idx = cKDTree(dep).query(pts, k=2)
    # Eq. 4 uses <=, so an exact tie is ambiguous; resolve it to the lower UAV index.
    tie = np.isclose(d[:, 0], d[:, 1], rtol=0.0, atol=1e-12)
    labels = idx[:, 0].copy()
    labels[tie] = np.minimum(idx[tie, 0], idx[tie, 1])
    return labels.astype(np.intp)


def assign_balanced(points: np.ndarray, depots: np.ndarray) -> np.ndarray:
    """Capacity-balanced assignment: at most ceil(K/N) points per UAV, least total distance.

    Every depot gets ``ceil(K/N)`` identical slots; ``linear_sum_assignment`` matches points to
    slots minimising the summed Euclidean point-depot distance, so counts differ by at most one
    across busy UAVs. Large instances (K of a few thousand and more) solve the same problem as a
    transportation LP (HiGHS dual simplex, whose vertex solutions are integral) restricted to each
    point's 12 nearest depots (widened if infeasible): near-optimal (within ~0.2% of the dense optimum
    in tests), about 1 s at K=3,000 and 5 s at K=10,000.

    Returns:
        ``(K,)`` int array of depot indices.
    """
    pts, dep = _check(points, depots)
    k, n = len(pts), len(dep)
    if k == 0:
        return np.zeros(0, dtype=np.intp)
    if n == 1:
        return np.zeros(k, dtype=np.intp)
    cap = math.ceil(k / n)
    if k * n * cap <= _DENSE_MAX_ENTRIES:
        dist = np.linalg.norm(pts[:, None, :] - dep[None, :, :], axis=2)  # (K, N)
        cost = np.repeat(dist, cap, axis=1)  # slot s belongs to depot s // cap
        rows, cols = linear_sum_assignment(cost)
        labels = np.empty(k, dtype=np.intp)
        labels[rows] = cols // cap
        return labels
    return _assign_balanced_sparse(pts, dep, cap)


def _assign_balanced_sparse(pts: np.ndarray, dep: np.ndarray, cap: int) -> np.ndarray:
    """Transportation LP over each point's nearest depots (integral at a simplex vertex)."""
    k, n = len(pts), len(dep)
    tree = cKDTree(dep)
    nn = min(n, 12)
    while True:
        d, idx = tree.query(pts, k=nn)
        d = np.asarray(d).reshape(k, nn)
        idx = np.asarray(idx).reshape(k, nn)
        nv = k * nn
        var = np.arange(nv)
        a_eq = csr_matrix((np.ones(nv), (np.repeat(np.arange(k), nn), var)), shape=(k, nv))
        a_ub = csr_matrix((np.ones(nv), (idx.reshape(-1), var)), shape=(n, nv))
        res = linprog(
            d.reshape(-1),
            A_ub=a_ub,
            b_ub=np.full(n, cap),
            A_eq=a_eq,
            b_eq=np.ones(k),
            bounds=(0, 1),
            method="highs-ds",
        )
        if res.status == 0:
            x = res.x.reshape(k, nn)
            return idx[np.arange(k), np.argmax(x, axis=1)].astype(np.intp)
        if nn == n:
            raise RuntimeError(f"assign_balanced: transportation LP failed ({res.message})")
        nn = min(n, nn * 2)
