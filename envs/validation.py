"""Validation helpers of the env's config dataclasses and actions: each failure is a ValueError
(or TypeError for a wrong kind of object) that names the field and says what is allowed.

Messages quote offending values through `short`, which bounds them to `MAX_VALUE_CHARS`
characters (a hostile 10 MB string or a 100,000-deep list never ends up in an exception), and
`check` bounds a whole message to `MAX_MESSAGE_CHARS`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import reprlib
from collections.abc import Mapping
from typing import Any

import numpy as np
from swarmzoo.envs.brief import CameraModel

#: Longest quoted value in an error message (characters).
MAX_VALUE_CHARS = 200
#: Longest error message (characters).
MAX_MESSAGE_CHARS = 1000

# Camera limits: a detection range beyond this (m) is not a camera of this benchmark, and it
# sizes the coverage stencils (see swarmzoo.envs.config_limits.MAX_STENCIL_RATIO).
MAX_CAMERA_PX = 16384
MAX_MARKER_SIZE_M = 2.0
MAX_DETECTION_RANGE_M = 50.0

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = MAX_VALUE_CHARS
_REPR.maxother = MAX_VALUE_CHARS
_REPR.maxlong = 40
for _k in ("maxlist", "maxtuple", "maxdict", "maxset", "maxfrozenset", "maxdeque", "maxarray"):
    setattr(_REPR, _k, 8)


def short(v: Any, limit: int = MAX_VALUE_CHARS) -> str:
    """``repr(v)`` bounded to ``limit`` characters, safe on deep, huge or hostile objects."""
    try:
        if isinstance(v, np.ndarray):
            text = (
                f"array(shape={v.shape}, dtype={v.dtype})"
                if v.size > 16
                else np.array2string(v, threshold=16, max_line_width=limit)
            )
        else:
            text = _REPR.repr(v)
    except Exception:  # noqa: BLE001 - a __repr__ that raises or recurses
        text = f"<{type(v).__name__} object>"
    if len(text) > limit:
        text = text[: limit - 20] + f"... ({len(text)} chars)"
    return text


def did_you_mean(names: Any, allowed: Any) -> str:
    """`` (did you mean 'x'?)`` for the first of ``names`` with a close match in ``allowed``
    (difflib), else ``""``."""
    import difflib

    pool = [str(a) for a in allowed]
    for name in names if isinstance(names, (list, tuple)) else [names]:
        close = difflib.get_close_matches(str(name), pool, n=1)
        if close:
            return f" (did you mean {close[0]!r}?)"
    return ""


def clip(text: str, limit: int = MAX_VALUE_CHARS) -> str:
    """Plain ``text`` cut to ``limit`` characters (for messages of wrapped exceptions)."""
    text = str(text)
    return text if len(text) <= limit else text[: limit - 20] + f"... ({len(text)} chars)"


def check(cond: bool, field_name: str, msg: str) -> None:
    if not cond:
        text = f"{field_name}: {msg}"
        if len(text) > MAX_MESSAGE_CHARS:
            text = text[: MAX_MESSAGE_CHARS - 30] + f"... ({len(text)} chars)"
        raise ValueError(text)


def finite(x: Any) -> bool:
    """A real number (not bool) that is finite as a float (a 400-digit int is not)."""
    if not isinstance(x, numbers.Real) or isinstance(x, (bool, np.bool_)):
        return False
    try:
        return math.isfinite(x)
    except (OverflowError, TypeError, ValueError):
        return False


def finite_and(v: Any, cond: Any) -> bool:
    """``v`` is a finite real number and ``cond(v)`` holds."""
    return finite(v) and bool(cond(v))


def is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def check_int(v: Any, name: str, lo: int, hi: int) -> None:
    """``v`` is a plain int in ``[lo, hi]`` (ValueError naming ``name`` otherwise)."""
    check(is_int(v), name, f"must be an int, got {short(v)}")
    check(lo <= v <= hi, name, f"must be in [{lo}, {hi}], got {short(v)}")


def check_real(v: Any, name: str, lo: float, hi: float, lo_open: bool = True) -> None:
    """``v`` is a finite number in ``(lo, hi]`` (or ``[lo, hi]`` with ``lo_open=False``)."""
    ok = finite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    interval = f"{'(' if lo_open else '['}{lo}, {hi}]"
    check(ok, name, f"must be a finite number in {interval}, got {short(v)}")


def one_of(v: Any, name: str, allowed: tuple[str, ...]) -> None:
    check(isinstance(v, str) and v in allowed, name, f"{short(v)} is not one of {allowed}")


def plain_numbers(obj: Any) -> None:
    """Turn numpy integer/float scalars (and other `numbers.Real` such as ``Fraction``) in
    ``obj``'s fields into Python ``int``/``float``.

    A sweep such as ``for n in np.arange(2, 9): parallel_env(n_agents=n)`` then works, and no
    float32 scalar leaks into the float64 physics.
    """
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, (bool, np.bool_)) or type(v) in (int, float):
            continue
        if isinstance(v, np.integer):
            object.__setattr__(obj, f.name, int(v))
        elif isinstance(v, np.floating):
            object.__setattr__(obj, f.name, float(v))
        elif isinstance(v, numbers.Integral):
            object.__setattr__(obj, f.name, int(v))
        elif isinstance(v, numbers.Real):
            try:
                object.__setattr__(obj, f.name, float(v))
            except (OverflowError, TypeError, ValueError):
                pass  # left as is: `finite` refuses it with the field's name


def as_tuple(v: Any, field_name: str, expected: str, max_len: int | None = None) -> tuple:
    """``v`` as a tuple if it is a list/tuple/array, else ValueError "field: expected, got v"."""
    check(isinstance(v, (list, tuple, np.ndarray)), field_name, f"{expected}, got {short(v)}")
    if max_len is not None:
        check(len(v) <= max_len, field_name, f"{expected}; at most {max_len} entries, got {len(v)}")
    return tuple(v)


def check_camera(cam: CameraModel) -> None:
    """Field of view in (0, pi), resolution, marker size and pixel threshold, all bounded, and
    the derived detection range at most `MAX_DETECTION_RANGE_M`."""
    for name in ("hfov_rad", "vfov_rad"):
        v = getattr(cam, name)
        check(
            finite(v) and 0 < v < math.pi,
            f"camera.{name}",
            f"must be an angle in (0, pi) rad, got {short(v)}",
        )
    for name in ("width_px", "height_px"):
        check_int(getattr(cam, name), f"camera.{name}", 1, MAX_CAMERA_PX)
    check_real(cam.marker_size_m, "camera.marker_size_m", 0.0, MAX_MARKER_SIZE_M)
    check_real(cam.min_marker_px, "camera.min_marker_px", 0.0, float(MAX_CAMERA_PX))
    # Options of the camera model that may be absent in older versions of CameraModel.
    noise = getattr(cam, "position_noise_px", 0.0)
    check(
        finite(noise) and 0 <= noise <= MAX_CAMERA_PX,
        "camera.position_noise_px",
        f"must be a finite number in [0, {MAX_CAMERA_PX}], got {short(noise)}",
    )
    sure = getattr(cam, "sure_marker_px", None)
    if sure is not None:
        check(
            finite(sure) and sure <= MAX_CAMERA_PX,
            "camera.sure_marker_px",
            f"must be None or a number <= {MAX_CAMERA_PX}, got {short(sure)}",
        )
    rng = cam.detection_range_m
    check(
        finite(rng) and 0 < rng <= MAX_DETECTION_RANGE_M,
        "camera",
        f"detection range focal_px * marker_size_m / min_marker_px = {short(rng)} m; must be "
        f"in (0, {MAX_DETECTION_RANGE_M}] m (lower marker_size_m or raise min_marker_px)",
    )


def build(cls: type, d: Mapping[str, Any], prefix: str) -> Any:
    allowed = [f.name for f in dataclasses.fields(cls) if f.init]
    check(
        all(isinstance(k, str) for k in d),
        f"{prefix}{cls.__name__}",
        f"keys must be strings; allowed keys: {allowed}",
    )
    unknown = [k for k in d if k not in allowed]
    check(
        not unknown,
        f"{prefix}{cls.__name__}",
        f"unknown keys {short(unknown, 300)}; allowed keys: {allowed}",
    )
    try:
        return cls(**d)
    except TypeError as e:
        raise ValueError(f"{prefix}{cls.__name__}: {clip(str(e), 300)}") from None


# ---- actions -------------------------------------------------------------------------------

#: numpy dtype kinds accepted in actions: signed/unsigned integers and floats.
ACTION_KINDS = "iuf"


def action_vector(v: Any, agent: str, act_dim: int, names: str | None = None) -> np.ndarray:
    """One agent's action as a float64 ``(act_dim,)`` array, or an error naming the agent.

    Accepted: a numpy array (or an object with ``__array__``, e.g. a CPU tensor) of integer or
    float dtype, or a list/tuple of Python ``int``/``float`` or numpy integer/float scalars.
    Refused with ValueError: strings (also numeric ones like ``'0.5'``), bools and bool arrays,
    complex numbers, ``None`` and other objects, values too large for a float (``10**400``),
    a wrong shape. NaN/inf are reported by the caller.
    """
    if names is None:
        names = "[vx, vy, yaw_rate]" if act_dim == 3 else "[vx, vy, vz, yaw_rate]"
    allowed = (
        f"allowed: a ({act_dim},) = {names} numpy array of int/float dtype or a "
        f"list/tuple of {act_dim} real numbers"
    )
    where = f"actions[{short(agent, 60)}]"
    if isinstance(v, (list, tuple)):
        check(len(v) == act_dim, where, f"shape ({len(v)},), expected ({act_dim},) = {names}")
        out = np.empty(act_dim, dtype=np.float64)
        for i, x in enumerate(v):
            ok = isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
                x, (bool, np.bool_)
            )
            check(
                ok,
                where,
                f"not numeric: element {i} is {short(x, 60)} ({type(x).__name__}); {allowed}",
            )
            try:
                out[i] = float(x)
            except OverflowError:
                raise ValueError(
                    f"{where}: element {i} = {short(x, 60)} is too large for a "
                    f"float; actions lie in [-1, 1]"
                ) from None
        return out
    if not isinstance(v, np.ndarray):
        check(
            hasattr(v, "__array__") and not isinstance(v, (str, bytes, np.generic)),
            where,
            f"not numeric: {short(v, 60)} ({type(v).__name__}); {allowed}",
        )
        try:
            v = np.asarray(v)
        except Exception as exc:  # noqa: BLE001 - a foreign array type that cannot convert
            raise ValueError(
                f"{where}: not numeric: {type(v).__name__} does not convert to a "
                f"numpy array ({clip(str(exc), 100)}); {allowed}"
            ) from None
        check(isinstance(v, np.ndarray), where, f"not numeric: {allowed}")
    check(
        v.dtype.kind in ACTION_KINDS,
        where,
        f"not numeric: dtype {v.dtype} (kind {v.dtype.kind!r}); {allowed}",
    )
    check(v.shape == (act_dim,), where, f"shape {v.shape}, expected ({act_dim},) = {names}")
    return v.astype(np.float64)
