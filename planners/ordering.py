"""Ordering of one UAV's mission points (paper III-B, "Arrangement of mission points").

``order_progressive_nearest`` is the paper's ordering. Its pseudo-code, read literally, takes
``d_z = ||U_ij - U_iz||`` for ``z`` starting at ``j`` itself, so the minimum is always the point's
distance to itself (0) and the swap is a no-op. The evident intent, "progressive Euclidean
distances along the path", is a nearest-neighbour chain: from the takeoff point go to the nearest
unvisited point, then to the nearest unvisited point from there, and so on. That is implemented.

``two_opt`` improves an order for an open path (start fixed, free or fixed end) with best-
improvement 2-opt (segment reversal) and or-opt (move a run of 1-3 points elsewhere, possibly
reversed), each move evaluated for all positions at once with numpy.
"""

from __future__ import annotations

import time

import numpy as np
from swarmzoo.envs.geometry import as_points

# Above this many points the nearest-neighbour chain computes distances per step instead of
# holding the full distance matrix in memory.
_NN_MATRIX_MAX = 2000
# Up to this many points two_opt applies the single best move of all per step (one (n x n)
# evaluation); above it, sweeps that apply the best move per segment start (n vector ops of
# size n per sweep), which converge in far fewer evaluations on long routes.
_BEST_MOVE_MAX = 100
# Longer routes are improved in consecutive windows of this many points with fixed ends, so the
# distance matrix stays small.
_WINDOW = 1000


def _pts(points: np.ndarray) -> np.ndarray:
    return as_points(points, "points")


