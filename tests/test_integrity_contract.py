"""What a policy may see and how it is seeded (benchmark integrity, ``uav_swarm_v1``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pettingzoo.test import parallel_seed_test, seed_test
from scipy import stats
from swarmzoo.baselines.registry import make_policy
from swarmzoo.envs import MissionBrief, list_scenarios, uav_swarm_v1
from swarmzoo.envs.brief import default_mission_points
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.seeding import TEST_SEEDS, TRAIN_SEEDS, draw_train_seed, policy_seed
from swarmzoo.eval.runner import run_episode


class SpyPolicy:
    """Records every argument it is given; acts with zeros (take-off never happens)."""

    def __init__(self, seed: int, log: list) -> None:
        self.log = log
        log.append(("seed", seed))

    def reset(self, brief, observations, infos) -> None:
        self.log.append(("reset", brief, observations, infos))

    def act(self, observations, infos):
        self.log.append(("act", observations, infos))
        return {a: np.zeros(4, np.float32) for a in observations}


def _walk(x, seen_types):
    """Every object reachable through dicts, lists, tuples and dataclass fields."""
    seen_types.add(type(x))
    if isinstance(x, dict):
        for k, v in x.items():
            _walk(k, seen_types)
            _walk(v, seen_types)
    elif isinstance(x, (list, tuple)):
        for v in x:
            _walk(v, seen_types)
    elif dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            _walk(getattr(x, f.name), seen_types)


def test_a_policy_gets_its_own_seed_the_brief_observations_and_numeric_events_only():
    log: list = []
    seed = 1_000_003
    rec = run_episode(
        "spy",
        "find_target_20x20",
        seed,
        max_steps=30,
        policy_factory=lambda name, seed=0: SpyPolicy(seed, log),
    )
    assert rec.steps == 30
    kind, got_seed = log[0]
    assert kind == "seed" and got_seed == policy_seed(seed) and got_seed != seed
    _, brief, _obs0, infos0 = log[1]
    assert type(brief) is MissionBrief
    env = uav_swarm_v1.parallel_env("find_target_20x20")
    for name in ("target", "scenario_id", "seed", "id"):
        assert not hasattr(brief, name)
    types: set = set()
    for entry in log[1:]:
        _walk(entry[1:], types)
    allowed = {
        MissionBrief,
        dict,
        list,
        tuple,
        str,
        int,
        float,
        bool,
        np.ndarray,
        type(None),
        np.float32,
        np.float64,
        np.int64,
        np.bool_,
        slice,
    }
    extra = {
        t
        for t in types
        if t not in allowed
        and not t.__module__.startswith(("swarmzoo.envs.brief", "swarmzoo.envs.observation_layout"))
    }
    assert not extra, f"a policy was handed {extra}"
    for _, obs, infos in [e for e in log if e[0] == "act"]:
        for a, o in obs.items():
            assert o.shape == env.observation_space(a).shape and o.dtype == np.float32
        for a, info in infos.items():
            assert set(info) == set(EVENT_NAMES)  # no metrics, no judge state
            assert all(isinstance(v, int) for v in info.values())
    assert set(infos0["uav_0"]) == set(EVENT_NAMES)


def test_observations_hold_no_team_coverage_or_target_found():
    """Two episodes that differ only in what *teammates* saw give a drone the same observation.

    uav_1 climbs and turns (coverage grows, it may see the target); uav_0 stays landed. In v0
    uav_0's ``progress`` field reported the team's coverage; in v1 nothing of it reaches uav_0.
    """
    env_a = uav_swarm_v1.parallel_env("find_target_9x10")
    env_b = uav_swarm_v1.parallel_env("find_target_9x10")
    env_a.reset(seed=2)
    env_b.reset(seed=2)
    up = {"uav_0": np.zeros(4), "uav_1": np.array([0, 0, 1, 0.5])}
    still = {"uav_0": np.zeros(4), "uav_1": np.zeros(4)}
    for _ in range(25):
        oa, *_ = env_a.step(up)
        ob, *_ = env_b.step(still)
    assert env_a.episode_metrics()["coverage"] > env_b.episode_metrics()["coverage"] + 0.01
    L = env_a.obs_layout
    skip = L.slices["teammates"]  # the proximity sensor sees uav_1's altitude, as it should
    a0, b0 = oa["uav_0"].copy(), ob["uav_0"].copy()
    a0[skip] = b0[skip] = 0
    np.testing.assert_array_equal(a0, b0)


def test_global_state_is_for_training_and_holds_the_judge_quantities():
    env = uav_swarm_v1.parallel_env("find_target_20x20")
    env.reset(seed=0)
    s = env.state()
    S = env.state_layout
    assert env.state_space.contains(s) and s.shape == (S.size,) == (4 * 11 + 7,)
    assert s[S["target_present"]][0] == 1.0
    np.testing.assert_allclose(s[S["target_xyz"]], [3.0, 15.0, 1.3], rtol=1e-6)
    for _ in range(20):
        env.step({a: np.array([0, 0, 1, 1.0]) for a in env.agents})
    s = env.state()
    assert s[S["coverage"]][0] == pytest.approx(env.episode_metrics()["coverage"], abs=1e-6)
    drones = s[S["drones"]].reshape(4, 11)
    np.testing.assert_allclose(drones[:, :2], env.world.pos, rtol=1e-6)


def test_policy_seeds_are_independent_of_the_env_stream():
    """v0 seeded the GMP with the env seed: its first sample fell within ~1 m of the hidden
    random target in 8 of 10 seeds. Now the distance to the own episode's target has the same
    distribution as to another episode's target (two-sample KS), and near hits are rare."""
    env = uav_swarm_v1.parallel_env("find_target_20x20_random_target")
    seeds = range(5_000, 5_120)
    targets, firsts = [], []
    for s in seeds:
        env.reset(seed=s)
        pol = make_policy("gmp_paper", seed=policy_seed(s))
        pol.reset(env.brief, {}, {})
        targets.append(env.snapshot()["target"][:2])
        firsts.append(pol.gmp.plan.samples[0])
    targets, firsts = np.array(targets), np.array(firsts)
    own = np.hypot(*(firsts - targets).T)
    other = np.hypot(*(firsts - np.roll(targets, 1, axis=0)).T)
    ks = stats.ks_2samp(own, other)
    near = int(np.sum(own < 1.05))
    print(
        f"KS statistic {ks.statistic:.3f} (p = {ks.pvalue:.3f}); first sample within 1.05 m "
        f"of the target in {near} of {len(own)} seeds"
    )
    assert ks.pvalue > 0.01
    assert near <= 6  # ~1% of the zone lies within 1.05 m of a point: ~1.2 expected
    # The seed the v0 runner handed the policy reproduced the env's first draws exactly.
    assert policy_seed(5_000) != 5_000


