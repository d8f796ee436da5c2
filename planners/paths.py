"""Shortest collision-free paths over the known obstacle map (the AMP's trajectory planner).

Obstacles are discs inflated by ``clearance`` (drone radius plus a safety margin); the drone's
centre must stay outside every inflated disc and inside the zone shrunk by ``clearance``.

Method: a visibility graph. Each inflated disc is approximated by a circumscribed regular polygon
(vertices at ``R / cos(pi / n)``), whose vertices are the graph nodes; nodes inside another
inflated disc are dropped and nodes beyond the shrunk zone are clamped back into it. Two nodes are
joined when the segment between them clears every inflated disc (a vectorised segment-circle
test against the true discs, shrunk by a relative 1e-6 so that polygon edges, which touch their
disc at one point, stay visible). Since segments are tested against the discs themselves, every
path is collision-free whatever the node set; since the polygons contain the discs, the shortest
path around the polygons is in the graph, so a path is at most as long as the taut string around
discs of radius ``R / cos(pi / n)`` and at least as long as around discs of radius ``R``.

The static graph is built once in ``__init__`` (up to ``_APSP_MAX`` nodes, its all-pairs shortest
paths too, each source's row computed when a query first needs it); a query only connects start
and goal to the nodes they see. On big maps the static
edges are limited to node pairs closer than ``max_edge_m`` (default three mean obstacle spacings)
and candidate discs per segment come from a k-d tree; the returned polyline is then shortened by
string pulling, which restores straight runs across open space.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra, shortest_path
from scipy.spatial import cKDTree
from swarmzoo.envs.geometry import as_obstacles
from swarmzoo.planners.sampling import project_to_free

_APSP_MAX = 1500  # nodes; above this, per-query Dijkstra on the sparse graph
_DENSE_PAIRS_MAX = 2_000_000  # pair x disc tests for the unlimited (exact) graph
_SHRINK = 1.0 - 1e-6
_LAZY_FILLS = 32  # queries that compute their own all-pairs rows before the rest are filled


def segments_clear(
    a: np.ndarray, b: np.ndarray, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """``(P,)`` bool: segment ``a[p]-b[p]`` keeps at least ``radii[m]`` from every ``centres[m]``."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    if len(centres) == 0:
        return np.ones(max(len(a), len(b)), dtype=bool)
    ab = b - a  # (P, 2)
    ac = centres[None, :, :] - a[:, None, :]  # (P, M, 2)
    den = np.einsum("pd,pd->p", ab, ab)
    t = np.einsum("pmd,pd->pm", ac, ab) / np.where(den > 0, den, 1.0)[:, None]
    t = np.clip(t, 0.0, 1.0)
    closest = ac - t[:, :, None] * ab[:, None, :]
    d2 = np.einsum("pmd,pmd->pm", closest, closest)
    return np.all(d2 >= radii[None, :] ** 2, axis=1)


