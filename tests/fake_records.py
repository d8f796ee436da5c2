"""Hand-made `EpisodeRecord` objects for the leaderboard tests (importable by name: the tests
folder is on ``sys.path``, see conftest)."""

from __future__ import annotations

import math

from swarmzoo.eval.metrics import EpisodeRecord


def record(
    policy: str,
    seed: int,
    t: float | None,
    *,
    scenario: str = "find_target_9x10",
    collisions: int = 0,
    crashed: int = 0,
    failed: int = 0,
    fault: str = "",
    violation: str = "",
    n_agents: int = 3,
) -> EpisodeRecord:
    """One episode of ``policy`` on ``seed``: a success at ``t`` s unless ``t`` is None or the
    episode has a fault or a violation; lower bound 5 s, time to find ``t / 2``."""
    ok = t is not None and not fault and not violation
    return EpisodeRecord(
        policy=policy,
        scenario=scenario,
        seed=seed,
        success=ok,
        mission_time_s=t if ok else math.nan,
        time_to_find_s=t / 2 if t is not None else math.nan,
        coverage=0.5,
        path_length_m=10.0,
        collisions=collisions,
        plan_cpu_ms=1.0,
        steps=100,
        n_agents=n_agents,
        lower_bound_s=5.0,
        wall_s=0.1,
        drones_lost=crashed + failed,
        drones_crashed=crashed,
        drones_failed=failed,
        fault=fault,
        violation=violation,
    )
