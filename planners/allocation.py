"""Allocation of mission points to UAVs (paper III-B, "Distribution of the points").

``assign_nearest`` is the paper's Eq. 4: every mission point goes to the UAV whose takeoff point
is nearest. ``assign_balanced`` is beyond the paper: each UAV gets at most ceil(K/N) points and
the total point-to-depot distance is minimised (an assignment problem over capacity slots).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import min_weight_full_bipartite_matching
from scipy.spatial import cKDTree

# Above this many cost-matrix entries the balanced assignment uses a sparse k-nearest-depot graph.
_DENSE_MAX_ENTRIES = 20_000_000


def _check(points: np.ndarray, depots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, dtype=np.float64)
    dep = np.asarray(depots, dtype=np.float64)
    if pts.size == 0:
        pts = np.zeros((0, 2))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points: shape {pts.shape}, expected (K, 2)")
    if dep.ndim != 2 or dep.shape[1] != 2 or dep.shape[0] < 1:
        raise ValueError(f"depots: shape {dep.shape}, expected (N, 2) with N >= 1")
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(dep))):
        raise ValueError("points, depots: must be finite")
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
    across busy UAVs. Large instances use a sparse graph of each point's nearest depots
    (``min_weight_full_bipartite_matching``), widened until a full matching exists.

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
    k, n = len(pts), len(dep)
    tree = cKDTree(dep)
    nn = min(n, 16)
    while True:
        d, idx = tree.query(pts, k=nn)
        d = np.atleast_2d(d).reshape(k, nn)
        idx = np.atleast_2d(idx).reshape(k, nn)
        rows = np.repeat(np.arange(k), nn * cap)
        cols = (idx[:, :, None] * cap + np.arange(cap)[None, None, :]).reshape(-1)
        # +1 keeps zero distances as explicit edges (a sparse zero means "no edge").
        vals = np.repeat(d.reshape(-1) + 1.0, cap)
        graph = csr_matrix((vals, (rows, cols)), shape=(k, n * cap))
        try:
            _, col_of_row = min_weight_full_bipartite_matching(graph)
        except ValueError:
            if nn == n:
                raise
            nn = min(n, nn * 2)
            continue
        return (col_of_row // cap).astype(np.intp)
