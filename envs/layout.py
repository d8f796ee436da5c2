"""Seeded world layouts: takeoff points, obstacle cylinders, target.

The paper gives obstacle counts but not positions, so layouts are drawn from a seed under
spacing rules that keep the free space connected for a drone of radius ``drone_radius``:

* obstacle surfaces are at least ``2 * (drone_radius + PASS_MARGIN_M)`` apart, and as far from
  the walls, so a drone always passes between two obstacles or an obstacle and a wall with
  ``PASS_MARGIN_M`` to spare on each side;
* obstacle centres stay ``TAKEOFF_CLEAR_M`` from every takeoff point and ``TARGET_CLEAR_M`` from
  the target (the target stays visible from the free space around it);
* every accepted layout is verified by a flood fill (`reachable`) over the configuration-space
  grid (obstacles inflated by the drone radius, walls shrunk by it): the free cells must form one
  4-connected component holding every takeoff point; otherwise the layout is redrawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

if TYPE_CHECKING:
    from swarmzoo.envs.config import ScenarioConfig

PASS_MARGIN_M = 0.3  # spare clearance on each side of a drone squeezing through a gap
TAKEOFF_SPACING_M = 1.2  # distance between neighbouring takeoff points
TAKEOFF_WALL_M = 1.0  # first takeoff row / column distance from the wall
TAKEOFF_CLEAR_M = 1.5  # obstacle centre <-> takeoff point
TARGET_CLEAR_M = 1.2  # obstacle centre <-> target (surface ~1 m away)
TARGET_WALL_M = 1.0  # random target distance from walls
TARGET_TAKEOFF_M = 4.0  # random target distance from takeoff points: beyond the camera's
# ~3.05 m range, so no drone sees it from its takeoff point
GRID_RES_M = 0.1  # resolution of the reachability grid
MAX_TRIES = 60  # layout redraws per reset (bounded: reset never hangs)


@dataclass(frozen=True)
class Layout:
    """A concrete world: zone, takeoff points (N,2), obstacles (M,3), target (3,) or None."""

    zone: tuple[float, float]
    takeoff: np.ndarray
    obstacles: np.ndarray
    target: np.ndarray | None


def takeoff_points(layout: str | tuple, n: int, zone: tuple[float, float]) -> np.ndarray:
    """Takeoff points of ``n`` drones.

    ``edge``: rows along the bottom side (y = 1 m, 2.2 m, ...), each row spread evenly over the
    full width with at least 1.2 m between drones. ``clustered``: a tight 1.2 m grid in the
    bottom-left corner. A tuple of ``(x, y)`` is taken as is. Raises ValueError naming
    ``n_agents`` when the drones do not fit.
    """
    W, H = zone
    if not isinstance(layout, str):
        return np.asarray(layout, dtype=np.float64).reshape(n, 2)
    if layout == "edge":
        per_row = int(min(n, max(1, math.floor(W / TAKEOFF_SPACING_M))))
        rows = math.ceil(n / per_row)
        y_last = TAKEOFF_WALL_M + (rows - 1) * TAKEOFF_SPACING_M
        if W / per_row < TAKEOFF_SPACING_M - 1e-9 or y_last > H / 2:
            raise ValueError(
                f"n_agents: {n} drones do not fit in an 'edge' takeoff layout of a {W} x {H} m "
                f"zone (rows of {per_row}, {TAKEOFF_SPACING_M} m apart, in the lower half)"
            )
        pts = []
        for r in range(rows):
            k = min(per_row, n - r * per_row)
            xs = W * (np.arange(k) + 0.5) / k
            pts.extend((x, TAKEOFF_WALL_M + r * TAKEOFF_SPACING_M) for x in xs)
        return np.asarray(pts, dtype=np.float64)
    if layout == "clustered":
        cols = math.ceil(math.sqrt(n))
        rows = math.ceil(n / cols)
        span_x = TAKEOFF_WALL_M + (cols - 1) * TAKEOFF_SPACING_M
        span_y = TAKEOFF_WALL_M + (rows - 1) * TAKEOFF_SPACING_M
        if span_x > W - TAKEOFF_WALL_M or span_y > H - TAKEOFF_WALL_M:
            raise ValueError(
                f"n_agents: {n} drones do not fit in a 'clustered' takeoff layout "
                f"of a {W} x {H} m zone"
            )
        i = np.arange(n)
        return np.stack(
            [
                TAKEOFF_WALL_M + (i % cols) * TAKEOFF_SPACING_M,
                TAKEOFF_WALL_M + (i // cols) * TAKEOFF_SPACING_M,
            ],
            axis=1,
        ).astype(float)
    raise ValueError(f"takeoff_layout: {layout!r} is not 'edge', 'clustered' or a list of [x, y]")


def obstacle_spacing(obstacle_radius: float, drone_radius: float) -> tuple[float, float]:
    """(min centre-to-centre distance between obstacles, min centre distance from a wall)."""
    gap = 2.0 * (drone_radius + PASS_MARGIN_M)
    return 2.0 * obstacle_radius + gap, obstacle_radius + gap


def reachable(
    zone: tuple[float, float], obstacles: np.ndarray, drone_radius: float, points: np.ndarray
) -> bool:
    """True when the drone-centre free space is one 4-connected component holding ``points``."""
    W, H = zone
    nx, ny = math.ceil(W / GRID_RES_M), math.ceil(H / GRID_RES_M)
    xs = (np.arange(nx) + 0.5) * GRID_RES_M
    ys = (np.arange(ny) + 0.5) * GRID_RES_M
    free = np.zeros((ny, nx), dtype=bool)
    inx = (xs >= drone_radius) & (xs <= W - drone_radius)
    iny = (ys >= drone_radius) & (ys <= H - drone_radius)
    free[np.ix_(iny, inx)] = True
    for x, y, r in np.asarray(obstacles, dtype=float).reshape(-1, 3):
        R = r + drone_radius
        x0, x1 = max(0, int((x - R) / GRID_RES_M)), min(nx, int((x + R) / GRID_RES_M) + 2)
        y0, y1 = max(0, int((y - R) / GRID_RES_M)), min(ny, int((y + R) / GRID_RES_M) + 2)
        dx = xs[x0:x1][None, :] - x
        dy = ys[y0:y1][:, None] - y
        free[y0:y1, x0:x1] &= dx * dx + dy * dy >= R * R
    _labels, n_comp = ndimage.label(free)
    if n_comp != 1:
        return False
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    ix = np.clip((pts[:, 0] / GRID_RES_M).astype(int), 0, nx - 1)
    iy = np.clip((pts[:, 1] / GRID_RES_M).astype(int), 0, ny - 1)
    return bool(free[iy, ix].all())


def draw_obstacles(
    rng: np.random.Generator,
    n: int,
    zone: tuple[float, float],
    radius: float,
    drone_radius: float,
    keep_clear: list[tuple[np.ndarray, float]],
) -> np.ndarray:
    """``n`` obstacle rows ``(x, y, r)`` by rejection sampling under the spacing rules.

    ``keep_clear`` lists ``(points (P,2), min centre distance)``. Raises ValueError naming
    ``n_obstacles`` if they cannot be placed.
    """
    W, H = zone
    spacing, wall = obstacle_spacing(radius, drone_radius)
    if n == 0:
        return np.zeros((0, 3))
    if W - 2 * wall <= 0 or H - 2 * wall <= 0:
        raise ValueError(
            f"n_obstacles: a {W} x {H} m zone has no room for obstacles "
            f"({wall:.2f} m from the walls)"
        )
    placed = np.empty((n, 2))
    k = 0
    budget = 200 * n + 1000
    while k < n and budget > 0:
        cand = rng.uniform((wall, wall), (W - wall, H - wall), size=(64, 2))
        budget -= 64
        ok = np.ones(len(cand), dtype=bool)
        for pts, dmin in keep_clear:
            if len(pts):
                d2 = ((cand[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
                ok &= (d2 >= dmin * dmin).all(axis=1)
        cand = cand[ok]
        if k and len(cand):
            # Vectorised pre-filter against the obstacles placed before this batch: the same
            # test, pair by pair, as the sequential loop below, so the same layout results.
            far = np.ones(len(cand), dtype=bool)
            for j0 in range(0, k, 2048):
                d2 = ((placed[j0 : min(k, j0 + 2048)][None, :, :] - cand[:, None, :]) ** 2).sum(-1)
                far &= ~(d2 < spacing * spacing).any(axis=1)
            cand = cand[far]
        k0 = k
        for c in cand:
            if k > k0 and (((placed[k0:k] - c) ** 2).sum(1) < spacing * spacing).any():
                continue
            placed[k] = c
            k += 1
            if k == n:
                break
    if k < n:
        raise ValueError(
            f"n_obstacles: could only place {k} of {n} obstacles in a {W} x {H} m "
            f"zone with {spacing:.2f} m spacing; lower n_obstacles or enlarge zone"
        )
    return np.column_stack([placed, np.full(n, radius)])


def draw_target(
    rng: np.random.Generator, zone: tuple[float, float], takeoff: np.ndarray, altitude: float
) -> np.ndarray:
    """A random target position away from the walls and the takeoff points."""
    W, H = zone
    for _ in range(1000):
        p = rng.uniform((TARGET_WALL_M, TARGET_WALL_M), (W - TARGET_WALL_M, H - TARGET_WALL_M))
        if (((takeoff - p) ** 2).sum(1) >= TARGET_TAKEOFF_M**2).all():
            return np.array([p[0], p[1], altitude])
    raise ValueError(
        f"target: no free spot {TARGET_TAKEOFF_M} m from every takeoff point in a {W} x {H} m zone"
    )


def generate(cfg: ScenarioConfig, rng: np.random.Generator) -> Layout:
    """The concrete layout of ``cfg`` for this reset (zone, takeoff, obstacles, target)."""
    dr = cfg.physics.drone_radius
    zone = cfg.zone
    n_obs = cfg.n_obstacles
    if cfg.random is not None:
        lo, hi = cfg.random.zone_m
        zone = (float(np.round(rng.uniform(lo, hi), 1)), float(np.round(rng.uniform(lo, hi), 1)))
        dlo, dhi = cfg.random.obstacles_per_100m2
        n_obs = round(rng.uniform(dlo, dhi) * zone[0] * zone[1] / 100.0)
    takeoff = takeoff_points(cfg.takeoff_layout, cfg.n_agents, zone)
    if isinstance(cfg.target, str):
        target = draw_target(rng, zone, takeoff, cfg.cruise_altitude)
    elif cfg.target is None:
        target = None
    else:
        target = np.asarray(cfg.target, dtype=np.float64)
    if cfg.obstacles is not None:
        obstacles = np.asarray(cfg.obstacles, dtype=np.float64).reshape(-1, 3)
        return Layout(zone, takeoff, obstacles, target)
    clear = [(takeoff, TAKEOFF_CLEAR_M + cfg.obstacle_radius)]
    if target is not None:
        clear.append((target[None, :2], TARGET_CLEAR_M))
    for _ in range(MAX_TRIES):
        obstacles = draw_obstacles(rng, n_obs, zone, cfg.obstacle_radius, dr, clear)
        if reachable(zone, obstacles, dr, takeoff):
            return Layout(zone, takeoff, obstacles, target)
    raise ValueError(
        f"n_obstacles: no layout with connected free space found in {MAX_TRIES} "
        f"tries for {n_obs} obstacles in {zone}"
    )


def validate_static_geometry(cfg: ScenarioConfig) -> None:
    """Checks that need geometry: drones fit, explicit obstacles/target clear of takeoff points.

    Called from `ScenarioConfig.__post_init__`; raises ValueError naming the field.
    """
    dr = cfg.physics.drone_radius
    zone = cfg.zone if cfg.random is None else (cfg.random.zone_m[0],) * 2
    W, H = zone
    tk = takeoff_points(cfg.takeoff_layout, cfg.n_agents, zone)
    if not isinstance(cfg.takeoff_layout, str):
        if ((tk < dr) | (tk > np.array([W, H]) - dr)).any():
            raise ValueError(
                f"takeoff_layout: every point must be at least drone_radius={dr} m "
                f"inside the {W} x {H} m zone"
            )
        d = np.sqrt(((tk[:, None] - tk[None]) ** 2).sum(-1)) + np.eye(len(tk)) * 1e9
        if (d < 2 * dr).any():
            raise ValueError(
                f"takeoff_layout: takeoff points closer than 2 * drone_radius = {2 * dr} m overlap"
            )
    if (
        isinstance(cfg.target, tuple)
        and (((tk - np.asarray(cfg.target[:2])) ** 2).sum(1) < dr * dr).any()
    ):
        raise ValueError("target: lies on a takeoff point")
    if cfg.obstacles is not None:
        obs = np.asarray(cfg.obstacles, dtype=float).reshape(-1, 3)
        for i, (x, y, r) in enumerate(obs):
            if x - r < 0 or y - r < 0 or x + r > W or y + r > H:
                raise ValueError(f"obstacles: row {i} ({x}, {y}, r={r}) is not inside the zone")
            d = np.sqrt(((tk - (x, y)) ** 2).sum(1))
            if (d < r + dr + 0.1).any():
                j = int(np.argmin(d))
                raise ValueError(
                    f"obstacles: row {i} ({x}, {y}, r={r}) is on takeoff point {j} "
                    f"{tuple(tk[j])}; keep centres >= r + drone_radius + 0.1 m away"
                )
            if (
                isinstance(cfg.target, tuple)
                and math.hypot(x - cfg.target[0], y - cfg.target[1]) < r
            ):
                raise ValueError(f"obstacles: row {i} contains the target {cfg.target}")
        if not reachable(zone, obs, dr, tk):
            raise ValueError(
                "obstacles: the layout splits the free space or blocks a takeoff "
                "point; a drone of drone_radius must be able to reach every cell"
            )
    elif cfg.random is None and cfg.n_obstacles > 0:
        # Feasibility of the count: one seeded draw must succeed (raises naming n_obstacles).
        generate(cfg, np.random.default_rng(0))
    if cfg.random is not None:
        _check_random_feasible(cfg, tk)
    elif cfg.target == "random":
        draw_target(np.random.default_rng(0), zone, tk, cfg.cruise_altitude)


def _check_random_feasible(cfg: ScenarioConfig, tk: np.ndarray) -> None:
    """The ``random`` scenario's hardest draw works: the smallest zone with the highest density
    (and a random target in it). Raises ValueError naming the ``random`` field."""
    lo = cfg.random.zone_m[0]
    dhi = cfg.random.obstacles_per_100m2[1]
    rng = np.random.default_rng(0)
    try:
        target = None
        if isinstance(cfg.target, str):
            target = draw_target(rng, (lo, lo), tk, cfg.cruise_altitude)
        clear = [(tk, TAKEOFF_CLEAR_M + cfg.obstacle_radius)]
        if target is not None:
            clear.append((target[None, :2], TARGET_CLEAR_M))
        n = round(dhi * lo * lo / 100.0)
        draw_obstacles(rng, n, (lo, lo), cfg.obstacle_radius, cfg.physics.drone_radius, clear)
    except ValueError as exc:
        raise ValueError(
            f"random: the smallest zone ({lo:g} x {lo:g} m) at the highest density "
            f"({dhi:g} per 100 m^2) cannot be drawn: {exc}"
        ) from None
