"""Validation helpers of the env's config dataclasses: each failure is a ValueError that names
the field and says what is allowed."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np
from swarmzoo.envs.brief import CameraModel


def check(cond: bool, field_name: str, msg: str) -> None:
    if not cond:
        raise ValueError(f"{field_name}: {msg}")


def finite(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


def plain_numbers(obj: Any) -> None:
    """Turn numpy integer/float scalars in ``obj``'s fields into Python ``int``/``float``.

    A sweep such as ``for n in np.arange(2, 9): parallel_env(n_agents=n)`` then works, and no
    float32 scalar leaks into the float64 physics.
    """
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, np.integer):
            object.__setattr__(obj, f.name, int(v))
        elif isinstance(v, np.floating):
            object.__setattr__(obj, f.name, float(v))


def as_tuple(v: Any, field_name: str, expected: str) -> tuple:
    """``v`` as a tuple if it is a list/tuple/array, else ValueError "field: expected, got v"."""
    check(isinstance(v, (list, tuple, np.ndarray)), field_name, f"{expected}, got {v!r}")
    return tuple(v)


def check_camera(cam: CameraModel) -> None:
    """Field of view in (0, pi), positive resolution, marker size and pixel threshold."""
    for name in ("hfov_rad", "vfov_rad"):
        v = getattr(cam, name)
        check(finite(v) and 0 < v < math.pi, f"camera.{name}",
               f"must be an angle in (0, pi) rad, got {v!r}")
    for name in ("width_px", "height_px"):
        v = getattr(cam, name)
        check(isinstance(v, int) and not isinstance(v, bool) and v > 0, f"camera.{name}",
               f"must be an int > 0, got {v!r}")
    for name in ("marker_size_m", "min_marker_px"):
        v = getattr(cam, name)
        check(finite(v) and v > 0, f"camera.{name}", f"must be a number > 0, got {v!r}")


def build(cls: type, d: Mapping[str, Any], prefix: str) -> Any:
    allowed = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = [k for k in d if k not in allowed]
    check(not unknown, f"{prefix}{cls.__name__}",
           f"unknown keys {unknown}; allowed keys: {allowed}")
    try:
        return cls(**d)
    except TypeError as e:
        raise ValueError(f"{prefix}{cls.__name__}: {e}") from None
