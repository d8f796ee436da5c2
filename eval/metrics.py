"""The per-episode record every evaluation produces (docs/design.md, "Evaluation protocol").

One `EpisodeRecord` per (policy, scenario, seed). ``mission_time_s`` is the simulated time until
the env declared success (the makespan), NaN when the episode did not succeed; the JSON form
writes NaN as ``null`` so files stay standard JSON. ``plan_cpu_ms`` is the process CPU time spent
inside ``policy.reset`` and ``policy.act`` (the planner's CPU time); it is a timing, so it is left
out of `EpisodeRecord.identity` which compares runs for bit-identical results.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields
from typing import Any

import numpy as np

#: The timing fields of a record: they move with the machine and its load, so `identity`, the
#: leaderboard's reproducible files and every bit-for-bit comparison leave them out.
TIMING_FIELDS = ("plan_cpu_ms", "wall_s")
#: The fields naming what ran (the rest describe how the episode went).
KEY_FIELDS = ("policy", "scenario")
#: Times over the successful episodes, aggregated as mean and IQM (`aggregate`).
SUCCESS_TIME_FIELDS = ("mission_time_s", "time_to_find_s")
#: Per-episode quantities aggregated as a mean over all episodes (`aggregate`).
MEAN_FIELDS = (
    "coverage",
    "path_length_m",
    "collisions",
    "lower_bound_s",
    "steps",
    "drones_lost",
    "drones_crashed",
    "drones_failed",
)


@dataclass(frozen=True)
class EpisodeRecord:
    """Outcome of one episode. Floats are SI (s, m); counts are ints."""

    policy: str
    scenario: str
    seed: int
    success: bool
    mission_time_s: float
    time_to_find_s: float
    coverage: float
    path_length_m: float
    collisions: int
    plan_cpu_ms: float
    steps: int
    n_agents: int
    lower_bound_s: float = math.nan
    sim_time_s: float = math.nan
    wall_s: float = math.nan
    drones_lost: int = 0
    drones_crashed: int = 0
    drones_failed: int = 0
    #: Why the episode was cut short by a party ("" = it was not): `swarmzoo.eval.runner`.
    fault: str = ""
    #: Why the judge refused the episode's success ("" = it did not).
    violation: str = ""

    @property
    def gap(self) -> float:
        """``mission_time_s / lower_bound_s`` (NaN unless both are finite and the bound > 0)."""
        if (
            math.isfinite(self.mission_time_s)
            and math.isfinite(self.lower_bound_s)
            and self.lower_bound_s > 0
        ):
            return self.mission_time_s / self.lower_bound_s
        return math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict: non-finite floats become ``None``; includes ``gap``."""
        out: dict[str, Any] = {}
        for k, v in asdict(self).items():
            out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
        g = self.gap
        out["gap"] = g if math.isfinite(g) else None
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EpisodeRecord:
        """Inverse of `to_dict` (``None`` floats back to NaN; derived keys ignored)."""
        kwargs: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in d:
                if f.name in OPTIONAL_FIELDS:
                    continue
                raise ValueError(f"EpisodeRecord.from_dict: missing field {f.name!r}")
            v = d[f.name]
            if f.type in ("float", float):
                v = math.nan if v is None else float(v)
            kwargs[f.name] = v
        return cls(**kwargs)

    def identity(self) -> tuple:
        """Everything but the timings, with NaN made comparable: equal for identical runs."""
        d = self.to_dict()
        for k in TIMING_FIELDS:
            d.pop(k)
        return tuple(sorted(d.items()))


#: Every field of `EpisodeRecord`, in order: the home of the field names. The lists above name
#: some of these fields (a test checks they do); the lists below derive from this one.
FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in fields(EpisodeRecord))
#: Fields with a default, which record files written before they existed may lack.
OPTIONAL_FIELDS: tuple[str, ...] = tuple(
    f.name for f in fields(EpisodeRecord) if f.default is not MISSING
)
#: What an episode produced, without its key and its timings (the leaderboard's per-episode
#: columns).
EPISODE_FIELDS: tuple[str, ...] = tuple(
    f for f in FIELD_NAMES if f not in (*KEY_FIELDS, *TIMING_FIELDS)
)


def aggregate(
    records: list[EpisodeRecord], *, n_resamples: int = 2000, seed: int = 0
) -> dict[str, Any]:
    """Aggregates of a list of records (JSON-safe; docs/design.md, "Evaluation protocol").

    Success: Wilson interval. Mission time, time to find and gap: mean and IQM with bootstrap
    intervals over the *successful* episodes (time to find over episodes that found the target).
    Coverage, path length, collisions: mean with a bootstrap interval over all episodes. Pooled
    scenarios are bootstrap strata. ``plan_cpu_ms`` (a timing) is reported as a plain mean.
    """
    from swarmzoo.eval import stats

    if not records:
        raise ValueError("aggregate: no records")
    strata = [r.scenario for r in records]
    kw: dict[str, Any] = {"strata": strata, "n_resamples": n_resamples, "seed": seed}

    def col(name: str) -> list[float]:
        return [float(getattr(r, name)) for r in records]

    def clean(d: dict[str, Any]) -> dict[str, Any]:
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()
        }

    succ = stats.success_rate([r.success for r in records])
    out: dict[str, Any] = {
        "n_episodes": len(records),
        "seeds": sorted({r.seed for r in records}),
        "success": clean(succ.to_dict()),
    }
    for name in SUCCESS_TIME_FIELDS:
        s = stats.summarize(col(name), **kw)
        out[name] = {k: clean(v) for k, v in s.items()}
    s = stats.summarize([r.gap for r in records], **kw)
    out["gap"] = {k: clean(v) for k, v in s.items()}
    out["collision_episodes"] = clean(
        stats.success_rate([r.collisions > 0 for r in records]).to_dict()
    )
    out["crash_episodes"] = clean(
        stats.success_rate([r.drones_crashed > 0 for r in records]).to_dict()
    )
    for name in MEAN_FIELDS:
        out[name] = clean(stats.mean_ci(col(name), **kw).to_dict())
    out["fault_episodes"] = sum(bool(r.fault) for r in records)
    out["violations"] = sum(bool(r.violation) for r in records)
    cpu = np.asarray(col("plan_cpu_ms"))
    out["plan_cpu_ms"] = float(cpu.mean())
    return out
