"""Geometry helpers shared by the env and the planners: point-array validation and angle wrapping."""

from __future__ import annotations

import math

import numpy as np


def as_points(
    x: np.ndarray, name: str, expected: str = "(n, 2)", min_rows: int = 0, cols: int = 2
) -> np.ndarray:
    """``x`` as a float64 ``(n, cols)`` array; empty input is ``(0, cols)`` when ``min_rows``
    is 0. Any other shape, or fewer than ``min_rows`` rows, is a `ValueError`
    ``"{name}: shape ..., expected {expected}"``."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.size == 0 and min_rows == 0:
        return np.zeros((0, cols))
    if arr.ndim != 2 or arr.shape[1] != cols or len(arr) < min_rows:
        raise ValueError(f"{name}: shape {arr.shape}, expected {expected}")
    return arr


def as_obstacles(x: np.ndarray | None) -> np.ndarray:
    """``(M, 3)`` obstacle rows ``(x, y, r)`` (None or empty: none); a negative radius or a
    non-finite value is a `ValueError`."""
    obs = (
        np.zeros((0, 3))
        if x is None
        else as_points(x, "obstacles", "(M, 3) rows (x, y, r)", cols=3)
    )
    if np.any(obs[:, 2] < 0) or not np.all(np.isfinite(obs)):
        raise ValueError("obstacles: radii must be >= 0 and all values finite")
    return obs


def check_finite(names: str, *arrays: np.ndarray) -> None:
    """A `ValueError` ``"{names}: must be finite"`` unless every array is finite."""
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise ValueError(f"{names}: must be finite")


def wrap_angle(a):
    """Wrap an angle (a float or an array) to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
