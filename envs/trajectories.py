"""The flown paths of ``B`` worlds' drones, for snapshots and rendering (never for policies).

Each world keeps a float32 ``(rows, n, 2)`` buffer of the drones' xy positions, one row per step
from the episode's start (doubling when full), and for each drone the row count when it left the
episode (out, or the episode ended), so its path stops there. Without recording (the vector
env's default) nothing is stored but the row count, which the leave marks still read.
"""

from __future__ import annotations

import numpy as np


class Trajectories:
    """xy paths of ``n_worlds`` worlds of ``n`` drones (stored only when ``record``)."""

    def __init__(self, n_worlds: int, n: int, record: bool) -> None:
        self.n, self.record = int(n), bool(record)
        self.rows: list[np.ndarray] = [np.empty((0, n, 2), dtype=np.float32)] * n_worlds
        self.length = np.zeros(n_worlds, dtype=np.int64)  # rows so far, the start included
        self.end = np.full((n_worlds, n), -1)  # rows when the drone left; -1: still in

    def reset_world(self, b: int, pos: np.ndarray) -> None:
        """World ``b`` starts an episode with its drones at ``pos`` ``(n, 2)``."""
        self.end[b] = -1
        if self.record:
            self.rows[b] = np.empty((256, self.n, 2), dtype=np.float32)
            self.rows[b][0] = pos
        self.length[b] = 1

    def append(self, pos: np.ndarray) -> None:
        """One step's positions ``(B, n, 2)`` of every world."""
        if not self.record:
            self.length += 1
            return
        for b in range(len(self.rows)):
            tr, k = self.rows[b], self.length[b]
            if k == len(tr):
                tr = self.rows[b] = np.concatenate([tr, np.empty_like(tr)])
            tr[k] = pos[b]
        self.length += 1

    def leave(self, b: np.ndarray, i: np.ndarray) -> None:
        """Drones ``i`` of worlds ``b`` (index arrays) leave the episode: their paths end here."""
        self.end[b, i] = self.length[b]

    def paths(self, b: int) -> list[np.ndarray]:
        """World ``b``'s ``n`` paths, float64 ``(steps, 2)`` each, up to where each drone left."""
        k = int(self.length[b])
        end = np.where(self.end[b] < 0, k, self.end[b])
        traj = self.rows[b]
        return [traj[: min(end[i], len(traj)), i].astype(np.float64) for i in range(self.n)]
