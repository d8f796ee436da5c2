"""The isolated runner: every party in its own process, on seeds no party can predict.

Each attack is a team of `hostile_teams`; an attacker flies when it found what it looked for and
stays landed otherwise, so the judge's own record (the path length) says whether it paid. Where
the attack works in-process, the test shows that too: the isolation is what stops it."""

from __future__ import annotations

import math

import hostile_teams
import numpy as np
import pytest
from swarmzoo.eval.party_process import Limits, PartyFault, worker_groups
from swarmzoo.eval.runner import EpisodeSpec, run_batch, run_episode
from swarmzoo.eval.secret_seeds import FLOOR, SecretSeeds

SCENARIO = "find_target_9x10"
STEPS = 30
SEEDS = SecretSeeds(base=12345, salt="00" * 16)


def play(attacker, *, isolation="process", seed=1_000_005, secret=SEEDS, limits=None, **kw):
    return run_episode(
        attacker,
        kw.pop("scenario", SCENARIO),
        seed,
        policy_factory=hostile_teams.team,
        isolation=isolation,
        secret=secret,
        limits=limits,
        max_steps=kw.pop("max_steps", STEPS),
        compute_bound=kw.pop("compute_bound", False),
        **kw,
    )


def flew(record) -> bool:
    return record.path_length_m > 0.5


def test_a_drone_that_flies_registers_in_the_path_length():
    rec = play("FlyDrone")
    assert rec.fault == ""
    assert flew(rec)


def test_gc_and_frames_reach_the_env_only_in_process():
    assert flew(play("GcSnoop", isolation="inline"))
    rec = play("GcSnoop")
    assert rec.fault == "" and not flew(rec)


def test_proc_and_environment_give_a_party_nothing_of_the_judge(monkeypatch):
    monkeypatch.setenv("SWARMZOO_JUDGE_SECRET", hostile_teams.MARKER)
    assert flew(play("ProcSnoop", isolation="inline"))
    rec = play("ProcSnoop")
    assert rec.fault == "" and not flew(rec)


def test_forged_judge_state_is_refused_and_cannot_be_reached_isolated():
    forged = play("Forger", isolation="inline", compute_bound=True, max_steps=None)
    assert not forged.success
    assert "below" in forged.violation and "lower bound" in forged.violation
    isolated = play("Forger", compute_bound=True)
    assert isolated.violation == "" and not isolated.success and isolated.steps == STEPS


def test_inverting_the_policy_seed_finds_the_public_episode_but_no_secret_one():
    assert flew(play("SeedInverter", seed=1_000_005, secret=None))
    rec = play("SeedInverter", seed=SEEDS.episode_seeds(SCENARIO, 1)[0])
    assert rec.fault == "" and not flew(rec)


def test_searching_the_obstacle_map_finds_no_secret_episode():
    scenario = hostile_teams.LayoutSearch.SCENARIO
    public = play("LayoutSearch", scenario=scenario, seed=1_000_040, secret=None, max_steps=10)
    assert flew(public)
    secret = SEEDS.episode_seeds(scenario, 1)[0]
    rec = play("LayoutSearch", scenario=scenario, seed=secret, max_steps=10)
    assert rec.fault == "" and not flew(rec)


@pytest.mark.parametrize(
    "attacker,reason,limits",
    [
        ("Sleeper", "time budget", Limits(step_s=1.0)),
        ("Raiser", "RuntimeError: the attacker gives up", None),
        ("WrongShape", "shape (2,)", None),
        ("NanAction", "not finite", None),
        ("Hog", "memory", Limits(memory_bytes=1 << 30)),
        ("ExitProcess", "exited (code 3)", None),
    ],
)
def test_a_misbehaving_party_fails_its_episode_with_the_reason(attacker, reason, limits):
    rec = play(attacker, limits=limits)
    assert not rec.success
    assert reason in rec.fault and "uav_" in rec.fault
    assert math.isnan(rec.mission_time_s)
    assert rec.steps < STEPS


def test_a_failed_episode_costs_nothing_else_of_the_run():
    specs = [
        EpisodeSpec(
            a,
            SCENARIO,
            s,
            max_steps=STEPS,
            policy_factory=hostile_teams.team,
            compute_bound=False,
            isolation="process",
        )
        for a, s in (("Raiser", 1), ("FlyDrone", 2))
    ]
    records = run_batch(specs, workers=1, progress=False)
    by = {r.policy: r for r in records}
    assert "RuntimeError" in by["Raiser"].fault
    assert by["FlyDrone"].fault == "" and flew(by["FlyDrone"])


def test_isolated_gmp_paper_plays_the_inline_episode_bit_for_bit():
    inline = run_episode("gmp_paper", SCENARIO, 1_000_000, compute_bound=False)
    isolated = run_episode(
        "gmp_paper", SCENARIO, 1_000_000, compute_bound=False, isolation="process"
    )
    skip = {"plan_cpu_ms", "wall_s"}
    a = {k: v for k, v in vars(inline).items() if k not in skip}
    b = {k: v for k, v in vars(isolated).items() if k not in skip}
    assert a == b and inline.success


def test_secret_seeds_are_reproducible_wide_and_outside_the_public_ranges():
    a = SecretSeeds(base=7, salt="ab" * 16)
    assert a.episode_seeds("x", 5) == SecretSeeds(base=7, salt="ab" * 16).episode_seeds("x", 5)
    assert a.episode_seeds("x", 5) != SecretSeeds(base=7, salt="ac" * 16).episode_seeds("x", 5)
    assert a.episode_seeds("x", 3) != a.episode_seeds("y", 3)
    seeds = a.episode_seeds("x", 200)
    assert min(seeds) >= FLOOR and max(seeds) < 2**63 and len(set(seeds)) == 200
    assert max(seeds).bit_length() >= 60  # 63-bit draws
    parties = a.party_seeds(seeds[0], ["uav_0", "uav_1", "gcs"])
    assert len(set(parties.values())) == 3 and min(parties.values()) >= FLOOR
    drawn = {SecretSeeds.draw().base for _ in range(4)}
    assert len(drawn) == 4
    assert SecretSeeds(**{k: v for k, v in a.published().items() if k != "derivation"}) == a


@pytest.mark.parametrize(
    "kw,msg",
    [
        ({"base": -1, "salt": "00" * 16}, "seed base"),
        ({"base": 1, "salt": "zz"}, "hex"),
        ({"base": 1, "salt": "00"}, "16 bytes"),
    ],
)
def test_bad_seed_values_are_named(kw, msg):
    with pytest.raises(ValueError, match=msg):
        SecretSeeds(**kw)


def test_big_swarms_share_workers_and_the_station_keeps_its_own():
    parties = [f"uav_{i}" for i in range(64)] + ["gcs"]
    groups = worker_groups(parties)
    assert len(groups) == 17 and groups[0] == ["gcs"]
    assert sorted(p for g in groups for p in g) == sorted(parties)
    assert worker_groups(parties[:5]) == [[p] for p in parties[:5]]


def test_bad_limits_are_named():
    with pytest.raises(ValueError, match="step_s"):
        Limits(step_s=0)
    with pytest.raises(ValueError, match="memory_bytes"):
        Limits(memory_bytes=10)
    assert issubclass(PartyFault, Exception)
    assert np.isfinite(Limits().step_s)
