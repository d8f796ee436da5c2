"""The coverage grid: which free cells of the zone some drone's camera has seen.

The camera sees a horizontal sector (half-angle ``hfov/2``, radius ``range``), cut short by
obstacles. Testing every cell against every sector each step would be slow, so the sector is a
precomputed *stencil*: for each of ``n_yaw`` heading bins and ``q x q`` sub-cell drone positions,
the list of cell offsets whose centres lie in the sector, with each cell's distance and the camera
ray (of ``J`` rays across the field of view) that passes closest to it. Per step a drone's pose is
snapped to its bin (heading within ``pi / n_yaw``, position within ``cell / (2 q)`` per axis), its
``J`` camera rays are cast against the obstacles (by the caller, see `SensorSuite`), and a cell is
marked when its distance is within its ray's free length, so cells behind an obstacle stay unseen.
Walls need no test: the grid has a border wider than the range that never counts.

Accuracy relative to the exact sector over cell centres seen from the true pose (checked in
tests/test_env_sensors.py): every marked cell's centre is within ``range + cell`` of the drone and
outside the field of view by at most one cell's angle; at least 95% (typically 98-100%) of the
reference cells are marked. The differences are boundary cells, from the pose snap (heading
``pi / n_yaw`` = 1.4°, position ``cell / (2 q)`` = 3 cm per axis by default) and the ray spacing.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from swarmzoo.envs.geometry import wrap_angle
from swarmzoo.envs.sensor_kernels import coverage_dense

# A function (origins (n, 2), yaw_bins (n,)) -> None when no obstacle is near any of the drones,
# else (rows, free_len): drones with an obstacle near (None = all) and their rays' free lengths.
Occlusion = Callable[[np.ndarray, np.ndarray], "tuple[np.ndarray | None, np.ndarray] | None"]


def grid_shape(zone_size: tuple[float, float], cell_size: float) -> tuple[int, int]:
    """``(ny, nx)`` cells covering ``[0, W] x [0, H]`` (the last row/column may stick out)."""
    w, h = zone_size
    return math.ceil(h / cell_size - 1e-9), math.ceil(w / cell_size - 1e-9)


def free_cells(
    zone_size: tuple[float, float], obstacles: np.ndarray, cell_size: float
) -> np.ndarray:
    """``(ny, nx)`` bool: True where the cell centre lies outside every obstacle circle."""
    ny, nx = grid_shape(zone_size, cell_size)
    free = np.ones((ny, nx), dtype=bool)
    for x, y, r in np.asarray(obstacles, dtype=np.float64).reshape(-1, 3):
        # Only the cells of the obstacle's bounding box can have their centre inside it.
        ix0, ix1 = max(int((x - r) / cell_size), 0), min(int((x + r) / cell_size) + 1, nx)
        iy0, iy1 = max(int((y - r) / cell_size), 0), min(int((y + r) / cell_size) + 1, ny)
        if ix0 >= ix1 or iy0 >= iy1:
            continue
        cx = (np.arange(ix0, ix1) + 0.5) * cell_size - x
        cy = (np.arange(iy0, iy1) + 0.5) * cell_size - y
        free[iy0:iy1, ix0:ix1] &= cy[:, None] ** 2 + cx[None, :] ** 2 > r * r
    return free


@functools.lru_cache(maxsize=8)
def sector_stencils(
    hfov: float, view_range: float, cell_size: float, n_rays: int, n_yaw: int, q: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(dy, dx, ray, dist)``, each ``(n_yaw * q * q, P)``, of the sector's cells per pose variant.

    Variant ``(b * q + qy) * q + qx``: heading ``b * 2 pi / n_yaw``, drone at the sub-cell point
    ``((qx + 0.5) / q, (qy + 0.5) / q)`` of its cell. ``dy, dx``: cell offsets from the drone's
    cell; ``ray``: index of the camera ray nearest to the cell centre; ``dist``: centre distance
    in metres. Variants with fewer than ``P`` cells repeat their first cell (harmless duplicates).
    """
    rc = math.ceil(view_range / cell_size) + 1
    off = np.arange(-rc, rc + 1)
    ody, odx = (a.ravel() for a in np.meshgrid(off, off, indexing="ij"))
    sub = (np.arange(q) + 0.5) / q
    ray_step = hfov / (n_rays - 1)
    yaws = 2.0 * np.pi * np.arange(n_yaw) / n_yaw
    # (n_yaw, q, q, C) centre offsets in cells relative to the drone
    ry = ((ody[None, :] + 0.5) - sub[:, None])[:, None, :]  # (q, 1, C): varies with qy
    rx = ((odx[None, :] + 0.5) - sub[:, None])[None, :, :]  # (1, q, C): varies with qx
    dist = np.broadcast_to(np.hypot(rx, ry)[None], (n_yaw, q, q, len(ody)))
    rel = np.arctan2(ry, rx)[None] - yaws[:, None, None, None]
    rel = wrap_angle(rel)
    inside = (dist * cell_size <= view_range) & (np.abs(rel) <= hfov / 2.0)
    inside = inside.reshape(n_yaw * q * q, -1)
    dist = dist.reshape(inside.shape)
    ray = np.clip(np.rint((rel.reshape(inside.shape) + hfov / 2.0) / ray_step), 0, n_rays - 1)
    count = inside.sum(axis=1)
    width = int(count.max())
    sel = np.argsort(~inside, axis=1, kind="stable")[:, :width]  # the sector's cells first
    sel = np.where(np.arange(width)[None, :] < count[:, None], sel, sel[:, :1])
    rows = np.arange(len(sel))[:, None]
    out = (ody[sel], odx[sel], ray[rows, sel].astype(np.intp), dist[rows, sel] * cell_size)
    for a in out:
        a.setflags(write=False)
    return out


