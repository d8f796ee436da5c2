"""Compiled (numba) kernels of the one-world dense sensors: lidar, camera coverage, teammates.

A world with few drones and few obstacles (every Table I scenario) is on the dense paths of
`swarmzoo.envs.sensors.sensor_path` (`DENSE`, one world; `BATCH`, the worlds of a batch): every
ray against every circle. In numpy that is a few dozen small array operations per step, and
their per-call overhead, not the arithmetic, is the cost of the PettingZoo env's step. These
kernels do the same arithmetic in one compiled loop each.

**Same numbers.** Each kernel performs the floating-point operations of the numpy formula it
replaces, term for term and in the same order (``b = wx*dx + wy*dy``, ``t = b - sqrt(b*b - cc)``,
the wall distance ``|1/d| h - (1/d)(p - h)``), with numpy's NaN rules for ``fmin`` / ``minimum``
/ ``maximum``; minima are exact whatever their order. No fast-math, so nothing is fused or
reassociated. ``tests/test_env_sensor_kernels.py`` checks every kernel against the numpy formula
bit for bit, and ``tests/test_env_vector.py`` checks the one-world env (these kernels) against
the batched core (numpy) bit for bit.

Why numba and not more numpy: the arrays are tiny (6 drones x 16 rays x ~30 circles), so numpy's
~1 us per call dominates; numba is the well-kept way to compile such a loop without a C
extension. Kernels are compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_INF = np.inf


@njit(cache=True)
def _ray_min(px, py, cx, cy, r2, skip, dx, dy, out_row):
    """Nearest hit in front along rays ``(dx[k], dy[k])`` from ``(px, py)`` against circles
    ``(cx, cy, r2)`` (circle ``skip`` left out; -1 for none), into ``out_row`` (``fmin`` with
    what is there). Returns True when the origin is inside a circle (``cc < 0``)."""
    inside = False
    R = dx.shape[0]
    for j in range(cx.shape[0]):
        if j == skip:
            continue
        wx = cx[j] - px
        wy = cy[j] - py
        cc = wx * wx
        cc += wy * wy
        cc -= r2[j]
        if cc < 0.0:
            inside = True
        for k in range(R):
            b = wx * dx[k]
            b += wy * dy[k]
            if not b >= 0.0:
                continue
            disc = b * b
            disc -= cc
            t = b - math.sqrt(disc) if disc >= 0.0 else math.nan
            cur = out_row[k]
            if not (cur <= t or math.isnan(t)):  # fmin(cur, t): NaN t is skipped
                out_row[k] = t
    return inside


@njit(cache=True)
def _lidar_world(pos, active, ox, oy, or2, rd2, dx, dy, hx, hy, max_range, out):
    """One world's lidar into ``out`` ``(n, R)`` (see `lidar_dense`)."""
    n, R = dx.shape
    m = ox.shape[0]
    cx = np.empty(m + n)
    cy = np.empty(m + n)
    r2 = np.empty(m + n)
    cx[:m] = ox
    cy[:m] = oy
    r2[:m] = or2
    for j in range(n):
        cx[m + j] = pos[j, 0]
        cy[m + j] = pos[j, 1]
        r2[m + j] = rd2 if active[j] else -_INF
    out[:] = _INF
    for i in range(n):
        px, py = pos[i, 0], pos[i, 1]
        row = out[i]
        if _ray_min(px, py, cx, cy, r2, m + i, dx[i], dy[i], row):
            row[:] = 0.0
        for k in range(R):
            inv = 1.0 / dx[i, k]
            tx = abs(inv) * hx - inv * (px - hx)
            inv = 1.0 / dy[i, k]
            ty = abs(inv) * hy - inv * (py - hy)
            # fmin(tx, ty), then maximum(t, 0), minimum(range, t), minimum(range, max_range)
            t = tx if (tx <= ty or math.isnan(ty)) else ty
            if not (t >= 0.0 or math.isnan(t)):
                t = 0.0
            r = row[k]
            if not (r <= t or math.isnan(r)):
                r = t
            if not (r <= max_range or math.isnan(r)):
                r = max_range
            row[k] = r


