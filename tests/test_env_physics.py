"""World physics through the env: limits, collisions, take-off/landing, 2D mode, faults, success."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.events import events_of


def make(n=1, takeoff=((2.0, 5.0),), obstacles=(), mission="explore", **kw):
    d = {
        "mission": mission,
        "zone": [20.0, 10.0],
        "n_agents": n,
        "takeoff_layout": [list(p) for p in takeoff],
        "obstacles": [list(o) for o in obstacles],
        "max_steps": 2000,
    }
    d.update(kw)
    from swarmzoo.envs import ScenarioConfig

    env = uav_swarm_v2.parallel_env(ScenarioConfig.from_dict({"id": "physics", **d}))
    obs, infos = env.reset(seed=0)
    return env, obs, infos


def flight(env, agent):
    """Flight state of ``agent`` (privileged snapshot: tests are the judge's side)."""
    return env.snapshot()["flight_states"][env.possible_agents.index(agent)]


def own_collisions(env, agent):
    return int(env.world.collisions[env.possible_agents.index(agent)])


def act(env, v):
    return {a: np.asarray(v, dtype=np.float32) for a in env.live_drones}


def test_speed_and_acceleration_limits_hold():
    env, obs, _ = make(mode="2d", collision_mode="penalty")
    L = env.obs_layout
    vprev = np.zeros(2)
    speeds = []
    for k in range(40):
        cmd = [1.0, 1.0, 0.0] if k < 25 else [-1.0, 0.0, 0.0]
        obs, *_ = env.step(act(env, cmd))
        v = L.get(obs["uav_0"], "vel")[:2].astype(float)
        dv = np.linalg.norm(v - vprev)
        assert dv <= env.config.physics.max_accel * env.config.physics.dt + 1e-5
        speeds.append(np.linalg.norm(v))
        vprev = v
    assert max(speeds) <= 1.0 + 1e-5
    # From rest at 2 m/s^2 and dt 0.1: 0.2 m/s per step, saturating at 1 m/s after 5 steps.
    assert np.allclose(speeds[:5], [0.2, 0.4, 0.6, 0.8, 1.0], atol=1e-5)
    assert speeds[24] == pytest.approx(1.0, abs=1e-5)


def test_takeoff_climb_and_landing_transitions():
    env, obs, _infos = make(collision_mode="penalty")
    L = env.obs_layout
    assert flight(env, "uav_0") == "landed" and L.flight_state(obs["uav_0"]) == "landed"
    # Horizontal commands alone do not move a landed drone.
    obs, *_ = env.step(act(env, [1, 0, 0, 1]))
    assert L.get(obs["uav_0"], "pos")[0] == pytest.approx(2.0)
    obs, _, _, _, inf = env.step(act(env, [0, 0, 1, 0]))
    assert events_of(inf["uav_0"]) == ["took_off"] and flight(env, "uav_0") == "flying"
    assert L.get(obs["uav_0"], "pos")[2] == pytest.approx(0.07, abs=1e-6)  # 0.7 m/s x 0.1 s
    for _ in range(9):
        obs, *_ = env.step(act(env, [0, 0, 1, 0]))
    assert L.get(obs["uav_0"], "pos")[2] == pytest.approx(0.7, abs=1e-5)
    # Descend while moving fast: touches z = 0 but stays flying until slow enough.
    for _ in range(5):
        obs, *_ = env.step(act(env, [1, 0, 0, 0]))
    events = []
    for _ in range(12):
        obs, _, _, _, inf = env.step(act(env, [1, 0, -1, 0]))
        events += events_of(inf["uav_0"])
    assert L.get(obs["uav_0"], "pos")[2] == 0.0 and flight(env, "uav_0") == "flying"
    assert "landed" not in events
    for _ in range(10):
        obs, _, _, _, inf = env.step(act(env, [0, 0, -1, 0]))
        events += events_of(inf["uav_0"])
        if "landed" in events_of(inf["uav_0"]):
            break
    assert "landed" in events and flight(env, "uav_0") == "landed"
    assert np.allclose(L.get(obs["uav_0"], "vel"), 0.0)
    assert env.episode_metrics()["path_length_per_agent"]["uav_0"] > 0.7


@pytest.mark.parametrize("target, wall", [((4.0, 5.0), False), ((19.5, 5.0), True)])
def test_collision_crash_mode(target, wall):
    obstacles = [] if wall else [(target[0], target[1], 0.2)]
    env, *_ = make(
        mode="2d",
        obstacles=obstacles,
        takeoff=((17.0 if wall else 2.0, 5.0),),
        rewards={"coverage": 0.0},
    )
    events = []
    for _ in range(60):
        _obs, rew, term, trunc, inf = env.step(act(env, [1, 0, 0]))
        events += events_of(inf["uav_0"])
        if term["uav_0"]:
            break
    assert term["uav_0"] and not trunc["uav_0"]
    assert events == ["collision", "crashed"]
    assert flight(env, "uav_0") == "crashed" and own_collisions(env, "uav_0") == 1
    assert rew["uav_0"] == pytest.approx(-1.0 - 5.0 - 0.01, abs=1e-6)
    assert env.agents == [] and env.episode_metrics()["collisions"] == 1
    x = env.snapshot()["positions"][0, 0]
    # Contact happens at centre distance drone_radius + obstacle radius (0.5) or the wall.
    edge = 19.7 if wall else target[0] - 0.5
    assert x == pytest.approx(edge, abs=0.12)


def test_collision_penalty_mode_keeps_flying():
    env, *_ = make(
        mode="2d", obstacles=[(4.0, 5.0, 0.2)], collision_mode="penalty", rewards={"coverage": 0.0}
    )
    rewards, events, dist = [], [], []
    for _ in range(50):
        obs, rew, term, _, inf = env.step(act(env, [1, 0, 0]))
        dist.append(np.hypot(*(env.obs_layout.get(obs["uav_0"], "pos")[:2] - (4.0, 5.0))))
        rewards.append(rew["uav_0"])
        events += events_of(inf["uav_0"])
        assert not term["uav_0"]
    assert events.count("collision") == 1 and "crashed" not in events
    assert own_collisions(env, "uav_0") == 1 and flight(env, "uav_0") == "flying"
    assert min(rewards) == pytest.approx(-1.01, abs=1e-6)
    # pymunk keeps it out of the obstacle (centre distance >= 0.3 + 0.2 m, up to contact slop).
    assert min(dist) >= 0.5 - 0.03


def test_drone_contacts_need_overlapping_altitudes():
    # Two drones fly head-on; one at 0.7 m, the other at 1.4 m: no contact.
    env, *_ = make(n=2, takeoff=((4.0, 5.0), (8.0, 5.0)), collision_mode="penalty")
    for k in range(20):
        env.step(
            {"uav_0": np.array([0, 0, 1 if k < 10 else 0, 0]), "uav_1": np.array([0, 0, 1, 0])}
        )
    events = []
    for _ in range(60):
        obs, _, _, _, inf = env.step(
            {"uav_0": np.array([1, 0, 0, 0]), "uav_1": np.array([-1, 0, 0, 0])}
        )
        events += events_of(inf["uav_0"]) + events_of(inf["uav_1"])
    assert "collision" not in events
    assert env.obs_layout.get(obs["uav_0"], "pos")[0] > env.obs_layout.get(obs["uav_1"], "pos")[0]
    # Same altitude: they touch, both crash.
    env, *_ = make(n=2, takeoff=((4.0, 5.0), (8.0, 5.0)), mode="2d")
    for _ in range(40):
        obs, _, term, _, inf = env.step(
            act(env, [0, 0, 0]) | {"uav_0": np.array([1, 0, 0]), "uav_1": np.array([-1, 0, 0])}
        )
        if any(term.values()):
            break
    # No drone left: the episode ends, and the station terminates with it.
    assert term == {"uav_0": True, "uav_1": True, "gcs": True} and env.agents == []
    assert all(events_of(inf[a]) == ["collision", "crashed"] for a in env.drones)


def test_2d_mode_fixed_altitude_and_three_dim_actions():
    env, obs, _infos = make(mode="2d")
    assert env.action_space("uav_0").shape == (3,)
    assert flight(env, "uav_0") == "flying"
    z0 = env.obs_layout.get(obs["uav_0"], "pos")[2]
    assert z0 == pytest.approx(1.3)
    for _ in range(10):
        obs, *_ = env.step(act(env, [0.0, 0.5, 0.0]))
    assert env.obs_layout.get(obs["uav_0"], "pos")[2] == pytest.approx(z0)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        env.step(act(env, [0, 0, 0, 0]))


def test_fault_injection_at_given_time():
    env, *_ = make(n=3, takeoff=((2, 2), (6, 2), (10, 2)), faults=[{"agent": 1, "time_s": 2.0}])
    for k in range(1, 40):
        _, _, term, _, inf = env.step(act(env, [0, 0, 0.5, 0]))
        if k < 20:
            assert not any(term.values())
        if k == 20:
            assert term == {"uav_0": False, "uav_1": True, "uav_2": False, "gcs": False}
            assert events_of(inf["uav_1"]) == ["failed"]
            assert flight(env, "uav_1") == "failed"
    assert env.agents == ["uav_0", "uav_2", "gcs"]


def test_fault_injection_random_window_is_seeded():
    def fail_step(seed):
        env = uav_swarm_v2.parallel_env("explore_20x30_failure", collision_mode="penalty")
        env.reset(seed=seed)
        for k in range(1, 1300):
            _, _, term, _, inf = env.step(act(env, [0, 0, 0, 0]))
            gone = [a for a, t in term.items() if t]
            if gone:
                assert events_of(inf[gone[0]]) == ["failed"]
                return k, gone
        return None

    a, b, c = fail_step(5), fail_step(5), fail_step(6)
    assert a == b and a is not None and c is not None
    assert 50 <= a[0] <= 150 and 50 <= c[0] <= 150 and len(a[1]) == 1


def test_find_target_success_requires_detection_and_landing_home():
    env, obs, _ = make(mission="find_target", target=(5.0, 5.0, 1.3), collision_mode="penalty")
    L = env.obs_layout
    for _ in range(19):  # climb to 1.33 m
        obs, *_ = env.step(act(env, [0, 0, 1, 0]))
    for _ in range(10):  # turn from +y to +x: -pi/2 in 10 steps at pi/2 rad/s
        obs, *_ = env.step(act(env, [0, 0, 0, -1]))
    assert L.get(obs["uav_0"], "target")[0] == 1.0
    assert env.episode_metrics()["target_found"]
    # Yaw 90 deg - 9 deg/step enters the 42 deg half-FOV after 6 turning steps: t = 2.5 s.
    assert env.episode_metrics()["time_to_find_s"] == pytest.approx(2.5)
    assert env.state()[env.state_layout["target_found"]][0] == 1.0
    seen = False
    for _ in range(40):
        obs, rew, term, _, _inf = env.step(act(env, [0, 0, -1, 0]))
        if term["uav_0"]:
            seen = True
            break
    assert seen and env.episode_metrics()["success"]
    assert rew["uav_0"] > 10.0  # success + landed home
    assert env.agents == []


def test_explore_success_when_coverage_goal_met_and_landed():
    env, _obs, _ = make(coverage_goal=0.02, collision_mode="penalty")
    for _ in range(19):
        env.step(act(env, [0, 0, 1, 0]))
    for _ in range(40):
        _, _, term, _, _inf = env.step(act(env, [0, 0, 0, 1]))
    assert env.episode_metrics()["coverage"] >= 0.02 and not term["uav_0"]
    for _ in range(40):
        _, _, term, _, _inf = env.step(act(env, [0, 0, -1, 0]))
        if term["uav_0"]:
            break
    assert term["uav_0"] and env.episode_metrics()["success"]


def test_vertical_contact_when_climbing_into_a_drone_above():
    env, obs, _ = make(n=2, takeoff=((4.0, 5.0), (6.0, 5.0)), collision_mode="penalty")
    L = env.obs_layout
    for k in range(20):  # uav_0 to 1.4 m, uav_1 to 0.7 m
        obs, *_ = env.step(
            {"uav_0": np.array([0, 0, 1, 0]), "uav_1": np.array([0, 0, 1 if k < 10 else 0, 0])}
        )
    events = []
    for _ in range(60):  # uav_1 slides under uav_0 (different altitudes: no contact)
        x = L.get(obs["uav_1"], "pos")[0]
        vx = L.get(obs["uav_1"], "vel")[0]
        obs, _, _, _, inf = env.step(
            {"uav_0": np.zeros(4), "uav_1": np.array([np.clip(2 * (4.0 - x) - vx, -1, 1), 0, 0, 0])}
        )
        events += events_of(inf["uav_1"])
    p0, p1 = L.get(obs["uav_0"], "pos"), L.get(obs["uav_1"], "pos")
    assert np.hypot(*(p0[:2] - p1[:2])) < 0.3 and "collision" not in events
    for _ in range(10):  # uav_1 climbs into uav_0: one contact, counted for both
        obs, _rew, _, _, inf = env.step({"uav_0": np.zeros(4), "uav_1": np.array([0, 0, 1, 0])})
        events += events_of(inf["uav_1"])
    assert events.count("collision") == 1
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 1


def test_drone_drone_penalty_contact_counted_once_and_resolved():
    env, *_ = make(n=2, takeoff=((4.0, 5.0), (6.0, 5.0)), mode="2d", collision_mode="penalty")
    L = env.obs_layout
    gaps = []
    for _ in range(40):
        obs, _, term, _, _inf = env.step(
            {"uav_0": np.array([1, 0, 0]), "uav_1": np.array([-1, 0, 0])}
        )
        gaps.append(np.hypot(*(L.get(obs["uav_0"], "pos")[:2] - L.get(obs["uav_1"], "pos")[:2])))
        assert not any(term.values())
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 1
    assert min(gaps) >= 0.6 - 0.05  # pymunk keeps the hulls (2 x 0.3 m) apart


def test_2d_success_means_parked_at_home():
    # In 2D a drone facing +y at (2, 5) sees a target 2 m ahead; stopped at home -> success.
    env, _, _ = make(mission="find_target", target=(2.0, 7.0, 1.3), mode="2d")
    _, _, term, *_ = env.step(act(env, [0, 0, 0]))
    assert term["uav_0"] and env.episode_metrics()["success"]
    assert env.episode_metrics()["time_to_find_s"] == pytest.approx(0.1)
    # Moving (1 m/s with a 10 m/s^2 tracker): found but not parked -> no success; stopping
    # on the next step (still within home_radius) succeeds.
    env, _obs, _ = make(mission="find_target", target=(2.0, 7.0, 1.3), mode="2d", max_accel=10.0)
    _, _, term, _, _inf = env.step(act(env, [1, 0, 0]))
    assert env.episode_metrics()["target_found"] and not term["uav_0"]
    _, _, term, _, _inf = env.step(act(env, [-1, 0, 0]))
    assert term["uav_0"] and env.episode_metrics()["success"]
