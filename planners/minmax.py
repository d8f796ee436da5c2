"""Makespan (min-max) multi-depot routing: sequential auction and local search.

A route set is ``N`` open paths, path ``i`` starting at ``starts[i]`` and visiting point ids in
order; its time is ``length_i / speed + scan_time * n_i`` and the makespan is the largest time.

- ``auction``: sequential single-item auction with the MiniMax team objective (Lagoudakis et al.,
  "Auction-based multi-robot routing", RSS 2005). Each round, every UAV bids for every open item
  the marginal increase of the team objective ``max_j t_j`` caused by inserting the item at its
  best position in its own path; the lowest bid wins. Ties in that increase (it is 0 whenever the
  new path stays below the current makespan) go to the smaller resulting path time, and this
  lexicographic bid is exactly "smallest resulting path time", which is what is computed.
- ``improve_minmax``: local search from a warm start. Repeatedly take the longest route and apply
  the best relocate (move one of its points to the best position of another route) or swap
  (exchange one of its points with a point of another route), accepted only when both changed
  routes end strictly below the old longest time, then 2-opt the changed routes. Each accepted move
  lowers the sorted vector of route times lexicographically, so the search terminates; it stops at
  a local optimum, after ``max_moves`` moves, or at the time budget (a safety net: when it binds
  the result depends on the machine's speed).

Why our own search and not OR-Tools routing: OR-Tools is not installed and would be a heavy
dependency for a few hundred lines of numpy; at the benchmark's sizes (tens of points per UAV) the
local search reaches its local optimum in milliseconds.
"""

from __future__ import annotations

import time

import numpy as np
from swarmzoo.planners.ordering import two_opt

_EPS = 1e-9


def route_time(
    coords: np.ndarray, start: np.ndarray, ids: list[int], speed: float, scan: float
) -> float:
    """Open-path time: travel at ``speed`` plus ``scan`` seconds per point."""
    if not ids:
        return 0.0
    seq = np.vstack([start[None, :], coords[ids]])
    return float(np.sum(np.hypot(*np.diff(seq, axis=0).T))) / speed + scan * len(ids)


