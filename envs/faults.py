"""Injected drone failures of ``B`` worlds: drawn at each reset, applied when their time comes.

A scenario's ``faults`` (`swarmzoo.envs.config.FaultSpec`) name a drone and a time, either fixed
or drawn from the world's reset generator (a time uniform in ``window_s``, a drone uniform among
the ``n``). `FaultSchedule.reset_world` draws them, in the order the scenario lists them, and
sorts them by time; `FaultSchedule.inject` fails, through `BatchWorld.fail`, every drone whose
time has come by the end of a step (a drone already out stays as it is).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from swarmzoo.envs.batch_world import BatchWorld
from swarmzoo.envs.config import FaultSpec


class FaultSchedule:
    """The pending failures ``(time_s, drone)`` of each of ``n_worlds`` worlds of ``n`` drones."""

    def __init__(self, specs: Sequence[FaultSpec], n_worlds: int, n: int) -> None:
        self.specs, self.n = tuple(specs), int(n)
        self.any = bool(self.specs)  # False: `inject` has nothing to do, ever
        self.pending: list[list[tuple[float, int]]] = [[] for _ in range(n_worlds)]
        self._next = np.full(n_worlds, np.inf)

    def reset_world(self, b: int, rng: np.random.Generator) -> None:
        """Draw world ``b``'s failures for a new episode from its generator ``rng``."""
        out = []
        for f in self.specs:
            t = f.time_s if f.time_s is not None else float(rng.uniform(*f.window_s))
            i = f.agent if f.agent is not None else int(rng.integers(self.n))
            out.append((t, i))
        q = self.pending[b] = sorted(out)
        self._next[b] = q[0][0] if q else np.inf

    def inject(self, world: BatchWorld, t: np.ndarray) -> np.ndarray | None:
        """Fail the drones of ``world`` whose fault time has come by the worlds' times ``t``
        ``(B,)``; returns the ``(B, n)`` newly failed drones, or None when none failed."""
        failed = None
        due = self._next <= t + 1e-9
        if np.count_nonzero(due):
            for b in np.flatnonzero(due).tolist():
                q = self.pending[b]
                while q and q[0][0] <= t[b] + 1e-9:
                    _, i = q.pop(0)
                    if world.fail(b, i):
                        if failed is None:
                            failed = np.zeros((world.B, world.n), dtype=bool)
                        failed[b, i] = True
                self._next[b] = q[0][0] if q else np.inf
        return failed
