"""What a policy may see and how it is seeded (benchmark integrity, ``uav_swarm_v2``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pettingzoo.test import parallel_seed_test, seed_test
from scipy import stats
from swarmzoo.baselines.protocol import Team
from swarmzoo.baselines.registry import make_team
from swarmzoo.envs import MissionBrief, list_scenarios, uav_swarm_v2
from swarmzoo.envs.brief import default_mission_points
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.seeding import TEST_SEEDS, TRAIN_SEEDS, draw_train_seed, policy_seed
from swarmzoo.eval.runner import run_episode


class SpyParty:
    """One party's policy that records every argument it is given; acts with zeros."""

    def __init__(self, party: str, seed: int, log: list) -> None:
        self.party, self.log = party, log
        log.append(("seed", party, seed, id(self)))

    def reset(self, brief, observation, info) -> None:
        self.size = brief.comms.comm_dim + (0 if self.party == "gcs" else 4)
        self.log.append(("reset", self.party, brief, observation, info, id(self)))

    def act(self, observation, info):
        self.log.append(("act", self.party, observation, info, id(self)))
        return np.zeros(self.size, np.float32)


class RecordingEnv:
    """The env, recording what it returns to each party (the runner's env factory)."""

    def __init__(self, scenario, **kw):
        self.env = uav_swarm_v2.parallel_env(scenario, **kw)
        self.returned: list = []

    def __getattr__(self, name):
        return getattr(self.env, name)

    @property
    def unwrapped(self):
        return self.env

    def reset(self, seed=None):
        obs, infos = self.env.reset(seed=seed)
        self.returned.append((obs, infos))
        return obs, infos

    def step(self, actions):
        out = self.env.step(actions)
        self.returned.append((out[0], out[4]))
        return out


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


def test_each_party_gets_its_own_seed_the_brief_and_only_its_own_data():
    log: list = []
    seed = 1_000_003
    envs: list = []

    def env_factory(scenario, **kw):
        envs.append(RecordingEnv(scenario, **kw))
        return envs[0]

    team = Team("spy", lambda a, s: SpyParty(a, s, log), lambda s: SpyParty("gcs", s, log))
    rec = run_episode(
        "spy",
        "find_target_20x20",
        seed,
        max_steps=30,
        env_factory=env_factory,
        policy_factory=lambda name: team,
    )
    assert rec.steps == 30
    env, returned = envs[0].env, envs[0].returned
    parties = env.possible_agents
    assert parties == ["uav_0", "uav_1", "uav_2", "uav_3", "gcs"]
    # One policy object per party, each with its own seed (never the episode's).
    seeds = {e[1]: e[2] for e in log if e[0] == "seed"}
    assert seeds == {p: policy_seed(seed, i) for i, p in enumerate(parties)}
    assert len(set(seeds.values())) == len(parties) and seed not in seeds.values()
    objects = {e[1]: e[-1] for e in log if e[0] == "seed"}
    resets = [e for e in log if e[0] == "reset"]
    assert sorted(e[1] for e in resets) == sorted(parties)
    brief = resets[0][2]
    assert type(brief) is MissionBrief and all(e[2] is brief for e in resets)
    for name in ("target", "scenario_id", "seed", "id"):
        assert not hasattr(brief, name)
    # Every call hands a party its own observation (one array, bit-equal to what the env
    # returned to that party) and its own info, and nothing else.
    acts = [e for e in log if e[0] == "act"]
    assert len(acts) == 30 * len(parties)
    for k, (obs, infos) in enumerate(returned[:30]):
        step = acts[k * len(parties) : (k + 1) * len(parties)]
        assert sorted(e[1] for e in step) == sorted(parties)
        for _, p, o, info, obj in step:
            assert obj == objects[p]
            assert type(o) is np.ndarray and o.dtype == np.float32
            assert o.shape == env.observation_space(p).shape
            assert np.array_equal(o, obs[p])
            assert info == infos[p]
            if p != "gcs":
                assert set(info) == set(EVENT_NAMES)  # no metrics, no judge state
                assert all(isinstance(v, int) for v in info.values())
            else:
                assert info == {}
    types: set = set()
    for entry in resets + acts:
        _walk(entry[2:-1], types)
    allowed = {
        MissionBrief, dict, list, tuple, str, int, float, bool, np.ndarray, type(None),
        np.float32, np.float64, np.int64, np.bool_, slice, frozenset,
    }  # fmt: skip
    extra = {
        t
        for t in types
        if t not in allowed
        and not t.__module__.startswith(
            ("swarmzoo.envs.brief", "swarmzoo.envs.observation_layout", "swarmzoo.envs.channel")
        )
    }
    assert not extra, f"a policy was handed {extra}"


