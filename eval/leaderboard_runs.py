"""The leaderboard's runs: which seeds, one row per policy and scenario, and the shared pool.

`seeds_for` gives a suite entry's (`SuiteEntry`) held-out test seeds, the first of
`swarmzoo.envs.seeding.TEST_SEEDS` on; `run_leaderboard` plays every policy on every entry on one
shared pool and `build_row` turns one policy's results on one scenario into a row: the
deterministic part (seeds, aggregates, per-episode results) and the timing part (planner CPU
time, wall time), kept apart so the reproducible files hold no timing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from swarmzoo.envs.seeding import TEST_SEEDS
from swarmzoo.eval.metrics import EPISODE_FIELDS, EpisodeRecord, aggregate
from swarmzoo.eval.runner import EpisodeError, EpisodeSpec, run_batch

#: The first held-out test seed (every row's seeds start here).
TEST_SEED_START = TEST_SEEDS.start


@dataclass(frozen=True)
class SuiteEntry:
    """A leaderboard scenario; ``max_seeds`` caps the seed count (large swarms)."""

    scenario: str
    note: str
    max_seeds: int | None = None


def seeds_for(entry: SuiteEntry, n: int) -> list[int]:
    """The held-out test seeds of a suite entry."""
    count = n if entry.max_seeds is None else min(n, entry.max_seeds)
    return list(range(TEST_SEED_START, TEST_SEED_START + count))


def episodes_columns(records: list[EpisodeRecord]) -> dict[str, list[Any]]:
    """The per-episode results of a row, column-wise in seed order (`EPISODE_FIELDS`)."""
    ordered = sorted(records, key=lambda r: r.seed)
    return {f: [getattr(r, f) for r in ordered] for f in EPISODE_FIELDS}


def build_row(
    policy: str, entry: SuiteEntry, seeds: list[int], results: list[EpisodeRecord | EpisodeError]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(deterministic row, timing row) of one policy on one scenario.

    The deterministic row holds the seeds, the aggregates (`swarmzoo.eval.metrics.aggregate`
    without the CPU timing) and the per-episode results (`episodes_columns`).
    """
    errors = [r for r in results if isinstance(r, EpisodeError)]
    records = [r for r in results if isinstance(r, EpisodeRecord)]
    row: dict[str, Any] = {
        "policy": policy,
        "scenario": entry.scenario,
        "seeds": {"start": seeds[0], "count": len(seeds)},
    }
    timing = {
        "policy": policy,
        "scenario": entry.scenario,
        "plan_cpu_ms": None,
        "episode_wall_s": None,
    }
    if errors:
        first = min(errors, key=lambda e: e.seed)
        row["error"] = (
            f"{len(errors)}/{len(seeds)} episodes raised; seed {first.seed}: {first.message}"
        )
        row["aggregates"] = None
        return row, timing
    agg = aggregate(records)
    cpu = agg.pop("plan_cpu_ms")
    row["aggregates"] = agg
    row["episodes"] = episodes_columns(records)
    timing["plan_cpu_ms"] = cpu
    timing["episode_wall_s"] = sum(r.wall_s for r in records) / len(records)
    return row, timing


def run_leaderboard(
    policies: list[str],
    suite: tuple[SuiteEntry, ...],
    n_seeds: int,
    *,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = True,
    max_steps: int | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run every policy on every suite entry (one shared pool); rows in suite x policy order."""
    specs: list[EpisodeSpec] = []
    for entry in suite:
        for pol in policies:
            specs += [
                EpisodeSpec(pol, entry.scenario, s, max_steps=max_steps)
                for s in seeds_for(entry, n_seeds)
            ]
    results = run_batch(
        specs, workers=workers, ray=ray, progress=progress, desc="leaderboard", errors="return"
    )
    by_key: dict[tuple[str, str], list[Any]] = {}
    for spec, res in zip(specs, results):
        by_key.setdefault((spec.policy, spec.scenario), []).append(res)
    rows, timings = [], []
    for entry in suite:
        for pol in policies:
            row, timing = build_row(
                pol, entry, seeds_for(entry, n_seeds), by_key[(pol, entry.scenario)]
            )
            rows.append(row)
            timings.append(timing)
    return rows, timings