def test_training_seeds_never_touch_the_test_seeds():
    rng = np.random.default_rng(0)
    drawn = [draw_train_seed(rng) for _ in range(10_000)]
    assert min(drawn) >= TRAIN_SEEDS.start and max(drawn) < TRAIN_SEEDS.stop
    assert TRAIN_SEEDS.stop <= TEST_SEEDS.start
    from swarmzoo.eval.leaderboard import TEST_SEED_START

    assert TEST_SEED_START in TEST_SEEDS


_BIG = {"explore_swarm_64", "explore_swarm_256"}


@pytest.mark.parametrize("scenario", list_scenarios())
def test_pettingzoo_seed_tests_pass(scenario):
    cycles = 10 if scenario in _BIG else 200
    parallel_seed_test(lambda: uav_swarm_v1.parallel_env(scenario), num_cycles=cycles)
    seed_test(lambda: uav_swarm_v1.env(scenario), num_cycles=cycles)


def test_mission_point_rule_matches_the_table_i_files_and_fixes_custom_zones():
    r = uav_swarm_v1.parallel_env("explore_20x30").config.physics.camera.detection_range_m
    assert default_mission_points((9, 10), np.zeros((0, 3)), r) == 6
    assert default_mission_points((20, 20), np.zeros((0, 3)), r) == 26
    assert default_mission_points((20, 30), np.zeros((0, 3)), r) == 39
    # A user's own 25 x 25 m Explore scenario: v0 defaulted to K = 8 (57% coverage, 0/20).
    env = uav_swarm_v1.parallel_env(
        "explore_20x30", zone=(25.0, 25.0), n_agents=8, n_mission_points=None
    )
    env.reset(seed=0)
    assert (
        env.brief.n_mission_points
        == default_mission_points((25.0, 25.0), env.brief.obstacles, r)
        >= 35
    )
    rec = run_episode(
        "gmp_paper",
        "explore_20x30",
        7,
        overrides={"zone": (25.0, 25.0), "n_agents": 8, "n_mission_points": None},
    )
    assert rec.success and rec.coverage >= 0.95


def test_the_v0_entry_point_names_its_replacement():
    from swarmzoo import envs

    with pytest.raises(AttributeError, match="uav_swarm_v1"):
        envs.uav_swarm_v0  # noqa: B018
    assert uav_swarm_v1.parallel_env().metadata["name"] == "uav_swarm_v1"
    assert "v1" in uav_swarm_v1.UavSwarmEnv.__doc__.split("Version history")[1]
    assert math.isfinite(uav_swarm_v1.parallel_env().config.max_steps)


def test_teammates_are_reported_only_within_the_proximity_range():
    """v0 reported the nearest teammates at any distance: a global position broadcast."""
    env = uav_swarm_v1.parallel_env("explore_20x30")
    obs, _ = env.reset(seed=0)
    L, r = env.obs_layout, env.config.physics.lidar_range
    pos = env.world.pos
    for i, a in enumerate(env.agents):
        mates = L.teammates(obs[a])
        d = np.hypot(*(np.delete(pos, i, axis=0) - pos[i]).T)
        assert int(mates[:, 3].sum()) == min(int(np.sum(d <= r)), L.n_teammates)
        assert np.all(np.hypot(mates[:, 0], mates[:, 1]) <= r + 1e-6)
    assert any(L.teammates(obs[a])[:, 3].sum() < L.n_teammates for a in env.agents)
