"""Route strategies (``swarmzoo.planners.routing_api.RouteStrategy``): allocation + ordering.

- ``PaperStrategy``: the paper, Eq. 4 nearest-UAV assignment and the progressive-nearest chain.
- ``TwoOptStrategy``: Eq. 4 with the chain improved by 2-opt / or-opt.
- ``BalancedStrategy``: capacity-balanced assignment, chain + 2-opt.
- ``MinMaxStrategy``: balanced warm start + min-max local search (``swarmzoo.planners.minmax``).
- ``AuctionMinMaxStrategy``: sequential single-item auction, MiniMax team objective.

Routes are open paths from the depot (Explore lands after its last point; Find Target ends when
all points are visited), costed with Euclidean distances: the strategies are env-free and know
nothing of obstacles, which the AMP's path planner avoids.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import linear_sum_assignment
from swarmzoo.envs.geometry import as_points, check_finite
from swarmzoo.planners.allocation import assign_balanced, assign_nearest
from swarmzoo.planners.minmax import auction, polish, ruin_and_recreate
from swarmzoo.planners.ordering import order_progressive_nearest, two_opt
from swarmzoo.planners.routing_api import RouteContext


def check_plan_inputs(points: np.ndarray, depots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``points (K, 2)`` (K may be 0) and ``depots (N, 2)`` (N >= 1)."""
    pts = as_points(points, "points", "(K, 2)")
    dep = as_points(depots, "depots", "(N, 2) with N >= 1", min_rows=1)
    check_finite("points, depots", pts, dep)
    return pts, dep