def _xy(p: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(p, dtype=np.float64).reshape(-1)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected a finite (2,) position, got {p!r}")
    return arr


def order_progressive_nearest(points: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Nearest-neighbour chain from ``start`` (the paper's progressive-distance ordering).

    Ties go to the lower point index. Returns a permutation of ``range(len(points))``.
    """
    pts = _pts(points)
    cur = _xy(start, "start")
    n = len(pts)
    if n <= 1:
        return np.arange(n, dtype=np.intp)
    order = np.empty(n, dtype=np.intp)
    if n <= 12:
        # Plain Python beats numpy call overhead on the paper's tiny per-UAV lists.
        left = list(range(n))
        xs, ys = pts[:, 0].tolist(), pts[:, 1].tolist()
        cx, cy = float(cur[0]), float(cur[1])
        for step in range(n):
            best = min(left, key=lambda i: ((xs[i] - cx) ** 2 + (ys[i] - cy) ** 2, i))
            left.remove(best)
            order[step] = best
            cx, cy = xs[best], ys[best]
        return order
    visited = np.zeros(n, dtype=bool)
    if n <= _NN_MATRIX_MAX:
        d2 = np.sum((pts[:, None, :] - pts[None, :, :]) ** 2, axis=2)
        row = np.sum((pts - cur) ** 2, axis=1)
        for step in range(n):
            row = np.where(visited, np.inf, row)
            j = int(np.argmin(row))
            order[step] = j
            visited[j] = True
            row = d2[j]
        return order
    for step in range(n):
        row = np.sum((pts - cur) ** 2, axis=1)
        row[visited] = np.inf
        j = int(np.argmin(row))
        order[step] = j
        visited[j] = True
        cur = pts[j]
    return order


def route_length(points: np.ndarray, start: np.ndarray, order: np.ndarray) -> float:
    """Length of the open path ``start -> points[order[0]] -> ... -> points[order[-1]]``."""
    pts = _pts(points)
    s = _xy(start, "start")
    idx = np.asarray(order, dtype=np.intp)
    if idx.size == 0:
        return 0.0
    seq = np.vstack([s[None, :], pts[idx]])
    return float(np.sum(np.hypot(*np.diff(seq, axis=0).T)))


def two_opt(
    points: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    end: np.ndarray | None = None,
    max_iter: int = 10_000,
    time_budget_s: float = 2.0,
) -> np.ndarray:
    """Improve ``order`` with 2-opt and or-opt moves until neither helps (or the budget ends).

    The path is open: it starts at ``start`` and ends at the last point, or at ``end`` when given
    (a return-home tour). Returns a permutation of ``order`` that is never longer.
    """
    pts = _pts(points)
    s = _xy(start, "start")
    idx = np.asarray(order, dtype=np.intp).reshape(-1)
    if sorted(idx.tolist()) != sorted(set(idx.tolist())):
        raise ValueError("order: contains repeated indices")
    n = len(idx)
    if n < 2:
        return idx.copy()
    deadline = time.perf_counter() + time_budget_s
    if n > _WINDOW * 3 // 2:
        out = idx.copy()
        for w0 in range(0, n, _WINDOW):
            w1 = min(n, w0 + _WINDOW)
            w_start = s if w0 == 0 else pts[out[w0 - 1]]
            w_end = end if w1 == n else pts[out[w1]]
            left = max(deadline - time.perf_counter(), 0.0)
            out[w0:w1] = two_opt(pts, w_start, out[w0:w1], w_end, max_iter, left)
        return out
    # Route nodes: 0 = start, 1..n = points[idx], n+1 = end (or a free end with zero cost).
    coords = np.vstack([s[None, :], pts[idx], (_xy(end, "end") if end is not None else s)[None, :]])
    dmat = np.linalg.norm(coords[:, None, :] - coords[None, :, :], axis=2)
    if end is None:
        dmat[n + 1, :] = 0.0
        dmat[:, n + 1] = 0.0
    seq = np.arange(n + 2)
    eps = 1e-10
    for _ in range(max_iter):
        if n <= _BEST_MOVE_MAX:
            improved = _best_two_opt(dmat, seq, n, eps) or _best_or_opt(dmat, seq, n, eps)
        else:
            improved = _sweep_two_opt(dmat, seq, n, eps, deadline)
            improved = _sweep_or_opt(dmat, seq, n, eps, deadline) or improved
        if not improved or time.perf_counter() > deadline:
            break
    return idx[seq[1 : n + 1] - 1]


def _sweep_two_opt(dmat: np.ndarray, seq: np.ndarray, n: int, eps: float, deadline: float) -> bool:
    """For each i, apply the best reversal seq[i..j] (j > i) if it shortens the path."""
    improved = False
    for i in range(1, n):
        a, b = seq[i - 1], seq[i]
        c, e = seq[i + 1 : n + 1], seq[i + 2 : n + 2]
        delta = dmat[a, c] + dmat[b, e] - dmat[a, b] - dmat[c, e]
        j = int(np.argmin(delta))
        if delta[j] < -eps:
            j += i + 1
            seq[i : j + 1] = seq[i : j + 1][::-1].copy()
            improved = True
        if i % 64 == 0 and time.perf_counter() > deadline:
            break
    return improved


def _sweep_or_opt(dmat: np.ndarray, seq: np.ndarray, n: int, eps: float, deadline: float) -> bool:
    """For each run seq[i..i+L-1] (L = 1..3), move it to its best other edge if that helps."""
    improved = False
    k_all = np.arange(n + 1)
    for length in (1, 2, 3):
        for i in range(1, n - length + 2):
            first, last = seq[i], seq[i + length - 1]
            prev, nxt = seq[i - 1], seq[i + length]
            gain = dmat[prev, first] + dmat[last, nxt] - dmat[prev, nxt]
            ef, et = seq[:-1], seq[1:]
            base = dmat[ef, et]
            fwd = dmat[ef, first] + dmat[last, et] - base
            rev = dmat[ef, last] + dmat[first, et] - base
            ins = np.minimum(fwd, rev)
            ins[(k_all >= i - 1) & (k_all <= i + length - 1)] = np.inf
            kk = int(np.argmin(ins))
            if ins[kk] - gain < -eps:
                _move_run(seq, i, length, kk, bool(rev[kk] < fwd[kk]))
                improved = True
            if i % 64 == 0 and time.perf_counter() > deadline:
                return improved
    return improved


def _move_run(seq: np.ndarray, i: int, length: int, kk: int, reverse: bool) -> None:
    """Move seq[i .. i+length-1] onto edge kk (seq[kk] -> seq[kk+1]), in place."""
    run = seq[i : i + length].copy()
    if reverse:
        run = run[::-1]
    rest = np.concatenate([seq[:i], seq[i + length :]])
    # Edge kk joined seq[kk] -> seq[kk+1]; in ``rest`` seq[kk] sits at kk (kk < i) or kk-length.
    pos = kk + 1 if kk < i else kk + 1 - length
    seq[:] = np.concatenate([rest[:pos], run, rest[pos:]])


def _best_two_opt(dmat: np.ndarray, seq: np.ndarray, n: int, eps: float) -> bool:
    """Apply the best segment reversal seq[i..j] (1 <= i < j <= n) in place, if it helps."""
    a, b, e = seq[0:n], seq[1 : n + 1], seq[2 : n + 2]  # a[i-1]=prev of i, b = i or j, e = j+1
    delta = dmat[np.ix_(a, b)] + dmat[np.ix_(b, e)] - dmat[a, b][:, None] - dmat[b, e][None, :]
    delta[np.tril_indices(n)] = np.inf  # only i < j
    flat = int(np.argmin(delta))
    if delta.flat[flat] >= -eps:
        return False
    i, j = divmod(flat, n)
    i, j = i + 1, j + 1
    seq[i : j + 1] = seq[i : j + 1][::-1].copy()
    return True


def _best_or_opt(dmat: np.ndarray, seq: np.ndarray, n: int, eps: float) -> bool:
    """Apply the best move of a run of 1-3 points to another edge (either way round)."""
    best = (-eps, None)
    edges_from, edges_to = seq[:-1], seq[1:]  # edge k joins seq[k] -> seq[k+1], k = 0..n
    edge_len = dmat[edges_from, edges_to]
    for length in (1, 2, 3):
        if length >= n:
            break
        starts = np.arange(1, n - length + 2)  # run seq[i .. i+length-1]
        first, last = seq[starts], seq[starts + length - 1]
        prev, nxt = seq[starts - 1], seq[starts + length]
        gain = dmat[prev, first] + dmat[last, nxt] - dmat[prev, nxt]  # saved by removing
        fwd = dmat[edges_from[None, :], first[:, None]] + dmat[last[:, None], edges_to[None, :]]
        rev = dmat[edges_from[None, :], last[:, None]] + dmat[first[:, None], edges_to[None, :]]
        ins = np.minimum(fwd, rev) - edge_len[None, :]
        # Forbid the run's own edges and its neighbours' (k in [i-1, i+length-1]).
        k = np.arange(n + 1)[None, :]
        own = (k >= starts[:, None] - 1) & (k <= starts[:, None] + length - 1)
        delta = np.where(own, np.inf, ins - gain[:, None])
        flat = int(np.argmin(delta))
        if delta.flat[flat] < best[0]:
            r, kk = divmod(flat, n + 1)
            best = (delta.flat[flat], (int(starts[r]), length, kk, bool(rev[r, kk] < fwd[r, kk])))
    if best[1] is None:
        return False
    _move_run(seq, *best[1])
    return True
