"""The coverage grids of ``B`` worlds in one flat array, updated for all drones at once.

Each world's padded grid (`swarmzoo.envs.coverage.CoverageGrid`: border cells that never count
stand in for the walls) is a block of one ``(B * S,)`` bool array, with the row stride of the
largest zone the scenario can draw, so one set of sector-stencil offsets serves every world.
`BatchCoverage.update` runs the compiled kernel of a one-world grid
(`swarmzoo.envs.sensor_kernels.coverage_batch`: snap each pose to its stencil variant as
`CoverageGrid.snap` does, cast the camera rays of a drone with unseen cells in view against its
world's obstacles, mark what they reach) world after world, so the marked cells are those a
`CoverageGrid` of the same world marks from the same poses.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.envs.coverage import CoverageGrid, flat_offsets, grid_shape
from swarmzoo.envs.sensor_kernels import coverage_batch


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
        self.pad = ref.pad
        self.max_shape = ref.shape
        ny, nx = ref.shape
        self.stride = nx + 2 * self.pad
        self.rows = ny + 2 * self.pad
        self.S = self.rows * self.stride
        self._offsets = flat_offsets(ref.stencil_key, self.stride)
        self._ray, self._dist = ref.stencil_ray, ref.stencil_dist
        self.ray_dx, self.ray_dy = ref.ray_dx, ref.ray_dy
        self.seen = np.zeros(self.B * self.S, dtype=bool)
        self.done = np.ones(self.B * self.S, dtype=bool)
        self.n_seen = np.zeros(self.B, dtype=np.int64)
        self.n_free = np.zeros(self.B, dtype=np.int64)
        self.n_free_safe = np.ones(self.B, dtype=np.int64)  # n_free, 1 where there is none
        self.any_empty = False
        self.shapes: list[tuple[int, int]] = [ref.shape] * self.B
        self._free: list[np.ndarray | None] = [None] * self.B
        self.sub_max = np.zeros((self.B, 2), dtype=np.intp)
        self._snap = ref.snap_consts  # its stride and origin are this batch's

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

    def update(
        self,
        local: np.ndarray,
        worlds: np.ndarray,
        pos: np.ndarray,
        yaw: np.ndarray,
        active: np.ndarray,
        obstacles: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> None:
        """Mark the cells seen by the active drones of row ``local[t]`` of ``pos`` ``(b, n, 2)``
        / ``yaw`` / ``active`` in world ``worlds[t]``'s grid, each camera ray occluded by that
        world's row of ``obstacles`` = ``(x, y, r**2)`` ``(B, M)`` (padded with ``r**2 = -inf``);
        adds the newly seen free cells to `n_seen`. One compiled loop
        (`swarmzoo.envs.sensor_kernels.coverage_batch`), the kernel a one-world
        `CoverageGrid` runs too."""
        if len(worlds) == 0:
            return
        ox, oy, or2 = obstacles
        coverage_batch(
            local, worlds, pos, yaw, active, ox, oy, or2, self._snap, self.sub_max, self.S,
            self._offsets, self._ray, self._dist, self.ray_dx, self.ray_dy,
            self.done, self.seen, self.n_seen,
        )  # fmt: skip