def test_observations_hold_no_team_coverage_or_target_found():
    """Two episodes that differ only in what *teammates* saw give a drone the same observation.

    uav_1 climbs and turns (coverage grows, it may see the target); uav_0 stays landed. In v0
    uav_0's ``progress`` field reported the team's coverage; in v1 nothing of it reaches uav_0.
    """
    env_a = uav_swarm_v2.parallel_env("find_target_9x10")
    env_b = uav_swarm_v2.parallel_env("find_target_9x10")
    env_a.reset(seed=2)
    env_b.reset(seed=2)
    up = {"uav_0": np.zeros(4), "uav_1": np.array([0, 0, 1, 0.5])}  # gcs: nothing to send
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
    env = uav_swarm_v2.parallel_env("find_target_20x20")
    env.reset(seed=0)
    s = env.state()
    S = env.state_layout
    assert env.state_space.contains(s) and s.shape == (S.size,) == (4 * 11 + 7,)
    assert s[S["target_present"]][0] == 1.0
    np.testing.assert_allclose(s[S["target_xyz"]], [3.0, 15.0, 1.3], rtol=1e-6)
    for _ in range(20):
        env.step({a: np.array([0, 0, 1, 1.0]) for a in env.live_drones})
    s = env.state()
    assert s[S["coverage"]][0] == pytest.approx(env.episode_metrics()["coverage"], abs=1e-6)
    drones = s[S["drones"]].reshape(4, 11)
    np.testing.assert_allclose(drones[:, :2], env.world.pos, rtol=1e-6)


def test_policy_seeds_are_independent_of_the_env_stream():
    """v0 seeded the GMP with the env seed: its first sample fell within ~1 m of the hidden
    random target in 8 of 10 seeds. Now the distance to the own episode's target has the same
    distribution as to another episode's target (two-sample KS), and near hits are rare."""
    env = uav_swarm_v2.parallel_env("find_target_20x20_random_target", packets=True)
    seeds = range(5_000, 5_120)
    targets, firsts = [], []
    team = make_team("gmp_paper")
    for s in seeds:
        obs, _ = env.reset(seed=s)
        station = team.party("gcs", policy_seed(s, env.n))
        station.reset(env.brief, obs["gcs"], {})
        targets.append(env.snapshot()["target"][:2])
        firsts.append(station.gmp.plan.samples[0])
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
    assert policy_seed(5_000) != 5_000 and policy_seed(5_000, 4) != 5_000


def test_training_seeds_never_touch_the_test_seeds():
    rng = np.random.default_rng(0)
    drawn = [draw_train_seed(rng) for _ in range(10_000)]
    assert min(drawn) >= TRAIN_SEEDS.start and max(drawn) < TRAIN_SEEDS.stop
    assert TRAIN_SEEDS.stop <= TEST_SEEDS.start
    from swarmzoo.eval.leaderboard_runs import TEST_SEED_START

    assert TEST_SEED_START in TEST_SEEDS


_BIG = {"explore_swarm_64", "explore_swarm_256"}


@pytest.mark.parametrize("scenario", list_scenarios())
def test_pettingzoo_seed_tests_pass(scenario):
    cycles = 10 if scenario in _BIG else 200
    parallel_seed_test(lambda: uav_swarm_v2.parallel_env(scenario), num_cycles=cycles)
    seed_test(lambda: uav_swarm_v2.env(scenario), num_cycles=cycles)


def test_mission_point_rule_matches_the_table_i_files_and_fixes_custom_zones():
    r = uav_swarm_v2.parallel_env("explore_20x30").config.physics.camera.detection_range_m
    assert default_mission_points((9, 10), np.zeros((0, 3)), r) == 6
    assert default_mission_points((20, 20), np.zeros((0, 3)), r) == 26
    assert default_mission_points((20, 30), np.zeros((0, 3)), r) == 39
    # A user's own 25 x 25 m Explore scenario: v0 defaulted to K = 8 (57% coverage, 0/20).
    env = uav_swarm_v2.parallel_env(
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

    with pytest.raises(AttributeError, match="uav_swarm_v2"):
        envs.uav_swarm_v0  # noqa: B018
    with pytest.raises(AttributeError, match="uav_swarm_v2"):
        envs.uav_swarm_v1  # noqa: B018
    with pytest.raises(ImportError, match="replaced by uav_swarm_v2"):
        import swarmzoo.envs.uav_swarm_v1  # noqa: F401
    assert uav_swarm_v2.parallel_env().metadata["name"] == "uav_swarm_v2"
    history = uav_swarm_v2.UavSwarmEnv.__doc__.split("Version history")[1]
    assert "v1" in history and "v2" in history
    assert math.isfinite(uav_swarm_v2.parallel_env().config.max_steps)


def test_teammates_are_reported_only_within_the_proximity_range():
    """v0 reported the nearest teammates at any distance: a global position broadcast."""
    env = uav_swarm_v2.parallel_env("explore_20x30")
    obs, _ = env.reset(seed=0)
    L, r = env.obs_layout, env.config.physics.lidar_range
    pos = env.world.pos
    for i, a in enumerate(env.drones):
        mates = L.teammates(obs[a])
        d = np.hypot(*(np.delete(pos, i, axis=0) - pos[i]).T)
        assert int(mates[:, 3].sum()) == min(int(np.sum(d <= r)), L.n_teammates)
        assert np.all(np.hypot(mates[:, 0], mates[:, 1]) <= r + 1e-6)
    assert any(L.teammates(obs[a])[:, 3].sum() < L.n_teammates for a in env.drones)