@functools.lru_cache(maxsize=8)
def flat_offsets(stencil_key: tuple, stride: int) -> np.ndarray:
    """Stencil cell offsets as flat indices into a padded grid with ``stride`` columns."""
    sdy, sdx, _, _ = sector_stencils(*stencil_key)
    off = sdy * stride + sdx
    off.setflags(write=False)
    return off


def snap_poses(
    pos: np.ndarray,
    yaw: np.ndarray,
    q: int,
    cell_size: float,
    n_yaw: int,
    sub_max: np.ndarray,
    sub_weights: np.ndarray,
    cell_weights: np.ndarray,
    origin: int | np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Snap poses to stencil variants (see `CoverageGrid.snap`): ``(sub-cell index (n, 2),
    yaw_bin (n,), variant (n,), base flat index (n,))``. ``sub_max``: the largest sub-cell
    index per axis (``(2,)`` or one row per pose); ``sub_weights``: ``(1, q)``;
    ``cell_weights``: ``(1, stride)``;
    ``origin``: the flat index of cell (0, 0) (per pose for a batch of grids)."""
    sub = (pos * (q / cell_size)).astype(np.intp)  # sub-cell grid index
    np.maximum(sub, 0, out=sub)
    np.minimum(sub, sub_max, out=sub)
    cell = sub // q
    yb = np.rint(yaw * (n_yaw / (2.0 * np.pi))).astype(np.intp)
    yb %= n_yaw
    variant = (sub % q) @ sub_weights
    variant += yb * (q * q)
    base = cell @ cell_weights
    base += origin
    return sub, yb, variant, base


class CoverageGrid:
    """Seen/free cells of the zone, updated from drone poses through sector stencils."""

    def __init__(
        self,
        zone_size: tuple[float, float],
        obstacles: np.ndarray,
        hfov: float,
        view_range: float,
        cell_size: float = 0.25,
        ray_gap_cells: float = 0.5,
        n_yaw: int = 128,
        q: int = 4,
    ) -> None:
        self.zone_size = (float(zone_size[0]), float(zone_size[1]))
        self.cell_size = float(cell_size)
        self.view_range = float(view_range)
        self.hfov = float(hfov)
        ny, nx = grid_shape(self.zone_size, self.cell_size)
        self.shape = (ny, nx)
        self.free_mask = free_cells(self.zone_size, obstacles, self.cell_size)
        self.free_mask.setflags(write=False)
        self.n_free = int(self.free_mask.sum())
        # Camera rays: adjacent rays at most `ray_gap_cells` cells apart at full range.
        self.n_rays = max(2, math.ceil(hfov * view_range / (ray_gap_cells * cell_size)) + 1)
        self.ray_start = -hfov / 2.0
        self.ray_step = hfov / (self.n_rays - 1)
        self.n_yaw, self.q = int(n_yaw), int(q)
        # The `sector_stencils` arguments; per stencil cell and pose variant, the camera ray
        # nearest to it and its distance (m).
        key = (self.hfov, self.view_range, self.cell_size, self.n_rays, self.n_yaw, self.q)
        self.stencil_key = key
        _, _, self.stencil_ray, self.stencil_dist = sector_stencils(*key)
        # Padded grid: a border of `pad` cells that is always "done" stands in for the walls.
        self.pad = math.ceil(view_range / cell_size) + 3
        self._stride = nx + 2 * self.pad
        self._offsets = flat_offsets(key, self._stride)
        p = self.pad
        self._seen = np.zeros((ny + 2 * p, nx + 2 * p), dtype=bool)
        self._done_init = np.ones_like(self._seen)
        self._done_init[p:-p, p:-p] = ~self.free_mask
        self._done = self._done_init.copy()
        self._seen_flat = self._seen.reshape(-1)
        self._done_flat = self._done.reshape(-1)
        self.n_seen = 0
        yaw_bins = 2.0 * np.pi * np.arange(self.n_yaw) / self.n_yaw
        angles = (
            yaw_bins[:, None] + (self.ray_start + self.ray_step * np.arange(self.n_rays))[None, :]
        )
        self.ray_dx = np.cos(angles)  # (n_yaw, J) camera ray directions per heading bin
        self.ray_dy = np.sin(angles)
        self.yaw_bins = yaw_bins
        self._sub_max = np.array([nx * self.q - 1, ny * self.q - 1])
        self._sub_weights = np.array([1, self.q], dtype=np.intp)
        self._cell_weights = np.array([1, self._stride], dtype=np.intp)
        # `snap`'s constants as the compiled kernels take them (`sensor_kernels.coverage_dense`).
        self.snap_consts = np.array(
            [
                self.q / self.cell_size,
                self.q,
                nx * self.q - 1,
                ny * self.q - 1,
                self.n_yaw / (2.0 * np.pi),
                self.n_yaw,
                self._stride,
                self.pad * (self._stride + 1),
                self.cell_size / self.q,
            ]
        )

    @property
    def coverage(self) -> np.ndarray:
        """``(ny, nx)`` bool view of the seen cells (always a subset of ``free_mask``)."""
        p = self.pad
        return self._seen[p:-p, p:-p]

    @property
    def fraction(self) -> float:
        return self.n_seen / self.n_free if self.n_free else 1.0

    def reset(self) -> None:
        self._seen[...] = False
        np.copyto(self._done, self._done_init)
        self.n_seen = 0

    def snap(
        self, pos: np.ndarray, yaw: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Snap poses to stencil variants: ``(sub-cell index (n, 2), yaw_bin (n,), variant, base flat index)``.

        A position outside the zone snaps to the nearest sub-cell inside it.
        """
        return snap_poses(
            pos,
            yaw,
            self.q,
            self.cell_size,
            self.n_yaw,
            self._sub_max,
            self._sub_weights,
            self._cell_weights,
            self.pad * (self._stride + 1),
        )

    def update(self, pos: np.ndarray, yaw: np.ndarray, occlusion: Occlusion | None = None) -> int:
        """Mark the free cells seen from ``pos`` ``(n, 2)`` / ``yaw`` ``(n,)`` (active drones only).

        ``occlusion(origins, yaw_bins)`` returns None (nothing near any camera) or ``(rows,
        free_len)``: the drones that have an obstacle near (``rows``, None = all) and the free
        length of each of their camera rays (``(len(rows), J)``). Returns the number of newly seen
        free cells.
        """
        n = len(pos)
        if n == 0:
            return 0
        sub, yb, variant, base = self.snap(pos, yaw)
        flat = self._offsets[variant]
        flat += base[:, None]
        fresh = ~self._done_flat[flat]
        if not np.logical_or.reduce(fresh, axis=None):
            return 0  # every cell in view is already seen (or blocked): no need to cast rays
        # Rays start at the snapped point the stencil was computed from.
        occ = (
            occlusion((sub + 0.5) * (self.cell_size / self.q), yb)
            if occlusion is not None
            else None
        )
        if occ is not None:
            rows, free_len = occ
            if rows is None:
                fresh &= self._visible(variant, free_len)
            else:
                fresh[rows] &= self._visible(variant[rows], free_len)
        new = flat[fresh]
        if new.size == 0:
            return 0
        self._done_flat[new] = True
        self._seen_flat[new] = True
        if self._seen_flat.size > max(65536, 64 * new.size):
            n_new = np.unique(new).size  # big grid, few cells: hashing them beats counting the grid
        else:
            n_new = int(np.count_nonzero(self._seen_flat)) - self.n_seen
        self.n_seen += n_new
        return int(n_new)

    def update_dense(self, pos: np.ndarray, yaw: np.ndarray, active: np.ndarray, circles) -> int:
        """`update` for every drone of ``pos`` ``(n, 2)`` with ``active`` set, every camera ray
        occluded by every circle of ``circles`` (a `swarmzoo.envs.lidar.CircleIndex`): the same
        cells as `update` with the dense occlusion of `swarmzoo.envs.sensors.SensorSuite`, in
        one compiled loop (`swarmzoo.envs.sensor_kernels.coverage_dense`). Returns the number
        of newly seen free cells."""
        n_new = coverage_dense(
            pos,
            yaw,
            active,
            circles.x,
            circles.y,
            circles.r2,
            self.snap_consts,
            self._offsets,
            self.stencil_ray,
            self.stencil_dist,
            self.ray_dx,
            self.ray_dy,
            self._done_flat,
            self._seen_flat,
        )
        self.n_seen += n_new
        return n_new

    def _visible(self, variant: np.ndarray, free_len: np.ndarray) -> np.ndarray:
        """``(r, P)`` bool: stencil cell closer than the free length of its camera ray."""
        ray = self.stencil_ray[variant]
        ray += (np.arange(len(variant)) * self.n_rays)[:, None]
        return self.stencil_dist[variant] <= free_len.reshape(-1)[ray]
