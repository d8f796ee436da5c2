"""The leaderboard's runs: which seeds, one row per policy and scenario, and the shared pool.

`seeds_for` gives a suite entry's (`SuiteEntry`) seeds: the run's secret seeds
(`swarmzoo.eval.secret_seeds.SecretSeeds.episode_seeds`, the same for every policy, so
comparisons stay paired) or, for a leaderboard written on the public held-out test seeds, the
first of `swarmzoo.envs.seeding.TEST_SEEDS` on. `run_leaderboard` plays every policy on every
entry on one shared pool, each party in its own process (``isolation="process"``: an in-process
run is for ``swarmzoo-eval --isolation inline`` and tests), and `build_row` turns one policy's
results on one scenario into a row: the deterministic part (seeds, aggregates, per-episode
results, faults and violations included) and the timing part (planner CPU time, wall time), kept
apart so the reproducible files hold no timing.

The reference team `ORACLE` (``oracle_published_target``, never ranked) runs only on the
scenarios whose file publishes the target (`published_target`), built per scenario with that
target (`team_factory_for`).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmzoo.baselines import published_target_oracle
from swarmzoo.baselines.registry import EXPORTS_ENV, REFERENCE_POLICIES, make_team
from swarmzoo.envs.seeding import TEST_SEEDS
from swarmzoo.eval.metrics import EPISODE_FIELDS, EpisodeRecord, aggregate
from swarmzoo.eval.party_process import Limits
from swarmzoo.eval.runner import EpisodeError, EpisodeSpec, PolicyFactory, run_batch
from swarmzoo.eval.secret_seeds import SecretSeeds

#: The first held-out test seed (the rows of a leaderboard on public seeds start here).
TEST_SEED_START = TEST_SEEDS.start
#: The reference team that flies to a published target (never ranked).
ORACLE = published_target_oracle.NAME
#: The only way the leaderboard runs parties.
ISOLATION = "process"


@dataclass(frozen=True)
class SuiteEntry:
    """A leaderboard scenario; ``max_seeds`` caps the seed count (large swarms)."""

    scenario: str
    note: str
    max_seeds: int | None = None


def seeds_for(entry: SuiteEntry, n: int, secret: SecretSeeds | None = None) -> list[int]:
    """The episode seeds of a suite entry: ``secret``'s, or the public held-out test seeds."""
    count = n if entry.max_seeds is None else min(n, entry.max_seeds)
    if secret is not None:
        return secret.episode_seeds(entry.scenario, count)
    return list(range(TEST_SEED_START, TEST_SEED_START + count))


@functools.cache
def published_target(scenario: str) -> tuple[float, float, float] | None:
    """The target a Find Target scenario's file fixes (the paper's, for the Table I rows), or
    None where it draws the target per seed or has none."""
    from swarmzoo.envs import load_scenario

    cfg = load_scenario(scenario)
    if cfg.mission != "find_target" or not isinstance(cfg.target, (tuple, list)):
        return None
    return tuple(float(v) for v in cfg.target)  # type: ignore[return-value]


def exported_team(name: str, path: str) -> Any:
    """The team of the RLlib export at ``path`` registered as ``name`` (a factory the isolated
    parties' processes can build: they start with a scrubbed environment, which does not carry
    `swarmzoo.baselines.registry.EXPORTS_ENV`)."""
    from swarmzoo.baselines.exported_actor import make_rllib_policy

    return make_rllib_policy(path=path, name=name)


def team_factory_for(policy: str, scenario: str) -> PolicyFactory | None:
    """The team factory of ``policy`` on ``scenario``: the registry's (None) for a policy, its
    path bound in for a registered RLlib export (`exported_team`), the scenario's published
    target bound in for a reference team (ValueError where it has none)."""
    exports = dict(e.split("=", 1) for e in os.environ.get(EXPORTS_ENV, "").split(";") if "=" in e)
    if policy in exports:
        return functools.partial(exported_team, path=str(Path(exports[policy]).resolve()))
    if policy not in REFERENCE_POLICIES:
        return None
    target = published_target(scenario)
    if target is None:
        raise ValueError(f"{policy}: {scenario} publishes no target, so it cannot run there")
    return functools.partial(make_team, target=target)


def runs_on(policy: str, scenario: str) -> bool:
    """Whether the leaderboard runs ``policy`` on ``scenario`` (a reference team only where the
    target is published)."""
    return policy not in REFERENCE_POLICIES or published_target(scenario) is not None


def episodes_columns(records: list[EpisodeRecord]) -> dict[str, list[Any]]:
    """The per-episode results of a row, column-wise in seed order (`EPISODE_FIELDS`)."""
    ordered = sorted(records, key=lambda r: r.seed)
    return {f: [getattr(r, f) for r in ordered] for f in EPISODE_FIELDS}


def build_row(
    policy: str,
    entry: SuiteEntry,
    seeds: list[int],
    results: list[EpisodeRecord | EpisodeError],
    secret: SecretSeeds | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(deterministic row, timing row) of one policy on one scenario.

    The deterministic row holds the seeds (their count where ``secret`` derived them, the first
    and the count for the public ones), the aggregates (`swarmzoo.eval.metrics.aggregate`
    without the CPU timing) and the per-episode results (`episodes_columns`, each episode's
    ``fault`` and ``violation`` included).
    """
    errors = [r for r in results if isinstance(r, EpisodeError)]
    # Seed order, as `episodes_columns` and `run_many`: the bootstrap resamples in this order.
    records = sorted((r for r in results if isinstance(r, EpisodeRecord)), key=lambda r: r.seed)
    row: dict[str, Any] = {
        "policy": policy,
        "scenario": entry.scenario,
        "seeds": (
            {"count": len(seeds)}
            if secret is not None
            else {"start": seeds[0], "count": len(seeds)}
        ),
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
    secret: SecretSeeds | None,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = True,
    max_steps: int | None = None,
    limits: Limits | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run every policy on every suite entry (one shared pool, every party in its own process),
    on ``secret``'s seeds (None: the public test seeds); rows in suite x policy order, a
    reference team's only where it runs (`runs_on`)."""
    plan = [
        (entry, pol, seeds_for(entry, n_seeds, secret))
        for entry in suite
        for pol in policies
        if runs_on(pol, entry.scenario)
    ]
    specs = [
        EpisodeSpec(
            pol,
            entry.scenario,
            s,
            max_steps=max_steps,
            policy_factory=team_factory_for(pol, entry.scenario),
            isolation=ISOLATION,
            limits=limits,
            secret=secret,
        )
        for entry, pol, seeds in plan
        for s in seeds
    ]
    results = run_batch(
        specs, workers=workers, ray=ray, progress=progress, desc="leaderboard", errors="return"
    )
    by_key: dict[tuple[str, str], list[Any]] = {}
    for spec, res in zip(specs, results):
        by_key.setdefault((spec.policy, spec.scenario), []).append(res)
    rows, timings = [], []
    for entry, pol, seeds in plan:
        row, timing = build_row(pol, entry, seeds, by_key[(pol, entry.scenario)], secret)
        rows.append(row)
        timings.append(timing)
    return rows, timings
