"""The Global Mission Planner's knobs, `GmpParams`, checked when made (a bad value is a
``ValueError`` naming the field), and the choices some of them take.

The planning steps that read them are `swarmzoo.planners.gmp_plan`; the online part (dispatch,
re-planning, the message discipline) is `swarmzoo.planners.gmp`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: How the GMP decides which mission points get a 360° scan.
SCAN_SELECTIONS = ("all", "coverage")
#: Where step 1 draws its samples: "free" (default: not within r + clearance of an obstacle, so
#: centroids gravitate to free space) or "paper" (uniform over the whole zone, as the paper says).
SAMPLINGS = ("free", "paper")
#: GMP <-> AMP message discipline (``swarmzoo.planners.messages``): "heartbeat" (beyond the
#: paper) or "paper" (no heartbeat; availability exchange and explicit mission acknowledgement).
PROTOCOLS = ("heartbeat", "paper")


@dataclass(frozen=True)
class GmpParams:
    """Knobs of the plan. ``clearance_margin_m`` is added to the drone radius for paths and
    mission points; the sample count is S = clip(K * samples_per_point, min_samples, max_samples)
    (the cap keeps k-means on 10,000 clusters within the planning-time budget).

    ``sampling`` (step 1): "free" (default) rejects samples within an obstacle's radius plus the
    clearance; "paper" samples the whole zone uniformly (centroids inside inflated obstacles are
    then moved out by step 3, as in both cases). ``protocol``: the message discipline, None = the
    policy's choice ("heartbeat" when the GMP is used directly); it must match the AMPs'
    ``AmpParams.protocol``. ``availability_timeout_s`` (paper protocol only): how long the GMP
    waits for every agent to report available before it plans with those that did.
    """

    samples_per_point: int = 20
    min_samples: int = 400
    max_samples: int = 100_000
    kmeans_max_iter: int = 100
    clearance_margin_m: float = 0.2
    hover_s: float = 0.5
    scan_steps: int = 4
    scan_dwell_s: float = 0.0
    show_height_m: float = 0.4
    inspect_s: float = 2.0
    cruise_speed_frac: float = 1.0  # the strategies' cost model only (see `route_context`)
    # "all" (the paper), "coverage" (`planners.scan_selection`), or None: the policy's choice
    # (the paper's "all" when planning directly).
    scan_selection: str | None = None
    scan_min_gain_frac: float = 0.15  # "coverage": scan a point that adds this much of its disk
    sampling: str = "free"
    protocol: str | None = None
    availability_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if self.sampling not in SAMPLINGS:
            raise ValueError(
                f"GmpParams.sampling must be one of {SAMPLINGS}, got {self.sampling!r}"
            )
        if self.protocol is not None and self.protocol not in PROTOCOLS:
            raise ValueError(
                f"GmpParams.protocol must be None or one of {PROTOCOLS}, got {self.protocol!r}"
            )
        v = self.availability_timeout_s
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float))
            or not (math.isfinite(v) and v > 0)
        ):
            raise ValueError(f"GmpParams.availability_timeout_s must be finite and > 0, got {v!r}")
        for name in (
            "samples_per_point",
            "min_samples",
            "max_samples",
            "kmeans_max_iter",
            "scan_steps",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"GmpParams.{name} must be an integer >= 1, got {v!r}")
        for name in ("clearance_margin_m", "hover_s", "scan_dwell_s", "inspect_s"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"GmpParams.{name} must be finite and >= 0, got {v!r}")
        if not (self.show_height_m > 0 and math.isfinite(self.show_height_m)):
            raise ValueError(f"GmpParams.show_height_m must be > 0, got {self.show_height_m!r}")
        if self.scan_selection is not None and self.scan_selection not in SCAN_SELECTIONS:
            raise ValueError(
                f"GmpParams.scan_selection must be one of {SCAN_SELECTIONS}, "
                f"got {self.scan_selection!r}"
            )
        if not 0 <= self.scan_min_gain_frac <= 1:
            raise ValueError(
                f"GmpParams.scan_min_gain_frac must be in [0, 1], got {self.scan_min_gain_frac!r}"
            )
        if not 0 < self.cruise_speed_frac <= 1:
            raise ValueError(
                f"GmpParams.cruise_speed_frac must be in (0, 1], got {self.cruise_speed_frac!r}"
            )
