"""Checks of a `ScenarioConfig` that span several fields, and the normal form of its geometry.

`swarmzoo.envs.config.ScenarioConfig.__post_init__` calls these while the frozen config is
built: the geometry rows (``obstacles``, ``takeoff_layout``, ``target``) become tuples of
floats with their shape checked, the padded coverage grid must fit the cell budget for every
zone the scenario can draw (`largest_zone`), and drawn obstacle layouts must stay under the
packing limit. Each failure is a `ValueError` naming the field and what is allowed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from swarmzoo.envs.config_limits import (
    MAX_GRID_CELLS,
    MAX_OBSTACLES,
    MAX_PACKING,
    TAKEOFF_LAYOUTS,
)
from swarmzoo.envs.validation import as_tuple as _seq
from swarmzoo.envs.validation import check as _check
from swarmzoo.envs.validation import finite as _finite
from swarmzoo.envs.validation import short as _short

if TYPE_CHECKING:
    from swarmzoo.envs.config import ScenarioConfig


def largest_zone(cfg: ScenarioConfig) -> tuple[float, float]:
    """``(W, H)`` (m) that every zone of ``cfg`` fits in: the zone itself, and with ``random``
    the square whose side is the largest of the zone's sides and the ``random`` range's upper
    end (each reset draws both sides from that range).

    The one rule for what is sized for any draw: the observation and state bounds
    (`swarmzoo.envs.spaces`), the coverage-grid cell budget, and the row stride of the batched
    coverage grids (`swarmzoo.envs.batch_coverage.BatchCoverage`).
    """
    W, H = cfg.zone
    if cfg.random is not None:
        W = H = max(W, H, cfg.random.zone_m[1])
    return (float(W), float(H))


def check_coverage_cells(cfg: ScenarioConfig) -> None:
    """The padded coverage grid (`swarmzoo.envs.coverage.CoverageGrid`) fits the cell budget
    for every zone this scenario can draw (`largest_zone`)."""
    ph = cfg.physics
    W, H = largest_zone(cfg)
    cell = ph.coverage_cell
    pad = math.ceil(ph.camera.detection_range_m / cell) + 3
    cells = (math.ceil(W / cell) + 2 * pad) * (math.ceil(H / cell) + 2 * pad)
    _check(
        cells <= MAX_GRID_CELLS,
        "coverage_cell",
        f"a {W:g} x {H:g} m zone in cells of {cell:g} m needs {cells} coverage cells; the "
        f"cell budget is {MAX_GRID_CELLS} (raise coverage_cell or shrink the zone)",
    )


def check_packing(cfg: ScenarioConfig) -> None:
    """Obstacle packing limit (`MAX_PACKING`) of drawn layouts: count or density."""
    if cfg.obstacles is not None:
        return
    from swarmzoo.envs.layout import obstacle_spacing

    s, wall = obstacle_spacing(cfg.obstacle_radius, cfg.physics.drone_radius)
    disc = math.pi * s * s / 4.0
    if cfg.random is not None:
        dhi = cfg.random.obstacles_per_100m2[1]
        lo, hi = cfg.random.zone_m
        worst = 0.0  # the packing fraction is highest in the smallest / largest zone
        for side in (lo, hi):
            reach = max(side - 2 * wall + s, 1e-9) ** 2
            n = round(dhi * side * side / 100.0)
            worst = max(worst, n * disc / reach if n else 0.0)
        _check(
            worst <= MAX_PACKING,
            "random.obstacles_per_100m2",
            f"hi = {dhi:g} per 100 m^2 packs obstacles to {worst:.2f} of the area (spacing "
            f"{s:.2f} m); the packing limit is {MAX_PACKING}",
        )
        _check(
            round(dhi * hi * hi / 100.0) <= MAX_OBSTACLES,
            "random.obstacles_per_100m2",
            f"hi = {dhi:g} per 100 m^2 gives more than {MAX_OBSTACLES} obstacles in a "
            f"{hi:g} m zone",
        )
        return
    if cfg.n_obstacles == 0:
        return
    W, H = cfg.zone
    reach = max(W - 2 * wall + s, 0.0) * max(H - 2 * wall + s, 0.0)
    frac = cfg.n_obstacles * disc / reach if reach > 0 else math.inf
    _check(
        frac <= MAX_PACKING,
        "n_obstacles",
        f"{cfg.n_obstacles} obstacles (centre spacing {s:.2f} m, {wall:.2f} m from the "
        f"walls) would fill {min(frac, 99.0):.2f} of a {W:g} x {H:g} m zone; the packing "
        f"limit is {MAX_PACKING} (at most {int(MAX_PACKING * reach / disc)} here)",
    )


def normalise_obstacles(cfg: ScenarioConfig) -> None:
    """Explicit ``obstacles`` rows as ``(x, y, r)`` float tuples (r > 0)."""
    if cfg.obstacles is None:
        return
    rows = []
    rows_in = _seq(cfg.obstacles, "obstacles", "must be a list of [x, y, r] rows", MAX_OBSTACLES)
    for i, row in enumerate(rows_in):
        r = _seq(row, "obstacles", f"row {i} must be [x, y, r]", 3)
        _check(
            len(r) == 3 and all(_finite(v) for v in r),
            "obstacles",
            f"row {i} must be [x, y, r], got {_short(row)}",
        )
        _check(r[2] > 0, "obstacles", f"row {i}: negative or zero radius {r[2]}")
        rows.append((float(r[0]), float(r[1]), float(r[2])))
    object.__setattr__(cfg, "obstacles", tuple(rows))


def normalise_takeoff(cfg: ScenarioConfig) -> None:
    """``takeoff_layout``: one of `TAKEOFF_LAYOUTS`, or one ``(x, y)`` float tuple per drone."""
    t = cfg.takeoff_layout
    if isinstance(t, str):
        _check(
            t in TAKEOFF_LAYOUTS,
            "takeoff_layout",
            f"{_short(t)} is not one of {TAKEOFF_LAYOUTS} or a list of [x, y]",
        )
        return
    pts = []
    what = f"must be one of {TAKEOFF_LAYOUTS} or a list of [x, y]"
    seq = _seq(t, "takeoff_layout", what)
    _check(
        len(seq) == cfg.n_agents,
        "takeoff_layout",
        f"{len(seq)} points given for n_agents={cfg.n_agents}",
    )
    for i, p in enumerate(seq):
        q = _seq(p, "takeoff_layout", f"point {i} must be [x, y]", 2)
        _check(
            len(q) == 2 and all(_finite(v) for v in q),
            "takeoff_layout",
            f"point {i} must be [x, y], got {_short(p)}",
        )
        pts.append((float(q[0]), float(q[1])))
    _check(
        len(pts) == cfg.n_agents,
        "takeoff_layout",
        f"{len(pts)} points given for n_agents={cfg.n_agents}",
    )
    object.__setattr__(cfg, "takeoff_layout", tuple(pts))


def normalise_target(cfg: ScenarioConfig) -> None:
    """``target``: an ``(x, y, z)`` float tuple inside the zone, ``"random"`` or None (not for
    ``find_target``)."""
    t = cfg.target
    if t is None:
        _check(
            cfg.mission != "find_target",
            "target",
            "find_target needs a target [x, y, z] or 'random'",
        )
        return
    if isinstance(t, str):
        _check(t == "random", "target", f"{_short(t)}: allowed are [x, y, z], 'random' or null")
        return
    q = _seq(t, "target", "must be [x, y, z], 'random' or null", 3)
    _check(
        len(q) == 3 and all(_finite(v) for v in q),
        "target",
        f"must be [x, y, z], 'random' or null, got {_short(t)}",
    )
    W, H = cfg.zone
    _check(
        0 < q[0] < W and 0 < q[1] < H and 0 <= q[2] <= cfg.physics.max_altitude,
        "target",
        f"{q} lies outside the zone [0,{W}]x[0,{H}]x[0,max_altitude]",
    )
    object.__setattr__(cfg, "target", (float(q[0]), float(q[1]), float(q[2])))
