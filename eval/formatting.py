"""Formatting shared by the eval reports: intervals as text, results as standard JSON."""

from __future__ import annotations

import math
from typing import Any


def fmt_iv(iv: dict[str, Any] | None, fmt: str = "{:.1f}") -> str:
    """``"est [lo, hi]"`` of an interval dict (``estimate``, ``lo``, ``hi``, ``n``); only the
    estimate when a bound is None; ``"n/a"`` without an estimate or samples."""
    if not iv or iv.get("estimate") is None or not iv.get("n"):
        return "n/a"
    lo = iv.get("lo")
    hi = iv.get("hi")
    est = fmt.format(iv["estimate"])
    if lo is None or hi is None:
        return est
    return f"{est} [{fmt.format(lo)}, {fmt.format(hi)}]"


def json_safe(x: Any) -> Any:
    """NaN/inf -> None, recursively (standard JSON)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x
