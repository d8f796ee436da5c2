"""Config validation: errors name the field; strict YAML; action validation and clipping."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from swarmzoo.envs import ScenarioConfig, list_scenarios, load_scenario, uav_swarm_v2
from swarmzoo.envs.config import EnvConfig, FaultSpec, RewardWeights
from swarmzoo.envs.scenario_registry import parse_overrides, read_scenario_file


def _base(**kw):
    d = {"id": "t", "mission": "explore", "zone": (10.0, 10.0), "n_agents": 2, "n_obstacles": 2}
    d.update(kw)
    return ScenarioConfig.from_dict(d)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"zone": (2.0, 10.0)}, "zone"),
        ({"n_agents": 0}, "n_agents"),
        ({"obstacle_radius": -0.2}, "obstacle_radius"),
        ({"mission": "patrol"}, "mission"),
        ({"coverage_goal": 1.5}, "coverage_goal"),
        ({"max_steps": 0}, "max_steps"),
        ({"takeoff_layout": "spiral"}, "takeoff_layout"),
        ({"comms_loss_prob": 1.0}, "comms_loss_prob"),
        ({"collision_mode": "bounce"}, "collision_mode"),
        ({"mode": "3d"}, "mode"),
        ({"drone_radius": -0.3}, "drone_radius"),
        ({"max_speed": float("nan")}, "max_speed"),
        ({"n_agents": 40}, "n_agents"),  # 40 drones do not fit a 10 m edge
        ({"n_obstacles": 500}, "n_obstacles"),  # impossible density
        ({"mission": "find_target"}, "target"),  # find_target without a target
        ({"target": (20.0, 5.0, 1.3)}, "target"),  # outside the zone
        ({"obstacles": [[5.0, 5.0, -0.2]]}, "obstacles"),  # negative radius
        ({"faults": [{"time_s": 3.0, "window_s": [1, 2]}]}, "faults"),
        ({"faults": [{"agent": 7, "time_s": 3.0}]}, "faults.agent"),
        ({"rewards": {"coverage": "lots"}}, "rewards.coverage"),
        # A number or a flat list where rows are expected: a ValueError naming the field.
        ({"obstacles": 3}, "obstacles: must be a list"),
        ({"obstacles": [1.0, 2.0, 0.2]}, r"obstacles: row 0 must be \[x, y, r\]"),
        ({"takeoff_layout": 3}, "takeoff_layout: must be one of"),
        ({"takeoff_layout": [1.0, 2.0]}, r"takeoff_layout: point 0 must be \[x, y\]"),
        ({"target": 3}, "target: must be"),
        ({"faults": [{"window_s": 3}]}, r"faults.window_s: must be \[t0, t1\]"),
        ({"random": {"zone_m": 10}}, r"random.zone_m: must be \[lo, hi\]"),
        ({"layout_seed": True}, "layout_seed"),
        ({"camera": {"hfov_deg": -30}}, "camera.hfov_rad"),
        ({"camera": {"hfov_deg": "wide"}}, "camera.hfov_deg"),
        ({"camera": {"width_px": 0}}, "camera.width_px"),
        ({"camera": {"marker_size_m": 0.0}}, "camera.marker_size_m"),
    ],
)
def test_invalid_values_name_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        _base(**kw)


@pytest.mark.parametrize("drop", ["mission", "zone", "n_agents"])
def test_missing_required_key_is_named(drop):
    d = {"id": "t", "mission": "explore", "zone": (10.0, 10.0), "n_agents": 2}
    del d[drop]
    with pytest.raises(ValueError, match=rf"missing required keys \['{drop}'\]"):
        ScenarioConfig.from_dict(d)


def test_numpy_scalars_become_python_numbers():
    cfg = load_scenario(
        "explore_20x30",
        n_agents=np.int64(3),
        max_speed=np.float32(0.5),
        zone=[np.float32(20.0), 30],
    )
    assert cfg.n_agents == 3 and type(cfg.n_agents) is int
    assert cfg.physics.max_speed == 0.5 and type(cfg.physics.max_speed) is float
    assert cfg.zone == (20.0, 30.0) and type(cfg.zone[0]) is float
    with pytest.raises(ValueError, match="n_agents: must be an int"):
        load_scenario("explore_20x30", n_agents=np.float64(3.0))


def test_obstacle_on_takeoff_point_is_rejected():
    ok = _base()
    from swarmzoo.envs.layout import takeoff_points

    tk = takeoff_points("edge", 2, (10.0, 10.0))
    with pytest.raises(ValueError, match=r"obstacles: row 0 .* on takeoff point 0"):
        _base(obstacles=[[tk[0, 0] + 0.1, tk[0, 1], 0.2]])
    assert ok.n_agents == 2


def test_unknown_keys_list_allowed_ones():
    with pytest.raises(ValueError, match="unknown keys \\['speed'\\].*max_speed"):
        _base(speed=3.0)
    with pytest.raises(ValueError, match="unknown keys"):
        load_scenario("explore_20x30", n_drones=3)
    with pytest.raises(ValueError, match="unknown keys"):
        uav_swarm_v2.parallel_env("explore_20x30", flying=True)


def test_overrides_apply_and_revalidate():
    cfg = load_scenario("explore_20x30", n_agents=3, collision_mode="penalty", max_speed=0.5)
    assert (cfg.n_agents, cfg.physics.collision_mode, cfg.physics.max_speed) == (3, "penalty", 0.5)
    assert load_scenario("explore_20x30").n_agents == 6  # cached base untouched
    with pytest.raises(ValueError, match="n_agents"):
        load_scenario("find_target_9x10", n_agents=50)


def test_dataclasses_are_frozen_and_round_trip():
    cfg = load_scenario("explore_20x30_failure")
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.n_agents = 3  # type: ignore[misc]
    assert ScenarioConfig.from_dict(cfg.to_dict()) == cfg
    assert isinstance(cfg.faults[0], FaultSpec) and cfg.faults[0].window_s == (5.0, 15.0)
    assert isinstance(cfg.physics, EnvConfig) and isinstance(cfg.physics.rewards, RewardWeights)


def test_unknown_scenario_lists_ids():
    with pytest.raises(ValueError) as e:
        load_scenario("find_target_99x99")
    for sid in ("find_target_9x10", "explore_20x30", "random", "explore_swarm_256"):
        assert sid in str(e.value)
    assert "find_target_99x99" not in list_scenarios()


@pytest.mark.parametrize(
    "text, match",
    [
        ("id: bad\nmission: explore\nzone: [10, 10]\nn_agents: 2\nwings: 4\n", "unknown keys"),
        ("id: bad\nmission: explore\nzone: [10, 10\n", "not valid YAML"),
        ("- just\n- a list\n", "top level must be a mapping"),
        ("id: bad\nmission: explore\nzone: [10, 10]\nn_agents: two\n", "n_agents"),
        (
            "id: bad\nmission: explore\nzone: [10, 10]\nn_agents: 2\nfaults: [{agent: 0}]\n",
            "faults",
        ),
        ("id: bad\nmission: explore\nzone: !!python/tuple [10, 10]\nn_agents: 2\n", "YAML"),
        (
            "id: bad\nmission: explore\nzone: [10, 10]\nn_agents: 2\nn_agents: 3\n",
            "duplicate key 'n_agents'",
        ),
        ("id: bad\nmission: explore\nn_agents: 2\n", r"missing required keys \['zone'\]"),
        ("", "top level must be a mapping"),
    ],
)
def test_malformed_yaml_is_rejected(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_scenario_file(p)


def test_yaml_path_loads(tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text("mission: explore\nzone: [12, 8]\nn_agents: 3\nn_obstacles: 2\nmax_steps: 50\n")
    env = uav_swarm_v2.parallel_env(str(p))
    env.reset(seed=1)
    assert env.brief.zone_size == (12.0, 8.0) and env.config.id == "mine"
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2", "gcs"]
    assert len(env.drones) == 3 and len(env.brief.obstacles) == 2


@pytest.fixture()
def env():
    e = uav_swarm_v2.parallel_env("find_target_9x10")
    e.reset(seed=0)
    return e


def test_nan_and_inf_actions_raise(env):
    for bad in (np.nan, np.inf):
        a = {ag: np.zeros(4, np.float32) for ag in env.live_drones}
        a["uav_1"] = np.array([0, bad, 0, 0], np.float32)
        with pytest.raises(ValueError, match="uav_1.*NaN or inf"):
            env.step(a)


def test_wrong_shape_missing_and_unknown_actions_raise(env):
    a = {ag: np.zeros(4, np.float32) for ag in env.live_drones}
    with pytest.raises(ValueError, match=r"uav_0.*shape \(3,\)"):
        env.step({**a, "uav_0": np.zeros(3)})
    with pytest.raises(ValueError, match=r"gcs.*shape \(4,\)"):  # the station's is (0,)
        env.step({**a, "gcs": np.zeros(4)})
    with pytest.raises(ValueError, match="missing action.*uav_1"):
        env.step({"uav_0": np.zeros(4)})
    with pytest.raises(ValueError, match="unknown agent 'uav_9'"):
        env.step({**a, "uav_9": np.zeros(4)})
    with pytest.raises(ValueError, match="not numeric"):
        env.step({**a, "uav_0": ["up", 0, 0, 0]})
    with pytest.raises(TypeError, match="actions: must be a dict"):
        env.step([np.zeros(4), np.zeros(4)])
    with pytest.raises(ValueError, match="unknown agent 'uav_9'"):  # with the station too
        env.step({**a, "gcs": np.zeros(0), "uav_9": np.zeros(4)})
    # nothing above advanced or broke the episode
    assert env.agents == ["uav_0", "uav_1", "gcs"] and int(env._core.steps[0]) == 0
    _, rew, *_ = env.step(a)  # the station's empty action may be left out
    assert set(rew) == {"uav_0", "uav_1", "gcs"}
    _, rew, *_ = env.step({**a, "gcs": np.zeros(0, np.float32)})  # or given
    assert set(rew) == {"uav_0", "uav_1", "gcs"}


def test_actions_for_terminated_agents_are_ignored():
    env = uav_swarm_v2.parallel_env("find_target_9x10", faults=[{"agent": 0, "time_s": 0.1}])
    env.reset(seed=0)
    env.step({a: np.zeros(4) for a in env.live_drones})
    assert env.agents == ["uav_1", "gcs"]
    obs, *_ = env.step({"uav_0": np.full(4, np.nan), "uav_1": np.zeros(4)})
    assert set(obs) == {"uav_1", "gcs"}


@pytest.mark.parametrize("seed", [-1, 1.5, "7", True])
def test_bad_reset_seed_raises(seed):
    env = uav_swarm_v2.parallel_env("find_target_9x10")
    with pytest.raises(ValueError, match="reset: seed must be an int >= 0"):
        env.reset(seed=seed)
    env.reset(seed=np.int64(3))
    assert env.brief is not None


def test_privileged_calls_before_reset_raise():
    env = uav_swarm_v2.parallel_env("find_target_9x10", render_mode="rgb_array")
    for call in (env.snapshot, env.episode_metrics, env.render):
        with pytest.raises(RuntimeError, match="before reset"):
            call()
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({})


def test_out_of_range_actions_are_clipped():
    runs = []
    for scale in (1.0, 50.0):
        e = uav_swarm_v2.parallel_env("find_target_9x10", collision_mode="penalty")
        e.reset(seed=3)
        for _ in range(15):
            obs, *_ = e.step({a: np.array([0.6, 1.0, 1.0, -1.0]) * scale for a in e.live_drones})
        runs.append(np.stack([obs[a] for a in e.drones]))
    clipped = runs[1]
    # Clipping is exactly [-1, 1]: the same run with the clipped command is bit-identical.
    e = uav_swarm_v2.parallel_env("find_target_9x10", collision_mode="penalty")
    e.reset(seed=3)
    for _ in range(15):
        obs, *_ = e.step({a: np.array([1.0, 1.0, 1.0, -1.0]) for a in e.live_drones})
    assert np.stack([obs[a] for a in e.drones]).tobytes() == clipped.tobytes()
    lay = e.obs_layout
    assert np.isfinite(clipped).all()
    # a x 50 clips to [1, 1, 1, -1]: horizontal command norm clipped to max_speed (1 m/s).
    v = lay.get(clipped, "vel")
    assert np.allclose(np.hypot(v[:, 0], v[:, 1]), 1.0, atol=1e-5)
    assert np.allclose(lay.get(clipped, "yaw_rate"), -math.pi / 2)
    assert not np.allclose(runs[0], clipped)


def test_errors_suggest_the_name_meant_and_locate_the_yaml_problem(tmp_path):
    with pytest.raises(ValueError, match=r"did you mean 'explore_20x30'\?"):
        load_scenario("explore_20x3")
    with pytest.raises(
        ValueError, match=r"unknown keys \['n_agent'\] \(did you mean 'n_agents'\?\)"
    ):
        load_scenario("find_target_9x10", n_agent=3)
    bad = tmp_path / "bad.yaml"
    bad.write_text("id: x\nmission: explore\nzone: [10, 10\nn_agents: 2\n")
    with pytest.raises(ValueError, match=r"bad\.yaml, line 4, column 9: not valid YAML: did not"):
        load_scenario(str(bad))
    missing = tmp_path / "sub" / "none.yaml"
    with pytest.raises(ValueError, match=r"does not exist \(looked for .*sub/none\.yaml'\)"):
        load_scenario(str(missing))


def test_an_unknown_observation_field_suggests_the_field_meant():
    env = uav_swarm_v2.parallel_env("find_target_9x10")
    obs, _ = env.reset(seed=0)
    with pytest.raises(KeyError, match=r"did you mean 'lidar'\?"):
        env.obs_layout.get(obs["uav_0"], "lidr")


def test_key_value_overrides_are_read_as_yaml_values():
    got = parse_overrides(["n_agents=8", "collision_mode=penalty", "zone=[25,25]", "id="])
    assert got == {"n_agents": 8, "collision_mode": "penalty", "zone": (25, 25), "id": ""}
    rows = parse_overrides(["obstacles=[[1, 2, 0.2], [3, 4, 0.2]]"])["obstacles"]
    assert rows == ((1, 2, 0.2), (3, 4, 0.2))
    assert load_scenario("explore_20x30", **parse_overrides(["n_agents=3"])).n_agents == 3


@pytest.mark.parametrize(
    "item, message",
    [
        ("n_agents", r"override 'n_agents': expected key=value with a field name as key"),
        ("2x=1", r"override '2x=1': expected key=value"),
        ("zone=" + "9" * 10_001, r"override zone: value longer than 10,000 characters"),
        ("zone=[1, 2", r"override zone='\[1, 2': not a YAML value \(\w+Error\)"),
    ],
)
def test_a_malformed_override_names_the_item(item, message):
    with pytest.raises(ValueError, match=message):
        parse_overrides(["n_agents=2", item])


def test_largest_zone_is_the_zone_or_the_random_square():
    assert load_scenario("explore_20x30").largest_zone == (20.0, 30.0)
    assert load_scenario("random").largest_zone == (30.0, 30.0)
    small = load_scenario("random", random={"zone_m": [8.0, 20.0]}, zone=(12.0, 25.0))
    assert small.largest_zone == (25.0, 25.0)