@njit(cache=True)
def lidar_dense(pos, active, ox, oy, or2, rd2, dx, dy, half, max_range):
    """``(n, R)`` lidar ranges: every ray of every drone against the obstacles ``(ox, oy, or2)``
    and the other active drones (radius**2 ``rd2``; inactive drones are never hit), then the zone
    walls (``half`` = W/2, H/2) and the range ``max_range``. ``dx, dy``: ``(n, R)`` directions.
    A drone inside a circle reads 0 on every ray (then the walls and range still clip it).
    A circle with ``r**2 = -inf`` (padding) is never hit."""
    out = np.empty(dx.shape)
    _lidar_world(pos, active, ox, oy, or2, rd2, dx, dy, half[0], half[1], max_range, out)
    return out


@njit(cache=True)
def lidar_batch(worlds, pos, active, ox, oy, or2, rd2, dx, dy, half, max_range, out):
    """`lidar_dense` of each world ``b`` in ``worlds``: ``pos (B, n, 2)``, ``active (B, n)``,
    obstacles ``(B, M)`` (padded with ``r**2 = -inf``), ``dx, dy (B, n, R)``, ``half (B, 2)``,
    into ``out (B, n, R)`` (other worlds' rows are left alone)."""
    for b in worlds:
        _lidar_world(
            pos[b], active[b], ox[b], oy[b], or2[b], rd2, dx[b], dy[b],
            half[b, 0], half[b, 1], max_range, out[b],
        )  # fmt: skip


