"""Sampling the Mission Zone and k-means clustering (paper III-B, "Sample the Mission Zone").

The GMP scatters random points over the Mission Zone and clusters them with k-means into K
clusters; the centroids are the mission points and the clusters form a Voronoi partition.

``kmeans`` is Lloyd's algorithm with the paper's two steps: the assignment step (Eq. 1) done as a
nearest-centroid query on a ``cKDTree`` and the update step (Eq. 2) done with ``np.bincount``.
Why not ``scipy.cluster.vq.kmeans2``: its assignment is a dense S x K distance computation, so one
iteration at S = 50,000 samples and K = 10,000 clusters costs 5e8 distance evaluations; a k-d tree
query is O(S log K) per iteration, which keeps the 1,000-UAV / 10,000-point plan within seconds.

``project_to_free`` is a documented deviation from the paper: the paper's zones never put a
centroid inside an obstacle; ours may (obstacles are random), so any mission point inside an
inflated obstacle or too close to a wall is moved to the nearest free spot.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.geometry import as_obstacles, as_points, check_finite

# k-means++ seeding costs O(S * K) (one distance pass per chosen centre); above this many
# sample-centre products the seeding is a uniform draw of K distinct samples instead.
_KMEANSPP_MAX_WORK = 5_000_000


def _zone(zone_size: tuple[float, float]) -> tuple[float, float]:
    w, h = (float(v) for v in zone_size)
    if not (w > 0 and h > 0):
        raise ValueError(f"zone_size: {zone_size!r}, expected two positive numbers (W, H)")
    return w, h


def sample_zone(
    zone_size: tuple[float, float],
    n_samples: int,
    rng: np.random.Generator,
    obstacles: np.ndarray | None = None,
    clearance: float = 0.0,
) -> np.ndarray:
    """Uniform random points over ``[0, W] x [0, H]`` (the paper's Mission Zone sampling).

    With ``obstacles``, points closer than ``r + clearance`` to an obstacle centre are rejected
    and redrawn, so the k-means centroids gravitate to free space.

    Returns:
        ``(n_samples, 2)`` float array.
    """
    w, h = _zone(zone_size)
    if not isinstance(n_samples, (int, np.integer)) or n_samples < 0:
        raise ValueError(f"n_samples: {n_samples!r}, expected an integer >= 0")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected numpy.random.Generator, got {type(rng).__name__}")
    if clearance < 0:
        raise ValueError(f"clearance: {clearance}, expected >= 0")
    obs = as_obstacles(obstacles)
    if obs.shape[0] == 0:
        return rng.uniform((0.0, 0.0), (w, h), size=(int(n_samples), 2))
    otree = cKDTree(obs[:, :2])
    inflated = obs[:, 2] + clearance
    rmax = float(inflated.max())
    out: list[np.ndarray] = []
    have = 0
    for _ in range(1000):
        if have >= n_samples:
            break
        batch = rng.uniform((0.0, 0.0), (w, h), size=(max(2 * (n_samples - have), 64), 2))
        # All (obstacle, sample) pairs closer than the largest inflated radius, then the exact
        # per-obstacle test on those pairs only.
        pairs = otree.sparse_distance_matrix(cKDTree(batch), rmax, output_type="ndarray")
        hit = pairs["v"] < inflated[pairs["i"]]
        keep = np.ones(len(batch), dtype=bool)
        keep[pairs["j"][hit]] = False
        out.append(batch[keep])
        have += int(keep.sum())
    else:  # pragma: no cover - only when obstacles cover (almost) the whole zone
        raise ValueError("obstacles: inflated obstacles leave (almost) no free space to sample")
    return np.concatenate(out)[: int(n_samples)]


def _init_centroids(points: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ seeding for small problems, K distinct random samples for large ones."""
    s = len(points)
    if s * k > _KMEANSPP_MAX_WORK:
        return points[rng.choice(s, size=k, replace=False)].copy()
    x, y = points[:, 0].copy(), points[:, 1].copy()  # 1-D arrays: much faster than (S, 2)
    chosen = np.empty(k, dtype=np.intp)
    chosen[0] = rng.integers(s)
    d2 = (x - x[chosen[0]]) ** 2 + (y - y[chosen[0]]) ** 2
    for i in range(1, k):
        cum = np.cumsum(d2)
        total = cum[-1]
        if total <= 0.0:  # fewer distinct samples than k: the rest are duplicates
            j = int(rng.integers(s))
        else:
            j = min(int(np.searchsorted(cum, rng.uniform(0.0, total))), s - 1)
        chosen[i] = j
        np.minimum(d2, (x - x[j]) ** 2 + (y - y[j]) ** 2, out=d2)
    centres = points[chosen].copy()
    return centres


def kmeans(
    points: np.ndarray,
    k: int,
    rng: np.random.Generator,
    max_iter: int = 100,
    tol: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd's k-means, the paper's Eq. 1-3.

    Args:
        points: ``(S, 2)`` samples, S >= k.
        k: number of clusters K (the number of mission points).
        rng: seeds the initial centroids (k-means++ when S*K is small, else K random samples).
        max_iter: cap on assignment/update rounds.
        tol: stop when at most this fraction of samples changed cluster in a round; the default
            0 is the paper's criterion (assignments no longer change).

    Returns:
        ``(centroids (k, 2), labels (S,))``.
    """
    pts = as_points(points, "points")
    check_finite("points", pts)
    if not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueError(f"k: {k!r}, expected an integer >= 1")
    if len(pts) < k:
        raise ValueError(f"points: {len(pts)} samples for k={k} clusters; need at least k")
    if max_iter < 1:
        raise ValueError(f"max_iter: {max_iter}, expected >= 1")
    if not 0.0 <= tol < 1.0:
        raise ValueError(f"tol: {tol}, expected 0 <= tol < 1")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected numpy.random.Generator, got {type(rng).__name__}")
    k = int(k)
    s = len(pts)
    centroids = _init_centroids(pts, k, rng)
    # Eq. 1 (assignment): each sample joins the cluster of its nearest centroid. We keep, per
    # sample, the distance to its centroid (``upper``) and to the second-nearest (``lower``).
    # When centroids move by ``shift``, ``upper + shift[own]`` and ``lower - max(shift)`` stay
    # valid bounds, and a sample whose upper bound is below its lower bound cannot have changed
    # cluster (Hamerly's bounds), so only the others are re-queried. The assignment is still the
    # exact Eq. 1; late iterations just skip the samples that provably keep their cluster.
    dist, idx = cKDTree(centroids).query(pts, k=2 if k > 1 else 1)
    dist, idx = dist.reshape(s, -1), idx.reshape(s, -1)
    labels = idx[:, 0].astype(np.intp)
    upper = dist[:, 0].copy()
    lower = dist[:, 1].copy() if k > 1 else np.full(s, np.inf)
    for _ in range(max_iter):
        # Eq. 2 (update): each centroid becomes the mean of its members.
        counts = np.bincount(labels, minlength=k)
        sx = np.bincount(labels, weights=pts[:, 0], minlength=k)
        sy = np.bincount(labels, weights=pts[:, 1], minlength=k)
        new = centroids.copy()
        full = counts > 0
        new[full, 0] = sx[full] / counts[full]
        new[full, 1] = sy[full] / counts[full]
        changed = 0
        empty = np.flatnonzero(~full)
        if len(empty):
            # An empty cluster takes over the sample farthest from its centroid, one each
            # (deterministic: ties broken by sample index), so every cluster stays in use.
            far = np.argsort(-upper, kind="stable")[: len(empty)]
            new[empty] = pts[far]
            labels[far] = empty
            upper[far] = 0.0
            lower[far] = -np.inf  # unknown: force a re-query
            changed = len(empty)
        shift = np.hypot(*(new - centroids).T)
        centroids = new
        upper += shift[labels]
        lower -= shift.max()
        check = np.flatnonzero(upper > lower)
        if len(check):
            upper[check] = np.hypot(*(pts[check] - centroids[labels[check]]).T)
            check = check[upper[check] > lower[check]]
        if len(check):
            d, i = cKDTree(centroids).query(pts[check], k=2 if k > 1 else 1)
            d, i = d.reshape(len(check), -1), i.reshape(len(check), -1)
            changed += int(np.count_nonzero(i[:, 0] != labels[check]))
            labels[check] = i[:, 0]
            upper[check] = d[:, 0]
            lower[check] = d[:, 1] if k > 1 else np.inf
        # Eq. 3: converged when the assignments no longer change (the objective is stationary);
        # the centroids are then the means of the final clusters.
        if changed <= tol * s:
            if changed:  # tol > 0: refresh the means of the last assignment
                counts = np.bincount(labels, minlength=k)
                ok = counts > 0
                centroids[ok, 0] = np.bincount(labels, pts[:, 0], k)[ok] / counts[ok]
                centroids[ok, 1] = np.bincount(labels, pts[:, 1], k)[ok] / counts[ok]
            break
    return centroids, labels


def project_to_free(
    points: np.ndarray,
    obstacles: np.ndarray | None,
    clearance: float,
    zone_size: tuple[float, float],
    drone_radius: float,
) -> np.ndarray:
    """Move points inside inflated obstacles or too close to a wall to the nearest free spot.

    The required gap ``g = max(clearance, drone_radius)`` is kept both from every obstacle
    surface (distance to centre >= r + g) and from every wall. ``clearance`` is normally the path
    planner's clearance (drone radius plus margin); ``drone_radius`` is the floor that keeps the
    hull inside the zone even with ``clearance = 0``. The nearest free spot is exact: it is the
    closest candidate among radial projections onto each violated circle, the wall clamp, and the
    corners formed by two constraints (circle-circle, circle-wall, wall-wall). A deviation from
    the paper, whose hand-made zones never put a centroid inside an obstacle.

    Returns:
        a new ``(n, 2)`` array; free points are returned unchanged.
    """
    pts = as_points(points, "points").copy()
    check_finite("points", pts)
    obs = as_obstacles(obstacles)
    w, h = _zone(zone_size)
    if clearance < 0 or drone_radius < 0:
        raise ValueError("clearance, drone_radius: expected >= 0")
    gap = max(float(clearance), float(drone_radius))
    if 2 * gap >= min(w, h):
        raise ValueError(f"clearance: gap {gap} leaves no free space in zone {zone_size!r}")
    free = _FreeSpace(
        obs[:, :2], obs[:, 2] + gap, np.array([gap, gap]), np.array([w - gap, h - gap])
    )
    for i in np.flatnonzero(~free.is_free(pts)):
        pts[i] = free.nearest_free(pts[i])
    return pts


class _FreeSpace:
    """The box ``[lo, hi]`` minus open discs; exact nearest free point of any query point."""

    def __init__(self, centres: np.ndarray, radii: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        self.c, self.r, self.lo, self.hi = centres, radii, lo, hi
        self.rmax = float(radii.max()) if len(radii) else 0.0
        self.tree = cKDTree(centres) if len(radii) else None
        # Boundary candidates sit this far outside their circle so that they test as free.
        self.eps = 1e-9 * max(float(np.max(hi)), 1.0)

    def is_free(self, q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(q)
        ok = np.all(q >= self.lo - 1e-12, axis=1) & np.all(q <= self.hi + 1e-12, axis=1)
        if self.tree is not None and len(q):
            pairs = cKDTree(q).sparse_distance_matrix(self.tree, self.rmax, output_type="ndarray")
            inside = pairs["v"] < self.r[pairs["j"]]
            ok[pairs["i"][inside]] = False
        return ok

    def nearest_free(self, p: np.ndarray) -> np.ndarray:
        """Nearest point of the free set (exact up to eps).

        The nearest free point lies on the boundary of at most two active constraints (a circle
        or a wall). Candidates from the circles whose boundary passes within ``reach`` of ``p``
        contain it whenever one of them is free and within ``reach``; ``reach`` doubles until so.
        """
        span = float(np.hypot(*(self.hi - self.lo))) + 2 * self.rmax + 1.0
        reach = max(self.rmax, 1e-3)
        while True:
            if self.tree is None:
                near = np.zeros(0, dtype=np.intp)
            else:
                near = np.asarray(self.tree.query_ball_point(p, reach + self.rmax), dtype=np.intp)
                near = near[np.hypot(*(self.c[near] - p).T) - self.r[near] <= reach]
            cand = self._candidates(p, np.sort(near))
            cand = cand[self.is_free(cand)]
            dist = np.hypot(*(cand - p).T)
            if len(cand) and (dist.min() <= reach or reach >= span):
                return cand[int(np.argmin(dist))].copy()
            if reach >= span:
                raise ValueError("obstacles: no free spot left in the zone for a mission point")
            reach *= 2.0

    def _candidates(self, p: np.ndarray, near: np.ndarray) -> np.ndarray:
        lo, hi = self.lo, self.hi
        out = [
            np.clip(p, lo, hi)[None, :],
            np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]]),
        ]
        if len(near) == 0:
            return np.vstack(out)
        c, r = self.c[near], self.r[near] + self.eps
        v = p - c
        n = np.hypot(*v.T)
        u = np.where((n > 1e-12)[:, None], v / np.where(n > 1e-12, n, 1.0)[:, None], [1.0, 0.0])
        out.append(c + u * r[:, None])  # radial projections
        for axis, val in ((0, lo[0]), (0, hi[0]), (1, lo[1]), (1, hi[1])):  # circle-wall
            off = val - c[:, axis]
            ok = np.abs(off) <= r
            half = np.sqrt(np.maximum(r[ok] ** 2 - off[ok] ** 2, 0.0))
            for sgn in (-1.0, 1.0):
                q = np.empty((int(ok.sum()), 2))
                q[:, axis] = val
                q[:, 1 - axis] = c[ok, 1 - axis] + sgn * half
                out.append(q)
        if len(near) > 1:  # circle-circle
            a, b = np.triu_indices(len(near), k=1)
            dv = c[b] - c[a]
            d = np.hypot(*dv.T)
            ok = (d > 1e-12) & (d <= r[a] + r[b]) & (d >= np.abs(r[a] - r[b]))
            a, b, dv, d = a[ok], b[ok], dv[ok], d[ok]
            x = (d**2 + r[a] ** 2 - r[b] ** 2) / (2 * d)
            y = np.sqrt(np.maximum(r[a] ** 2 - x**2, 0.0))
            e = dv / d[:, None]
            base = c[a] + x[:, None] * e
            perp = np.stack([-e[:, 1], e[:, 0]], axis=1)
            out += [base + y[:, None] * perp, base - y[:, None] * perp]
        return np.vstack(out)