class PathPlanner:
    """Visibility-graph shortest paths with clearance over static circular obstacles.

    Args:
        obstacles: ``(M, 3)`` rows ``(x, y, r)``.
        zone_size: ``(W, H)``.
        clearance: drone radius plus margin; discs are inflated by it and walls kept this far.
        n_sides: polygon sides per disc (default 12, or 8 above 60 obstacles).
        max_edge_m: longest static graph edge (default: unlimited up to moderate maps, else three
            mean obstacle spacings).
    """

    def __init__(
        self,
        obstacles: np.ndarray,
        zone_size: tuple[float, float],
        clearance: float,
        n_sides: int | None = None,
        max_edge_m: float | None = None,
    ) -> None:
        obs = as_obstacles(obstacles)
        w, h = (float(v) for v in zone_size)
        if not (w > 0 and h > 0):
            raise ValueError(f"zone_size: {zone_size!r}, expected positive (W, H)")
        if not clearance >= 0 or 2 * clearance >= min(w, h):
            raise ValueError(f"clearance: {clearance}, expected 0 <= clearance < min(W, H) / 2")
        m = len(obs)
        n_sides = n_sides if n_sides is not None else (12 if m <= 60 else 8)
        if n_sides < 3:
            raise ValueError(f"n_sides: {n_sides}, expected >= 3")
        self.obstacles = obs
        self.zone_size = (w, h)
        self.clearance = float(clearance)
        self.n_sides = int(n_sides)
        self.centres = obs[:, :2].copy()
        self.radii = obs[:, 2] + self.clearance  # inflated discs (what must not be entered)
        self._test_radii = self.radii * _SHRINK
        self._lo = np.array([self.clearance, self.clearance])
        self._hi = np.array([w - self.clearance, h - self.clearance])
        self._tree = cKDTree(self.centres) if m else None
        self.vertices = self._make_vertices()
        nv = len(self.vertices)
        if max_edge_m is None and (nv * (nv - 1) // 2) * max(m, 1) > _DENSE_PAIRS_MAX:
            max_edge_m = 3.0 * float(np.sqrt(w * h / max(m, 1)))
        self.max_edge_m = max_edge_m
        self._graph = self._make_graph()
        self._coo = self._graph.tocoo()
        self._vtree = cKDTree(self.vertices) if len(self.vertices) else None
        self._dist = self._pred = None
        if nv <= _APSP_MAX:  # all-pairs rows, each filled on first use (`_fill_rows`)
            self._dist, self._pred = np.empty((nv, nv)), np.empty((nv, nv), dtype=np.int32)
            self._row_done = np.zeros(nv, dtype=bool)
            self._fills = 0
        self.last_reachable = True

    # ----- construction -------------------------------------------------------------------
    def _make_vertices(self) -> np.ndarray:
        if len(self.centres) == 0:
            return np.zeros((0, 2))
        k = np.arange(self.n_sides)
        ang = 2 * np.pi * k / self.n_sides
        ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        rc = self.radii / np.cos(np.pi / self.n_sides) * (1 + 1e-9)
        verts = (self.centres[:, None, :] + rc[:, None, None] * ring[None, :, :]).reshape(-1, 2)
        verts = np.clip(verts, self._lo, self._hi)  # clamped nodes are still checked below
        return verts[self._points_free(verts)]

    def _points_free(self, pts: np.ndarray) -> np.ndarray:
        pts = np.atleast_2d(pts)
        ok = np.all(pts >= self._lo - 1e-9, axis=1) & np.all(pts <= self._hi + 1e-9, axis=1)
        if len(self.centres):
            d2 = np.sum((pts[:, None, :] - self.centres[None, :, :]) ** 2, axis=2)
            ok &= np.all(d2 >= self._test_radii[None, :] ** 2, axis=1)
        return ok

    def _make_graph(self) -> csr_matrix:
        v = self.vertices
        nv = len(v)
        if nv < 2:
            return csr_matrix((nv, nv))
        if self.max_edge_m is None:
            i, j = np.triu_indices(nv, k=1)
            keep = np.zeros(len(i), dtype=bool)
            chunk = max(1, 2_000_000 // max(len(self.centres), 1))
            for s in range(0, len(i), chunk):
                sl = slice(s, s + chunk)
                keep[sl] = segments_clear(v[i[sl]], v[j[sl]], self.centres, self._test_radii)
        else:
            pairs = cKDTree(v).query_pairs(self.max_edge_m, output_type="ndarray")
            i, j = pairs[:, 0], pairs[:, 1]
            keep = self._pairs_clear_culled(v[i], v[j])
        i, j = i[keep], j[keep]
        wts = np.hypot(*(v[i] - v[j]).T) + 1e-12  # > 0: a stored zero would mean "no edge"
        g = coo_matrix((wts, (i, j)), shape=(nv, nv))
        return (g + g.T).tocsr()

    def _pairs_clear_culled(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Like ``segments_clear`` but only tests discs near each segment (k-d tree on midpoints)."""
        mid = (a + b) / 2
        half = float(np.max(np.hypot(*(b - a).T))) / 2 if len(a) else 0.0
        mtree = cKDTree(mid)
        blocked = np.zeros(len(a), dtype=bool)
        for m, near in enumerate(mtree.query_ball_point(self.centres, self._test_radii + half)):
            if not near:
                continue
            near = np.asarray(near)
            ok = segments_clear(
                a[near], b[near], self.centres[m : m + 1], self._test_radii[m : m + 1]
            )
            blocked[near[~ok]] = True
        return ~blocked

    def _fill_rows(self, rows: np.ndarray) -> None:
        """Compute the all-pairs rows ``rows`` not yet known (Dijkstra from each node, as the
        all-pairs run does row by row: the same numbers); after ``_LAZY_FILLS`` partial fills,
        all the remaining rows at once."""
        need = rows[~self._row_done[rows]]
        if len(need) == 0:
            return
        self._fills += 1
        if self._fills > _LAZY_FILLS:
            need = np.flatnonzero(~self._row_done)
        self._dist[need], self._pred[need] = shortest_path(
            self._graph, method="D", directed=False, return_predecessors=True, indices=need
        )
        self._row_done[need] = True

    # ----- queries ------------------------------------------------------------------------
    def _free_point(self, p: np.ndarray, name: str) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"{name}: expected a finite (2,) position, got {p!r}")
        if self._points_free(p)[0]:
            return p
        # Inside an inflated disc or too near a wall: move to the nearest free spot first.
        return project_to_free(p[None, :], self.obstacles, self.clearance, self.zone_size, 0.0)[0]

    def is_segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when segment ``a-b`` stays in the shrunk zone and outside every inflated disc."""
        a = np.asarray(a, dtype=np.float64).reshape(2)
        b = np.asarray(b, dtype=np.float64).reshape(2)
        if not (self._points_free(a)[0] and self._points_free(b)[0]):
            return False
        return bool(segments_clear(a, b, self.centres, self._test_radii)[0])

    def _visible_from(self, p: np.ndarray) -> np.ndarray:
        """Indices of the graph nodes that ``p`` sees (on big maps: those within max_edge_m)."""
        v = self.vertices
        if len(v) == 0:
            return np.zeros(0, dtype=np.intp)
        if self.max_edge_m is not None:
            near = np.asarray(self._vtree.query_ball_point(p, self.max_edge_m), dtype=np.intp)
            if len(near):
                a = np.broadcast_to(p, (len(near), 2))
                seen = near[self._pairs_clear_culled(a, v[near])]
                if len(seen):
                    return np.sort(seen)
        ok = segments_clear(np.broadcast_to(p, v.shape), v, self.centres, self._test_radii)
        return np.flatnonzero(ok)

    def _solve(self, start: np.ndarray, goal: np.ndarray) -> tuple[list[np.ndarray], float]:
        s = self._free_point(start, "start")
        g = self._free_point(goal, "goal")
        if segments_clear(s, g, self.centres, self._test_radii)[0]:
            return [s, g], float(np.hypot(*(g - s)))
        vs, vg = self._visible_from(s), self._visible_from(g)
        if len(vs) == 0 or len(vg) == 0:
            return [s, g], np.inf
        ds = np.hypot(*(self.vertices[vs] - s).T)
        dg = np.hypot(*(self.vertices[vg] - g).T)
        if self._dist is not None:
            self._fill_rows(vs)
            tot = ds[:, None] + self._dist[np.ix_(vs, vg)] + dg[None, :]
            a, b = np.unravel_index(int(np.argmin(tot)), tot.shape)
            length = float(tot[a, b])
            if not np.isfinite(length):
                return [s, g], np.inf
            nodes = self._walk(self._pred[vs[a]], vs[a], vg[b])
        else:
            length, nodes = self._dijkstra(vs, ds, vg, dg)
            if not np.isfinite(length):
                return [s, g], np.inf
        pts = [s] + [self.vertices[k] for k in nodes] + [g]
        pts = self._string_pull(pts)
        return pts, float(sum(np.hypot(*(q - p)) for p, q in itertools.pairwise(pts)))

    @staticmethod
    def _walk(pred_row: np.ndarray, src: int, dst: int) -> list[int]:
        nodes = [int(dst)]
        while nodes[-1] != src:
            nodes.append(int(pred_row[nodes[-1]]))
        return nodes[::-1]

    def _dijkstra(self, vs, ds, vg, dg) -> tuple[float, list[int]]:
        nv = len(self.vertices)
        s_node, g_node = nv, nv + 1
        g = self._coo
        rows = np.concatenate([g.row, np.full(len(vs), s_node), vg])
        cols = np.concatenate([g.col, vs, np.full(len(vg), g_node)])
        vals = np.concatenate([g.data, ds + 1e-12, dg + 1e-12])
        aug = csr_matrix((vals, (rows, cols)), shape=(nv + 2, nv + 2))
        dist, pred = dijkstra(aug, directed=True, indices=s_node, return_predecessors=True)
        if not np.isfinite(dist[g_node]):
            return np.inf, []
        nodes = self._walk(pred, s_node, g_node)
        return float(dist[g_node]), nodes[1:-1]

    def _string_pull(self, pts: list[np.ndarray]) -> list[np.ndarray]:
        """Greedy shortcutting: from each kept waypoint jump to the farthest visible later one."""
        if len(pts) <= 2:
            return pts
        arr = np.asarray(pts)
        out = [arr[0]]
        i = 0
        while i < len(arr) - 1:
            later = arr[i + 1 :]
            ok = segments_clear(
                np.broadcast_to(arr[i], later.shape), later, self.centres, self._test_radii
            )
            j = i + 1 + int(np.flatnonzero(ok).max()) if ok.any() else i + 1
            out.append(arr[j])
            i = j
        return out

    def plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Waypoints ``(L, 2)`` from ``start`` to ``goal``, both included.

        A start inside an inflated disc (or too near a wall) is first moved to the nearest free
        spot: the path then begins ``[start, free_start, ...]``, a short move straight out. A goal
        that is not free is replaced by its nearest free spot (the path ends there). When the goal
        cannot be reached, the straight segment is returned and ``last_reachable`` is False.
        """
        s_raw = np.asarray(start, dtype=np.float64).reshape(-1)
        pts, length = self._solve(start, goal)
        self.last_reachable = bool(np.isfinite(length))
        if not np.allclose(pts[0], s_raw):
            pts = [s_raw] + pts
        return np.asarray(pts, dtype=np.float64)

    def path_length(self, start: np.ndarray, goal: np.ndarray) -> float:
        """Length of ``plan(start, goal)`` from the free start (inf when unreachable)."""
        return self._solve(start, goal)[1]


_PLANNERS: dict[tuple, PathPlanner] = {}


def shared_planner(
    obstacles: np.ndarray, zone_size: tuple[float, float], clearance: float
) -> PathPlanner:
    """A `PathPlanner` for this map, built once per process and shared (its graph is a pure
    function of the public map; building it for 64 drones costs seconds each). Keeps the last
    eight maps."""
    obs = np.ascontiguousarray(as_obstacles(obstacles), dtype=np.float64)
    key = (obs.tobytes(), tuple(float(v) for v in zone_size), float(clearance))
    planner = _PLANNERS.get(key)
    if planner is None:
        if len(_PLANNERS) >= 8:
            _PLANNERS.pop(next(iter(_PLANNERS)))
        planner = _PLANNERS[key] = PathPlanner(obs, zone_size, clearance)
    return planner