@njit(cache=True)
def _cover_world(
    pos, yaw, active, ox, oy, or2, snap, sub_mx, sub_my, origin,
    offsets, ray_tab, dist_tab, ray_dx, ray_dy, done, seen, free, fresh,
):  # fmt: skip
    """One world's `coverage_dense`, its grid at flat ``origin`` of ``done`` / ``seen``."""
    sub_scale, org_scale, yaw_scale = snap[0], snap[8], snap[4]
    q, n_yaw, stride = int(snap[1]), int(snap[5]), int(snap[6])
    P = offsets.shape[1]
    n_new = 0
    for i in range(pos.shape[0]):
        if not active[i]:
            continue
        sx = int(pos[i, 0] * sub_scale)
        sy = int(pos[i, 1] * sub_scale)
        sx = min(max(sx, 0), sub_mx)
        sy = min(max(sy, 0), sub_my)
        yb = int(np.rint(yaw[i] * yaw_scale)) % n_yaw
        variant = (sx % q) + (sy % q) * q + yb * (q * q)
        base = (sx // q) + (sy // q) * stride + origin
        any_fresh = False
        for p in range(P):
            f = not done[offsets[variant, p] + base]
            fresh[p] = f
            any_fresh |= f
        if not any_fresh:
            continue
        free[:] = _INF
        ux, uy = (sx + 0.5) * org_scale, (sy + 0.5) * org_scale
        if _ray_min(ux, uy, ox, oy, or2, -1, ray_dx[yb], ray_dy[yb], free):
            free[:] = 0.0
        for p in range(P):
            if fresh[p] and dist_tab[variant, p] <= free[ray_tab[variant, p]]:
                c = offsets[variant, p] + base
                if not done[c]:
                    done[c] = True
                    seen[c] = True
                    n_new += 1
    return n_new


@njit(cache=True)
def coverage_dense(
    pos, yaw, active, ox, oy, or2, snap, offsets, ray_tab, dist_tab, ray_dx, ray_dy, done, seen
):
    """Mark the free cells the active drones' cameras see (`swarmzoo.envs.coverage.CoverageGrid`
    stencils, occluded by the circles ``(ox, oy, or2)``); returns how many are new.

    ``snap`` = (q / cell, q, max sub-cell x, max sub-cell y, n_yaw / 2 pi, n_yaw, stride,
    flat origin, cell / q) as floats: `CoverageGrid.snap`'s constants. ``offsets, ray_tab,
    dist_tab``: the stencils' flat cell offsets, camera ray and distance per variant;
    ``ray_dx, ray_dy``: ``(n_yaw, J)`` camera rays per heading bin; ``done, seen``: the padded
    grid's flat flags, updated in place. The camera's free length along each ray is the nearest
    circle hit in front (`_ray_min`, as for the lidar), 0 on every ray from inside a circle; a
    cell is seen when it is not done and its centre is no farther than its ray's free length. Drones are marked one after the other: the set of cells marked is the
    same as marking them all at once."""
    free = np.empty(ray_dx.shape[1])
    fresh = np.empty(offsets.shape[1], dtype=np.bool_)
    return _cover_world(
        pos, yaw, active, ox, oy, or2, snap, int(snap[2]), int(snap[3]), int(snap[7]),
        offsets, ray_tab, dist_tab, ray_dx, ray_dy, done, seen, free, fresh,
    )  # fmt: skip


@njit(cache=True)
def coverage_batch(
    local, worlds, pos, yaw, active, ox, oy, or2, snap, sub_max, block,
    offsets, ray_tab, dist_tab, ray_dx, ray_dy, done, seen, n_new,
):  # fmt: skip
    """`coverage_dense` of world ``worlds[t]`` for the drones of row ``local[t]`` of the
    ``(b, n, ...)`` poses: its ``(B, M)`` padded obstacles row, its ``sub_max`` row and its grid
    the block ``[w * block, (w + 1) * block)`` of the flat ``done`` / ``seen``; adds each
    world's count of newly seen cells to ``n_new[w]``."""
    free = np.empty(ray_dx.shape[1])
    fresh = np.empty(offsets.shape[1], dtype=np.bool_)
    origin0 = int(snap[7])
    for t in range(worlds.shape[0]):
        j, b = local[t], worlds[t]
        n_new[b] += _cover_world(
            pos[j], yaw[j], active[j], ox[b], oy[b], or2[b], snap,
            sub_max[b, 0], sub_max[b, 1], origin0 + b * block,
            offsets, ray_tab, dist_tab, ray_dx, ray_dy, done, seen, free, fresh,
        )  # fmt: skip


@njit(cache=True)
def nearest_teammates_dense(pos3, active, m):
    """``(n, m, 4)`` rows ``dx, dy, dz, valid`` of each drone's ``m`` nearest other active
    drones by 3D distance (ties: lower index first, as a stable argsort), zero rows past the
    active teammates. The dense path of `swarmzoo.envs.sensors.SensorSuite.nearest_teammates`:
    ``d2 = (dx*dx + dy*dy) + dz*dz``, inactive drones and the drone itself at ``inf``; the
    offset of a missing teammate is multiplied by 0, as numpy's ``rel * valid`` does."""
    out = np.zeros((pos3.shape[0], m, 4))
    _mates_world(pos3, active, m, out)
    return out


@njit(cache=True)
def nearest_teammates_batch(pos3, active, m):
    """`nearest_teammates_dense` of every world: ``pos3 (B, n, 3)`` -> ``(B, n, m, 4)``."""
    out = np.zeros((pos3.shape[0], pos3.shape[1], m, 4))
    for b in range(pos3.shape[0]):
        _mates_world(pos3[b], active[b], m, out[b])
    return out


@njit(cache=True)
def _mates_world(pos3, active, m, out):
    """One world's `nearest_teammates_dense` into ``out`` (zeros)."""
    n = pos3.shape[0]
    if n <= 1 or m == 0:
        return
    k = min(m, n - 1)
    d2 = np.empty(n)
    picked = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        for j in range(n):
            if j == i or not active[j]:
                d2[j] = _INF
            else:
                ex = pos3[j, 0] - pos3[i, 0]
                ey = pos3[j, 1] - pos3[i, 1]
                ez = pos3[j, 2] - pos3[i, 2]
                s = ex * ex
                s += ey * ey
                s += ez * ez
                d2[j] = s
        picked[:] = False
        for slot in range(k):
            best = -1
            for j in range(n):
                if picked[j]:
                    continue
                if best < 0 or d2[j] < d2[best]:
                    best = j
            picked[best] = True
            w = 1.0 if d2[best] < _INF else 0.0
            for c in range(3):
                out[i, slot, c] = (pos3[best, c] - pos3[i, c]) * w
            out[i, slot, 3] = w
