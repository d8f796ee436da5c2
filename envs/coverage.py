"""The coverage grid: which free cells of the zone some drone's camera has seen.

The camera sees a horizontal sector (half-angle ``hfov/2``, radius ``range``) cut short by
obstacles. Instead of testing every cell against every sector, each drone casts ``J`` camera rays
across its field of view (adjacent rays at most ``ray_gap`` apart at full range), each ray's free
length comes from the shared ray-circle kernel, and the cells under precomputed sample points along
each ray (spacing at most ``sample_gap``) up to that length are marked with one fancy-index
assignment. Cells behind an obstacle are therefore never marked.

Accuracy, relative to the exact sector over cell centres: a marked cell's centre is within
``range + cell * sqrt(2) / 2`` of the drone and within one cell's angle of the sector's edge; a cell
whose centre is well inside the visible sector is always marked (see tests/test_env_sensors.py).
"""

from __future__ import annotations

import math

import numpy as np

from swarmzoo.envs.lidar import CircleIndex, ray_circle_distances, wall_distances


def grid_shape(zone_size: tuple[float, float], cell_size: float) -> tuple[int, int]:
    """``(ny, nx)`` cells covering ``[0, W] x [0, H]`` (the last row/column may stick out)."""
    w, h = zone_size
    return int(math.ceil(h / cell_size - 1e-9)), int(math.ceil(w / cell_size - 1e-9))


def free_cells(zone_size: tuple[float, float], obstacles: np.ndarray, cell_size: float) -> np.ndarray:
    """``(ny, nx)`` bool: True where the cell centre lies outside every obstacle circle."""
    ny, nx = grid_shape(zone_size, cell_size)
    free = np.ones((ny, nx), dtype=bool)
    for x, y, r in np.asarray(obstacles, dtype=np.float64).reshape(-1, 3):
        # Only the cells of the obstacle's bounding box can have their centre inside it.
        ix0 = max(int((x - r) / cell_size), 0)
        ix1 = min(int((x + r) / cell_size) + 1, nx)
        iy0 = max(int((y - r) / cell_size), 0)
        iy1 = min(int((y + r) / cell_size) + 1, ny)
        if ix0 >= ix1 or iy0 >= iy1:
            continue
        cx = (np.arange(ix0, ix1) + 0.5) * cell_size - x
        cy = (np.arange(iy0, iy1) + 0.5) * cell_size - y
        inside = cy[:, None] ** 2 + cx[None, :] ** 2 <= r * r
        free[iy0:iy1, ix0:ix1] &= ~inside
    return free


class CoverageGrid:
    """Seen/free cells of the zone, updated from drone poses by camera ray casting."""

    def __init__(
        self,
        zone_size: tuple[float, float],
        obstacles: CircleIndex,
        obstacle_array: np.ndarray,
        hfov: float,
        view_range: float,
        cell_size: float = 0.25,
        ray_gap_cells: float = 0.5,
        sample_gap_cells: float = 0.5,
    ) -> None:
        self.zone_size = (float(zone_size[0]), float(zone_size[1]))
        self.cell_size = float(cell_size)
        self.view_range = float(view_range)
        self._obstacles = obstacles
        ny, nx = grid_shape(self.zone_size, self.cell_size)
        self.shape = (ny, nx)
        self.free_mask = free_cells(self.zone_size, obstacle_array, self.cell_size)
        self.free_mask.setflags(write=False)
        self.n_free = int(self.free_mask.sum())
        # Padded flat grids with a one-cell border: a sample exactly on the far wall (x = W) lands
        # in the border instead of wrapping into the next row. `_done` is True where nothing new
        # can be seen: border, obstacle cells and already seen cells.
        self._stride = nx + 2
        self._seen_pad = np.zeros((ny + 2, nx + 2), dtype=bool)
        self._done_init = np.ones((ny + 2, nx + 2), dtype=bool)
        self._done_init[1:-1, 1:-1] = ~self.free_mask
        self._done = self._done_init.copy()
        self._seen_flat = self._seen_pad.reshape(-1)
        self._done_flat = self._done.reshape(-1)
        self.n_seen = 0
        # Camera rays across the field of view and sample distances (in cells) along each.
        gap = ray_gap_cells * self.cell_size
        n_rays = max(2, int(math.ceil(hfov * self.view_range / gap)) + 1)
        self.ray_angles = np.linspace(-hfov / 2.0, hfov / 2.0, n_rays)
        n_samples = max(2, int(math.ceil(self.view_range / (sample_gap_cells * self.cell_size))) + 1)
        self._samples = np.linspace(0.0, self.view_range / self.cell_size, n_samples)

    @property
    def coverage(self) -> np.ndarray:
        """``(ny, nx)`` bool view of the seen cells (always a subset of ``free_mask``)."""
        return self._seen_pad[1:-1, 1:-1]

    @property
    def fraction(self) -> float:
        return self.n_seen / self.n_free if self.n_free else 1.0

    def reset(self) -> None:
        self._seen_pad[...] = False
        self._done[...] = self._done_init
        self.n_seen = 0

    def update(self, pos: np.ndarray, yaw: np.ndarray) -> int:
        """Mark the free cells the cameras at ``pos`` (``(n, 2)``, active drones only) see now.

        Returns the number of newly seen free cells.
        """
        if len(pos) == 0:
            return 0
        w, h = self.zone_size
        pos = np.clip(pos, 0.0, (w, h))
        ang = yaw[:, None] + self.ray_angles[None, :]
        dx = np.cos(ang)
        dy = np.sin(ang)
        px = pos[:, 0:1]
        py = pos[:, 1:2]
        wx, wy, cc = self._obstacles.candidates(pos, self.view_range)
        free_len = ray_circle_distances(wx, wy, cc, dx, dy)
        np.minimum(free_len, wall_distances(px, py, dx, dy, w, h), out=free_len)
        np.minimum(free_len, self.view_range, out=free_len)
        free_len *= 1.0 / self.cell_size
        # Samples past a ray's free length collapse onto its end point (a cell the ray reaches).
        s = np.minimum(self._samples[None, None, :], free_len[:, :, None])
        fx = dx[:, :, None] * s
        fx += px[:, :, None] * (1.0 / self.cell_size) + 1.0
        fy = dy[:, :, None] * s
        fy += py[:, :, None] * (1.0 / self.cell_size) + 1.0
        flat = fy.astype(np.intp)
        flat *= self._stride
        flat += fx.astype(np.intp)
        flat = flat.reshape(-1)
        new = flat[~self._done_flat[flat]]
        if new.size == 0:
            return 0
        new = np.unique(new)
        self._done_flat[new] = True
        self._seen_flat[new] = True
        self.n_seen += new.size
        return int(new.size)
