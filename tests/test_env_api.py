"""PettingZoo API conformance, spaces, infos contract and bit-exact determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test
from swarmzoo.envs import MissionBrief, list_scenarios, uav_swarm_v2
from swarmzoo.envs.events import EVENT_NAMES

SCENARIOS = [s for s in list_scenarios() if s != "explore_swarm_256"]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_parallel_api(scenario):
    cycles = 40 if scenario == "explore_swarm_64" else 300
    parallel_api_test(uav_swarm_v2.parallel_env(scenario), num_cycles=cycles)


@pytest.mark.parametrize(
    "kw",
    [
        {"collision_mode": "penalty"},
        {"mode": "2d"},
        {"mode": "2d", "collision_mode": "penalty", "max_steps": 200},
    ],
)
def test_parallel_api_modes(kw):
    parallel_api_test(uav_swarm_v2.parallel_env("explore_20x30", **kw), num_cycles=400)


def test_parallel_api_256_drones_few_cycles():
    parallel_api_test(uav_swarm_v2.parallel_env("explore_swarm_256"), num_cycles=5)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_aec_api(scenario):
    api_test(uav_swarm_v2.env(scenario), num_cycles=5 if scenario == "explore_swarm_64" else 30)


def test_raw_env_is_aec_of_the_same_env():
    raw = uav_swarm_v2.raw_env("find_target_9x10")
    raw.reset(seed=0)
    assert raw.possible_agents == ["uav_0", "uav_1", "gcs"] and raw.agent_selection == "uav_0"
    assert raw.unwrapped.metadata["name"] == "uav_swarm_v2"


def test_metadata_spaces_and_brief():
    env = uav_swarm_v2.parallel_env("find_target_20x20")
    assert env.metadata["name"] == "uav_swarm_v2" and env.metadata["is_parallelizable"]
    assert env.metadata["render_modes"] == ["human", "rgb_array"]
    assert env.metadata["render_fps"] == 10
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2", "uav_3", "gcs"]
    assert env.drones == ["uav_0", "uav_1", "uav_2", "uav_3"]
    assert env.observation_space("uav_0") is env.observation_space("uav_3")
    assert env.action_space("uav_0") is env.action_space("uav_1")
    assert env.action_space("uav_0").shape == (4,)
    # The station: nothing to say without comm vectors or packets; its clock only.
    assert env.action_space("gcs").shape == (0,) and env.observation_space("gcs").shape == (1,)
    obs, infos = env.reset(seed=4)
    b = env.brief
    assert isinstance(b, MissionBrief) and b.mission == "find_target"
    assert b.zone_size == (20.0, 20.0) and b.agents == tuple(env.drones)
    assert b.obstacles.shape == (11, 3) and b.takeoff_points.shape == (4, 2)
    assert b.obs_layout is env.obs_layout and b.obs_layout.size == obs["uav_0"].shape[0]
    assert b.n_mission_points == 25
    for leak in ("target", "scenario_id", "seed", "id", "name"):
        assert not hasattr(b, leak), leak
    L = env.obs_layout
    assert env.live_drones == env.drones and set(obs) == set(env.agents)
    assert obs["gcs"].tolist() == [0.0] and infos["gcs"] == {}
    for a in env.drones:
        assert obs[a].dtype == np.float32 and env.observation_space(a).contains(obs[a])
        assert np.allclose(L.get(obs[a], "pos")[:2], b.takeoff_point(a))
        assert L.flight_state(obs[a]) == "landed"
    assert infos["uav_0"] == dict.fromkeys(EVENT_NAMES, 0)  # events only, numeric
    assert set(env.episode_metrics()) == {
        "time_s",
        "coverage",
        "target_found",
        "time_to_find_s",
        "success",
        "collisions",
        "path_length_m",
        "drones_lost",
        "drones_crashed",
        "drones_failed",
        "path_length_per_agent",
    }
    snap = env.snapshot()
    assert snap["target"].tolist() == [3.0, 15.0, 1.3]
    assert snap["coverage"].shape == snap["free_mask"].shape == (80, 80)
    assert len(snap["trajectories"]) == 4 and snap["trajectories"][0].shape == (1, 2)
    m = env.episode_metrics()
    assert set(m["path_length_per_agent"]) == set(env.drones)


def test_lidar_in_obs_sees_wall():
    """A drone at (2, 5) facing +y in a 20 x 10 zone: ray 0 (along yaw) reads 5 m -> range 4."""
    env = uav_swarm_v2.parallel_env("find_target_9x10", mode="2d")
    obs, _ = env.reset(seed=0)
    L = env.obs_layout
    lid = L.get(obs["uav_0"], "lidar")
    pos = L.get(obs["uav_0"], "pos")
    # Ray 8 of 16 points along yaw + pi = -y: distance to the bottom wall is y.
    assert lid[8] == pytest.approx(min(pos[1], 4.0), abs=1e-4)
    assert (lid <= 4.0).all() and (lid > 0).all()


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize(
    "scenario, kw",
    [
        ("explore_20x30", {"collision_mode": "penalty"}),
        ("find_target_9x10_random_target", {}),
        ("random", {"collision_mode": "penalty"}),
    ],
)
def test_determinism_500_steps(scenario, kw):
    envs = [uav_swarm_v2.parallel_env(scenario, **kw) for _ in range(2)]
    rngs = [np.random.default_rng(123) for _ in range(2)]
    traces = [[], []]
    for env, rng, tr in zip(envs, rngs, traces):
        tr.append(env.reset(seed=77))
        for _ in range(500):
            if not env.agents:
                tr.append(env.reset())  # continues the seeded generator
            act = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.live_drones}
            tr.append(env.step(act))
    assert _equal(traces[0], traces[1])
    assert _equal(envs[0].snapshot(), envs[1].snapshot())
    # And a different seed gives a different world.
    other = uav_swarm_v2.parallel_env(scenario, **kw)
    obs, _ = other.reset(seed=78)
    assert not _equal(obs, traces[0][0][0]) or not _equal(
        other.snapshot()["obstacles"], envs[0].snapshot()["obstacles"]
    )


def test_reset_without_seed_continues_generator():
    a = uav_swarm_v2.parallel_env("explore_20x30")
    b = uav_swarm_v2.parallel_env("explore_20x30")
    a.reset(seed=5)
    b.reset(seed=5)
    a.reset()
    b.reset()
    assert np.array_equal(a.brief.obstacles, b.brief.obstacles)
    first = uav_swarm_v2.parallel_env("explore_20x30")
    first.reset(seed=5)
    assert not np.array_equal(a.brief.obstacles, first.brief.obstacles)


def test_terminated_agent_leaves_and_rewards_only_for_live():
    env = uav_swarm_v2.parallel_env("explore_20x30", faults=[{"agent": 2, "time_s": 0.1}])
    env.reset(seed=0)
    obs, rew, term, _, inf = env.step({a: np.zeros(4) for a in env.live_drones})
    assert term["uav_2"] and "uav_2" in obs and "uav_2" in rew
    assert "uav_2" not in env.agents and len(env.live_drones) == 5
    assert not term["gcs"] and env.agents[-1] == "gcs"  # the station never dies mid-episode
    obs, rew, term, _trunc, inf = env.step({a: np.zeros(4) for a in env.live_drones})
    assert set(obs) == set(rew) == set(term) == set(inf) == set(env.agents)
    assert "uav_2" not in obs and "gcs" in obs


def test_truncation_at_step_limit():
    env = uav_swarm_v2.parallel_env("find_target_9x10", max_steps=7)
    env.reset(seed=0)
    for k in range(7):
        obs, _rew, term, trunc, _inf = env.step({a: np.zeros(4) for a in env.live_drones})
        assert set(trunc) == {"uav_0", "uav_1", "gcs"}
        assert all(trunc.values()) == (k == 6) and any(trunc.values()) == (k == 6)
    assert env.agents == [] and not any(term.values())
    assert env.obs_layout.get(obs["uav_0"], "elapsed")[0] == pytest.approx(0.7)
    ep = _inf["uav_0"]["episode_metrics"]  # the final step's infos carry the episode metrics
    assert ep["time_s"] == pytest.approx(0.7) and ep["success"] == 0
    assert "time_to_find_s" not in ep  # absent, not NaN: never found
    assert _inf["gcs"] == {"episode_metrics": ep}


def test_render_rgb_array():
    from swarmzoo.envs.render import OBSTACLE, Canvas, agent_colors, render_frame

    env = uav_swarm_v2.parallel_env("find_target_9x10", render_mode="rgb_array")
    assert env.render_mode == "rgb_array"
    env.reset(seed=0)
    for _ in range(5):  # take off and drift: the frame follows the world
        env.step({a: np.array([0.3, 0.2, 1.0, 0.0], np.float32) for a in env.live_drones})
    frame = env.render()
    snap = env.snapshot()
    assert frame.dtype == np.uint8 and frame.shape == (
        round(600 * 10 / 9),
        600,
        3,
    )  # 9 x 10 m zone, 600 px wide
    assert np.array_equal(frame, render_frame(snap))
    cv = Canvas(snap["zone_size"], 600)
    colors = agent_colors(2)
    for i in range(2):
        r, c = cv.pixel_of(snap["positions"][i, :2])
        assert tuple(frame[r, c]) == tuple(colors[i])
    for x, y, _r in snap["obstacles"]:
        r, c = cv.pixel_of((x, y))
        assert tuple(frame[r, c]) == OBSTACLE
    assert uav_swarm_v2.parallel_env("find_target_9x10").render() is None
    with pytest.raises(ValueError, match="render_mode"):
        uav_swarm_v2.parallel_env("find_target_9x10", render_mode="ansi")


def test_success_terminates_every_agent_with_the_documented_rewards():
    """Two drones: uav_0 climbs and turns to see the target, lands home; uav_1 never leaves."""
    from swarmzoo.envs import ScenarioConfig

    cfg = ScenarioConfig.from_dict(
        {
            "id": "two",
            "mission": "find_target",
            "zone": [20.0, 10.0],
            "n_agents": 2,
            "takeoff_layout": [[2.0, 5.0], [2.0, 8.0]],
            "obstacles": [],
            "target": [5.0, 5.0, 1.3],
            "collision_mode": "penalty",
            "max_steps": 500,
        }
    )
    env = uav_swarm_v2.parallel_env(cfg)
    env.reset(seed=0)
    w = cfg.physics.rewards
    plan = [[0, 0, 1, 0]] * 19 + [[0, 0, 0, -1]] * 10 + [[0, 0, -1, 0]] * 40
    cov = 0.0
    for k, a0 in enumerate(plan):
        _, rew, term, trunc, inf = env.step(
            {"uav_0": np.array(a0, np.float32), "uav_1": np.zeros(4, np.float32)}
        )
        m = env.episode_metrics()
        team = w.coverage * (m["coverage"] - cov) + (
            w.detection if inf["uav_0"]["target_detected"] else 0.0
        )
        cov = m["coverage"]
        if m["success"]:
            break
        assert rew["uav_1"] == pytest.approx(team + w.time, abs=1e-9)
        assert rew["gcs"] == pytest.approx(team, abs=1e-9)
        assert not any(term.values()) and not any(trunc.values())
    assert k < len(plan) - 1, "the mission should have succeeded"
    assert term == {"uav_0": True, "uav_1": True, "gcs": True}
    assert trunc == {"uav_0": False, "uav_1": False, "gcs": False}
    assert env.agents == []
    team += w.success
    assert rew["gcs"] == pytest.approx(team, abs=1e-9)  # the station gets the team term
    # uav_0 lands home now (+landed_home); uav_1 was landed home once the target was found.
    assert rew["uav_0"] == pytest.approx(team + w.landed_home + w.time, abs=1e-9)
    assert rew["uav_1"] == pytest.approx(team + w.time, abs=1e-9)


@pytest.mark.parametrize(
    "scenario, kw",
    [
        ("find_target_9x10", {"collision_mode": "penalty"}),
        ("random", {}),
        ("explore_20x30_failure", {}),
    ],
)
def test_observations_lie_inside_the_box_without_clipping(scenario, kw):
    """The env clips observations to the Box; over random flights the clip must be a no-op."""
    env = uav_swarm_v2.parallel_env(scenario, max_steps=250, **kw)
    env.reset(seed=0)
    core = env._core  # the core clips; switch its clip off to see raw values
    core._low = np.full_like(core._low, -np.inf)
    core._high = np.full_like(core._high, np.inf)
    rng = np.random.default_rng(0)
    n = 0
    for seed in range(2):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            for a, o in obs.items():
                assert env.observation_space(a).contains(o), (a, env.obs_layout.slices)
                n += a != "gcs"
            obs, *_ = env.step(
                {a: np.clip(rng.normal([0, 0, 0.5, 0], 1.0) * 2, -1, 1) for a in env.live_drones}
            )
    assert n > 400