def insertion_costs(
    coords: np.ndarray, start: np.ndarray, ids: list[int], q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cheapest extra length of inserting each of ``q (U, 2)`` into path ``ids``, and where.

    Position ``k`` means "before ``ids[k]``"; ``k = len(ids)`` appends at the end.
    """
    q = np.atleast_2d(q)
    prev = np.vstack([start[None, :], coords[ids]]) if ids else start[None, :]  # (L+1, 2)
    d_prev = np.linalg.norm(q[:, None, :] - prev[None, :, :], axis=2)  # (U, L+1)
    cost = d_prev.copy()
    if ids:
        nxt = coords[ids]  # (L, 2)
        d_next = np.linalg.norm(q[:, None, :] - nxt[None, :, :], axis=2)
        base = np.hypot(*(nxt - prev[:-1]).T)
        cost[:, :-1] += d_next - base[None, :]
    pos = np.argmin(cost, axis=1)
    return cost[np.arange(len(q)), pos], pos


def auction(
    coords: np.ndarray,
    starts: np.ndarray,
    routes: list[list[int]],
    items: list[int],
    speed: float,
    scan: float,
) -> list[list[int]]:
    """Sequential single-item MiniMax auction of ``items`` into ``routes`` (copied, extended)."""
    routes = [list(r) for r in routes]
    items = list(items)
    n = len(starts)
    if not items or n == 0:
        return routes
    times = np.array([route_time(coords, starts[i], routes[i], speed, scan) for i in range(n)])
    open_ids = np.array(items, dtype=np.intp)
    cost = np.empty((len(open_ids), n))
    where = np.empty((len(open_ids), n), dtype=np.intp)
    for i in range(n):
        cost[:, i], where[:, i] = insertion_costs(coords, starts[i], routes[i], coords[open_ids])
    # bid[u, i]: UAV i's resulting path time if it wins item u. Only the winner's column changes
    # per round, so each item's best bid (value and UAV) is kept and refreshed incrementally.
    bid = times[None, :] + cost / speed + scan
    best_uav = np.argmin(bid, axis=1)
    best_bid = bid[np.arange(len(open_ids)), best_uav]
    alive = np.ones(len(open_ids), dtype=bool)
    for _ in range(len(open_ids)):
        u = int(np.argmin(np.where(alive, best_bid, np.inf)))  # ties: lowest item, then UAV
        r = int(best_uav[u])
        routes[r].insert(int(where[u, r]), int(open_ids[u]))
        times[r] = bid[u, r]
        alive[u] = False
        rest = np.flatnonzero(alive)
        if len(rest) == 0:
            break
        cost[rest, r], where[rest, r] = insertion_costs(
            coords, starts[r], routes[r], coords[open_ids[rest]]
        )
        bid[rest, r] = times[r] + cost[rest, r] / speed + scan
        # Items whose best bidder was r: full re-scan; the others only compare with r's new bid.
        stale = rest[best_uav[rest] == r]
        if len(stale):
            best_uav[stale] = np.argmin(bid[stale], axis=1)
            best_bid[stale] = bid[stale, best_uav[stale]]
        fresh = rest[best_uav[rest] != r]
        better = (bid[fresh, r] < best_bid[fresh]) | (
            (bid[fresh, r] == best_bid[fresh]) & (r < best_uav[fresh])
        )
        best_uav[fresh[better]] = r
        best_bid[fresh[better]] = bid[fresh[better], r]
    return routes


def polish(coords: np.ndarray, starts: np.ndarray, routes: list[list[int]]) -> list[list[int]]:
    """2-opt / or-opt each route on its own (never lengthens one)."""
    out = []
    for i, r in enumerate(routes):
        if len(r) < 3:
            out.append(list(r))
            continue
        order = two_opt(coords[r], starts[i], np.arange(len(r)))
        out.append([r[k] for k in order])
    return out


def _neighbours(coords: np.ndarray, start: np.ndarray, ids: list[int]):
    """prev (L,2), next (L,2) and has_next (L,) of each point of a path."""
    pts = coords[ids]
    prev = np.vstack([start[None, :], pts[:-1]])
    nxt = np.vstack([pts[1:], pts[-1:]])
    has_next = np.ones(len(ids))
    has_next[-1] = 0.0
    return pts, prev, nxt, has_next


def _best_move(coords, starts, routes, times, r, speed, scan):
    """Best relocate/swap out of route ``r``: (score, tie, move) or None."""
    ids_r = routes[r]
    pts, prev, nxt, hn = _neighbours(coords, starts[r], ids_r)
    d = lambda a, b: np.linalg.norm(a - b, axis=-1)
    old_leg = d(prev, pts) + hn * d(pts, nxt)  # (L,)
    removal_gain = old_leg - hn * d(prev, nxt)
    t_r_removed = times[r] - removal_gain / speed - scan  # (L,)
    best = None
    for o in range(len(routes)):
        if o == r:
            continue
        # Relocate each point of r into o at its cheapest position.
        ins, pos = insertion_costs(coords, starts[o], routes[o], pts)
        t_o = times[o] + ins / speed + scan
        score = np.maximum(t_r_removed, t_o)
        k = int(np.argmin(score))
        cand = (float(score[k]), float(t_r_removed[k] + t_o[k]), ("relocate", o, k, int(pos[k])))
        if best is None or cand[:2] < best[:2]:
            best = cand
        if not routes[o]:
            continue
        # Swap point k of r with point j of o, each taking the other's place.
        q, qprev, qnxt, qhn = _neighbours(coords, starts[o], routes[o])
        new_r = d(prev[:, None], q[None]) + hn[:, None] * d(q[None], nxt[:, None])  # (L, Lo)
        new_o = d(qprev[None], pts[:, None]) + qhn[None] * d(pts[:, None], qnxt[None])
        old_o = d(qprev, q) + qhn * d(q, qnxt)
        tr = times[r] + (new_r - old_leg[:, None]) / speed
        to = times[o] + (new_o - old_o[None, :]) / speed
        score = np.maximum(tr, to)
        k, j = np.unravel_index(int(np.argmin(score)), score.shape)
        cand = (float(score[k, j]), float(tr[k, j] + to[k, j]), ("swap", o, int(k), int(j)))
        if cand[:2] < best[:2]:
            best = cand
    return best


def improve_minmax(
    coords: np.ndarray,
    starts: np.ndarray,
    routes: list[list[int]],
    speed: float,
    scan: float,
    max_moves: int = 100_000,
    time_budget_s: float = 5.0,
) -> list[list[int]]:
    """Min-max local search (see the module docstring); returns improved copies of ``routes``."""
    routes = polish(coords, starts, routes)
    n = len(routes)
    if n < 2:
        return routes
    times = np.array([route_time(coords, starts[i], routes[i], speed, scan) for i in range(n)])
    deadline = time.perf_counter() + time_budget_s
    for _ in range(max_moves):
        r = int(np.argmax(times))
        if not routes[r] or time.perf_counter() > deadline:
            break
        best = _best_move(coords, starts, routes, times, r, speed, scan)
        if best is None or best[0] >= times[r] - _EPS:
            break
        kind, o, k, j = best[2]
        if kind == "relocate":
            p = routes[r].pop(k)
            routes[o].insert(j, p)
        else:
            routes[r][k], routes[o][j] = routes[o][j], routes[r][k]
        for i in (r, o):
            routes[i] = polish(coords, starts[i : i + 1], [routes[i]])[0]
            times[i] = route_time(coords, starts[i], routes[i], speed, scan)
    return routes


def makespan(
    coords: np.ndarray, starts: np.ndarray, routes: list[list[int]], speed: float, scan: float
) -> float:
    """Largest route time of a route set."""
    return max(route_time(coords, starts[i], r, speed, scan) for i, r in enumerate(routes))


def ruin_and_recreate(
    coords: np.ndarray,
    starts: np.ndarray,
    routes: list[list[int]],
    speed: float,
    scan: float,
    rng: np.random.Generator,
    rounds: int = 50,
    max_moves: int = 100_000,
    time_budget_s: float = 5.0,
) -> list[list[int]]:
    """Iterated local search: remove a random spatial cluster of points, re-auction it, improve.

    Each round removes the ``q`` points nearest to a random point (``q`` between 2 and ~20% of
    the points), inserts them back with the MiniMax auction and runs ``improve_minmax``; the
    result replaces the incumbent only if its makespan is strictly lower. ``rng`` makes it
    deterministic; ``time_budget_s`` is a safety net over all rounds.
    """
    deadline = time.perf_counter() + time_budget_s
    best = improve_minmax(coords, starts, routes, speed, scan, max_moves, time_budget_s)
    best_ms = makespan(coords, starts, best, speed, scan)
    ids = sorted(i for r in best for i in r)
    if len(ids) < 3 or len(starts) < 2:
        return best
    all_ids = np.array(ids)
    for _ in range(rounds):
        left = deadline - time.perf_counter()
        if left <= 0:
            break
        centre = coords[all_ids[rng.integers(len(all_ids))]]
        q = int(rng.integers(2, max(3, len(all_ids) // 5) + 1))
        near = all_ids[
            np.argsort(np.linalg.norm(coords[all_ids] - centre, axis=1), kind="stable")[:q]
        ]
        drop = set(near.tolist())
        kept = [[i for i in r if i not in drop] for r in best]
        cand = auction(coords, starts, kept, sorted(drop), speed, scan)
        cand = improve_minmax(coords, starts, cand, speed, scan, max_moves, left)
        ms = makespan(coords, starts, cand, speed, scan)
        if ms < best_ms - _EPS:
            best, best_ms = cand, ms
    return best