def check_reassign_inputs(
    lost_points: np.ndarray, positions: np.ndarray, remaining: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Validate the ``reassign`` arguments; returns float copies."""
    lost = as_points(lost_points, "lost_points", "(P, 2)")
    pos = as_points(positions, "positions", "(S, 2)")
    if len(remaining) != len(pos):
        raise ValueError(f"remaining: {len(remaining)} routes for {len(pos)} survivor positions")
    rem = []
    for i, r in enumerate(remaining):
        rem.append(as_points(r, f"remaining[{i}]", "(L, 2)").copy())
    return lost, pos, rem


def group_by_label(labels: np.ndarray, n: int) -> list[np.ndarray]:
    """Indices of each label ``0..n-1``, ascending within a group."""
    order = np.argsort(labels, kind="stable")
    bounds = np.cumsum(np.bincount(labels, minlength=n))[:-1]
    return [np.asarray(g, dtype=np.intp) for g in np.split(order, bounds)]


def _chain(points: np.ndarray, members: np.ndarray, start: np.ndarray, improve: bool) -> np.ndarray:
    if len(members) == 0:
        return np.zeros(0, dtype=np.intp)
    sub = points[members]
    order = order_progressive_nearest(sub, start)
    if improve:
        order = two_opt(sub, start, order)
    return members[order]


def _rechain(route: np.ndarray, start: np.ndarray, improve: bool) -> np.ndarray:
    return route[_chain(route, np.arange(len(route)), start, improve)]


class PaperStrategy:
    """The paper's GMP: Eq. 4 assignment, progressive-nearest ordering from the takeoff point.

    ``reassign`` (beyond the paper, for ``gmp_paper_replan``): each lost point goes to the
    survivor nearest to it (Eq. 4 against current positions); every survivor that received points
    re-chains its whole remaining list from where it is. Survivors that received nothing keep
    their route untouched, so their missions need not be re-sent.
    """

    name = "paper"
    improve = False

    def _assign(self, points: np.ndarray, depots: np.ndarray) -> np.ndarray:
        return assign_nearest(points, depots)

    def plan_routes(
        self, points: np.ndarray, depots: np.ndarray, ctx: RouteContext
    ) -> list[np.ndarray]:
        pts, dep = check_plan_inputs(points, depots)
        groups = group_by_label(self._assign(pts, dep), len(dep))
        return [_chain(pts, g, dep[i], self.improve) for i, g in enumerate(groups)]

    def _assign_lost(self, lost: np.ndarray, pos: np.ndarray, rem: list[np.ndarray]) -> np.ndarray:
        return assign_nearest(lost, pos)

    def reassign(
        self,
        lost_points: np.ndarray,
        positions: np.ndarray,
        remaining: list[np.ndarray],
        ctx: RouteContext,
    ) -> list[np.ndarray]:
        lost, pos, rem = check_reassign_inputs(lost_points, positions, remaining)
        if len(pos) == 0 or len(lost) == 0:
            return rem  # nobody left to take the points, or nothing to hand over
        labels = self._assign_lost(lost, pos, rem)
        out = []
        for i, r in enumerate(rem):
            extra = lost[labels == i]
            if len(extra) == 0:
                out.append(r)
            else:
                out.append(_rechain(np.vstack([r, extra]), pos[i], self.improve))
        return out


class TwoOptStrategy(PaperStrategy):
    """Eq. 4 assignment; progressive-nearest chain improved by 2-opt and or-opt."""

    name = "2opt"
    improve = True


class BalancedStrategy(PaperStrategy):
    """Capacity-balanced assignment (ceil(K/N) per UAV), chain + 2-opt.

    ``reassign`` fills survivors up to the new balanced share ceil((P + sum L_i) / S): survivor
    ``i`` offers ``share - L_i`` slots and the lost points are matched to slots by least distance
    to the survivors' current positions.
    """

    name = "balanced"
    improve = True

    def _assign(self, points: np.ndarray, depots: np.ndarray) -> np.ndarray:
        return assign_balanced(points, depots)

    def _assign_lost(self, lost: np.ndarray, pos: np.ndarray, rem: list[np.ndarray]) -> np.ndarray:
        lens = np.array([len(r) for r in rem])
        share = math.ceil((len(lost) + lens.sum()) / len(pos))
        slots = np.maximum(share - lens, 0)
        owner = np.repeat(np.arange(len(pos)), slots)
        dist = np.linalg.norm(lost[:, None, :] - pos[None, :, :], axis=2)
        rows, cols = linear_sum_assignment(dist[:, owner])
        labels = np.empty(len(lost), dtype=np.intp)
        labels[rows] = owner[cols]
        return labels


def _id_routes(routes: list[np.ndarray]) -> tuple[np.ndarray, list[list[int]]]:
    """Stack ``(L_i, 2)`` routes into one coordinate array and per-route id lists."""
    coords = np.vstack([np.zeros((0, 2))] + [np.asarray(r, dtype=np.float64) for r in routes])
    ids, base = [], 0
    for r in routes:
        ids.append(list(range(base, base + len(r))))
        base += len(r)
    return coords, ids


class MinMaxStrategy:
    """Min-max multi-depot routing: minimise the makespan max_i (length_i / speed + scan * n_i).

    Warm start: the balanced plan (balanced assignment, chain, 2-opt); then the local search of
    ``swarmzoo.planners.minmax.improve_minmax`` (relocate / swap out of the longest route, 2-opt
    inside changed routes), iterated ``rounds`` times by ruin-and-recreate (a random spatial
    cluster of points removed, re-auctioned, re-improved; kept only if the makespan drops),
    seeded by ``ctx.seed``. Own local search rather than OR-Tools routing: OR-Tools is not
    installed and would be a heavy extra dependency, and at the benchmark's sizes the search
    reaches its local optimum in milliseconds. ``reassign`` auctions the lost points into the
    survivors' remaining routes (starting from their positions) and runs the same search.

    Args:
        rounds: ruin-and-recreate rounds; ``None`` means 30 up to 300 points, else 0 (on big
            instances one local search already takes a good part of a second).
        max_moves: deterministic cap on accepted moves per local search.
        time_budget_s: safety net on wall time (only when it binds does the result depend on the
            machine).
    """

    name = "minmax"

    def __init__(
        self, rounds: int | None = None, max_moves: int = 100_000, time_budget_s: float = 5.0
    ) -> None:
        self.rounds = rounds
        self.max_moves = int(max_moves)
        self.time_budget_s = float(time_budget_s)

    def _search(self, coords, starts, routes, ctx: RouteContext) -> list[list[int]]:
        n_pts = sum(len(r) for r in routes)
        rounds = self.rounds if self.rounds is not None else (30 if n_pts <= 300 else 0)
        rng = np.random.default_rng(ctx.seed)
        return ruin_and_recreate(
            coords,
            starts,
            routes,
            _speed(ctx),
            ctx.scan_time_s,
            rng,
            rounds,
            self.max_moves,
            self.time_budget_s,
        )

    def plan_routes(
        self, points: np.ndarray, depots: np.ndarray, ctx: RouteContext
    ) -> list[np.ndarray]:
        pts, dep = check_plan_inputs(points, depots)
        warm = [list(r) for r in BalancedStrategy().plan_routes(pts, dep, ctx)]
        return [np.asarray(r, dtype=np.intp) for r in self._search(pts, dep, warm, ctx)]

    def reassign(
        self,
        lost_points: np.ndarray,
        positions: np.ndarray,
        remaining: list[np.ndarray],
        ctx: RouteContext,
    ) -> list[np.ndarray]:
        return _reassign_by_auction(
            lost_points, positions, remaining, ctx, lambda c, p, r: self._search(c, p, r, ctx)
        )


def _reassign_by_auction(
    lost_points: np.ndarray,
    positions: np.ndarray,
    remaining: list[np.ndarray],
    ctx: RouteContext,
    finish: Callable[[np.ndarray, np.ndarray, list[list[int]]], list[list[int]]],
) -> list[np.ndarray]:
    """Auction the lost points into the survivors' remaining routes, then ``finish`` them."""
    lost, pos, rem = check_reassign_inputs(lost_points, positions, remaining)
    if len(pos) == 0 or len(lost) == 0:
        return rem
    coords, ids = _id_routes(rem + [lost])
    routes = auction(coords, pos, ids[:-1], ids[-1], _speed(ctx), ctx.scan_time_s)
    return [coords[r].reshape(-1, 2) for r in finish(coords, pos, routes)]


class AuctionMinMaxStrategy:
    """Sequential single-item auction with the MiniMax team objective.

    Items are auctioned one per round; each UAV bids the marginal increase of the team's maximum
    route time from inserting the item at its best position in its own route, lowest bid wins
    (see ``swarmzoo.planners.minmax.auction``). With ``polish`` the won routes are then 2-opted
    individually (allocation unchanged). ``reassign`` re-auctions the lost points the same way
    into the survivors' remaining routes, starting from their current positions.
    """

    name = "auction_minmax"

    def __init__(self, polish: bool = True) -> None:
        self.polish = bool(polish)

    def _run(self, coords, starts, routes, items, ctx: RouteContext) -> list[list[int]]:
        out = auction(coords, starts, routes, items, _speed(ctx), ctx.scan_time_s)
        return polish(coords, starts, out) if self.polish else out

    def plan_routes(
        self, points: np.ndarray, depots: np.ndarray, ctx: RouteContext
    ) -> list[np.ndarray]:
        pts, dep = check_plan_inputs(points, depots)
        routes = self._run(pts, dep, [[] for _ in dep], list(range(len(pts))), ctx)
        return [np.asarray(r, dtype=np.intp) for r in routes]

    def reassign(
        self,
        lost_points: np.ndarray,
        positions: np.ndarray,
        remaining: list[np.ndarray],
        ctx: RouteContext,
    ) -> list[np.ndarray]:
        # Survivors' orders are kept; the lost points are auctioned into them (then polished).
        return _reassign_by_auction(
            lost_points,
            positions,
            remaining,
            ctx,
            lambda c, p, r: polish(c, p, r) if self.polish else r,
        )


def _speed(ctx: RouteContext) -> float:
    return float(ctx.speed_mps)  # validated by RouteContext
