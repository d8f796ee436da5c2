"""The coverage grids of ``B`` worlds in one flat array, updated for all drones at once.

Each world's padded grid (`swarmzoo.envs.coverage.CoverageGrid`: border cells that never count
stand in for the walls) is a block of one ``(B * S,)`` bool array, with the row stride of the
largest zone the scenario can draw, so one set of sector-stencil offsets serves every world.
Poses are snapped to stencil variants exactly as `CoverageGrid.snap` does, the cells in view that
are not seen yet are gathered for all drones in one call, camera rays are cast only for drones
that have such cells and an obstacle within camera reach (pairs, not every drone x every
obstacle), and the newly seen cells are counted per world without sorting (a stamp array: of the
duplicates of a cell, exactly one entry reads its own index back). The marked cells are those a
`CoverageGrid` of the same world marks from the same poses.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.envs.coverage import CoverageGrid, _flat_offsets, grid_shape, snap_poses


class BatchCoverage:
    """Seen/free cells of ``B`` worlds whose zones fit in ``max_zone``."""

    def __init__(
        self,
        n_worlds: int,
        hfov: float,
        view_range: float,
        cell_size: float,
        max_zone: tuple[float, float],
    ) -> None:
        ref = CoverageGrid(max_zone, np.zeros((0, 3)), hfov, view_range, cell_size)
        self.B = int(n_worlds)
        self.cell_size, self.q, self.n_yaw = ref.cell_size, ref.q, ref.n_yaw
        self.n_rays = ref.n_rays  # camera rays across the field of view
        self.pad = ref._pad
        self.max_shape = ref.shape
        ny, nx = ref.shape
        self.stride = nx + 2 * self.pad
        self.rows = ny + 2 * self.pad
        self.S = self.rows * self.stride
        key = (ref.hfov, ref.view_range, ref.cell_size, ref.n_rays, ref.n_yaw, ref.q)
        self._offsets = _flat_offsets(key, self.stride)
        self._ray, self._dist = ref._ray, ref._dist
        self.ray_dx, self.ray_dy = ref.ray_dx, ref.ray_dy
        self.yaw_bins, self.ray_start, self.ray_step = ref.yaw_bins, ref.ray_start, ref.ray_step
        self.seen = np.zeros(self.B * self.S, dtype=bool)
        self.done = np.ones(self.B * self.S, dtype=bool)
        self._stamp = np.zeros(self.B * self.S, dtype=np.int32)
        self.n_seen = np.zeros(self.B, dtype=np.int64)
        self.n_free = np.zeros(self.B, dtype=np.int64)
        self.n_free_safe = np.ones(self.B, dtype=np.int64)  # n_free, 1 where there is none
        self.any_empty = False
        self.shapes: list[tuple[int, int]] = [ref.shape] * self.B
        self._free: list[np.ndarray | None] = [None] * self.B
        self.sub_max = np.zeros((self.B, 2), dtype=np.intp)
        self._sub_weights = np.array([1, self.q], dtype=np.intp)
        self._cell_weights = np.array([1, self.stride], dtype=np.intp)
        self._origin = self.pad * (self.stride + 1)

    def block(self, a: np.ndarray, b: int) -> np.ndarray:
        """World ``b``'s padded ``(rows, stride)`` block of flat array ``a`` (a view)."""
        return a[b * self.S : (b + 1) * self.S].reshape(self.rows, self.stride)

    def set_world(self, b: int, zone: tuple[float, float], free_mask: np.ndarray) -> None:
        """World ``b`` gets a new zone / free mask; nothing is seen."""
        ny, nx = grid_shape(zone, self.cell_size)
        if ny > self.max_shape[0] or nx > self.max_shape[1]:
            raise ValueError(
                f"BatchCoverage: zone {zone} is larger than the batch's {self.max_shape}"
            )
        self.shapes[b] = (ny, nx)
        self._free[b] = free_mask
        self.sub_max[b] = (nx * self.q - 1, ny * self.q - 1)
        self.n_free[b] = int(np.count_nonzero(free_mask))
        self.n_free_safe[b] = max(int(self.n_free[b]), 1)
        self.any_empty = bool((self.n_free == 0).any())
        self.reset_world(b)

    def reset_world(self, b: int) -> None:
        """Clear world ``b``'s seen cells (start of an episode)."""
        p, (ny, nx) = self.pad, self.shapes[b]
        self.block(self.seen, b)[...] = False
        done = self.block(self.done, b)
        done[...] = True
        done[p : p + ny, p : p + nx] = ~self._free[b]
        self.n_seen[b] = 0

    def coverage(self, b: int) -> np.ndarray:
        """World ``b``'s ``(ny, nx)`` seen cells (a view; do not write)."""
        p, (ny, nx) = self.pad, self.shapes[b]
        return self.block(self.seen, b)[p : p + ny, p : p + nx]

    def fraction(self) -> np.ndarray:
        """``(B,)`` seen free cells / free cells (1 for a world without free cells)."""
        out = np.ones(self.B)
        ok = self.n_free > 0
        out[ok] = self.n_seen[ok] / self.n_free[ok]
        return out

    def update(self, world: np.ndarray, pos: np.ndarray, yaw: np.ndarray, occlusion) -> np.ndarray:
        """Mark the cells seen by drones ``(A,)`` of worlds ``world`` at ``pos`` ``(A, 2)``,
        ``yaw`` ``(A,)``; returns ``(B,)`` counts of newly seen free cells.

        ``occlusion(rows, origins, yaw_bins)`` gives ``(rows', free_len)``: the drones among
        ``rows`` with an obstacle in camera reach and the free length of their camera rays
        ``(len(rows'), n_rays)``, or None when there are none.
        """
        new_per_world = np.zeros(self.B, dtype=np.int64)
        if len(pos) == 0:
            return new_per_world
        q = self.q
        sub, yb, variant, base = snap_poses(
            pos,
            yaw,
            q,
            self.cell_size,
            self.n_yaw,
            self.sub_max[world],
            self._sub_weights,
            self._cell_weights,
            self._origin + world * self.S,
        )
        flat = self._offsets[variant]
        flat += base[:, None]
        fresh = ~self.done[flat]
        rows = np.flatnonzero(np.logical_or.reduce(fresh, axis=1))
        if rows.size == 0:
            return new_per_world
        origins = (sub[rows] + 0.5) * (self.cell_size / q)
        occ = occlusion(rows, origins, yb[rows])
        if occ is not None:
            orows, free_len = occ
            fresh[orows] &= self._visible(variant[orows], free_len)
        new = flat[fresh]
        if new.size == 0:
            return new_per_world
        self.done[new] = True
        self.seen[new] = True
        if self.B == 1 and self.S <= max(65536, 64 * new.size):  # one small grid: count it
            n_new = int(np.count_nonzero(self.seen)) - int(self.n_seen[0])
            self.n_seen[0] += n_new
            new_per_world[0] = n_new
            return new_per_world
        k = np.arange(new.size, dtype=np.int32)
        self._stamp[new] = k
        first = new[self._stamp[new] == k]  # one entry per distinct cell
        new_per_world = np.bincount(first // self.S, minlength=self.B)
        self.n_seen += new_per_world
        return new_per_world

    def _visible(self, variant: np.ndarray, free_len: np.ndarray) -> np.ndarray:
        """``(r, P)`` bool: stencil cell closer than the free length of its camera ray."""
        ray = self._ray[variant]
        ray += (np.arange(len(variant)) * self.n_rays)[:, None]
        return self._dist[variant] <= free_len.reshape(-1)[ray]


def max_zone_of(cfg) -> tuple[float, float]:
    """The largest zone a scenario can draw (its zone, or the ``random`` range's upper end)."""
    W, H = cfg.zone
    if cfg.random is not None:
        hi = float(cfg.random.zone_m[1])
        W, H = max(W, hi), max(H, hi)
    return (float(W), float(H))
