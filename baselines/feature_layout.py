"""`FeatureLayout`: named slices of a learned policy's flat feature vector.

The learned policies' inputs (`swarmzoo.baselines.learned_features`,
`swarmzoo.baselines.learned_reassign`) are read and written by field name through a layout, as
env observations are through `swarmzoo.envs.observation_layout.ObsLayout`. The order and sizes
of the fields are the shipped checkpoints' contract: never reorder them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class FeatureLayout:
    """Consecutive named fields ``(name, size)`` of a flat feature vector."""

    def __init__(self, fields: Sequence[tuple[str, int]]) -> None:
        self.slices: dict[str, slice] = {}
        start = 0
        for name, n in fields:
            if name in self.slices or n < 0:
                raise ValueError(f"FeatureLayout: field {name!r} repeated or of size {n} < 0")
            self.slices[name] = slice(start, start + int(n))
            start += int(n)
        self.size = start

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.slices)

    def __getitem__(self, name: str) -> slice:
        try:
            return self.slices[name]
        except KeyError:
            raise KeyError(f"unknown feature {name!r}; features are {self.names}") from None

    def index(self, name: str) -> int:
        """Position of the first (for a size-1 field: the only) element of ``name``."""
        return self[name].start

    def get(self, f: np.ndarray, name: str) -> np.ndarray:
        """The field ``name`` of a feature vector (works on ``(..., size)`` batches)."""
        return f[..., self[name]]
