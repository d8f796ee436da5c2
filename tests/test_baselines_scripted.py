"""End-to-end: the scripted policies in the real env (few, short episodes)."""

import dataclasses

import numpy as np
import pytest
from swarmzoo.baselines.protocol import Policy
from swarmzoo.baselines.registry import POLICIES, list_policies, make_policy
from swarmzoo.envs import uav_swarm_v1

NAMES = {
    "random",
    "gmp_paper",
    "gmp_paper_replan",
    "gmp_2opt",
    "gmp_balanced",
    "gmp_minmax",
    "auction_minmax",
    "lawnmower",
}


def run_episode(policy_name, scenario, seed, **overrides):
    env = uav_swarm_v1.parallel_env(scenario=scenario, **overrides)
    obs, infos = env.reset(seed=seed)
    pol = make_policy(policy_name, seed=seed)
    pol.reset(env.unwrapped.brief, obs, infos)
    while env.agents:
        obs, _r, _te, _tr, infos = env.step(pol.act(obs, infos))
    return env.unwrapped.episode_metrics(), pol


def test_registry_names_and_errors():
    assert NAMES <= set(list_policies()) and list_policies() == sorted(POLICIES)
    with pytest.raises(ValueError, match="gmp_paper"):
        make_policy("gmp_nonsense")
    for name in NAMES:
        assert isinstance(make_policy(name, seed=1), Policy)


TABLE_I = ("find_target_9x10", "find_target_20x20", "explore_20x30")


@pytest.mark.parametrize("scenario", TABLE_I)
@pytest.mark.parametrize("seed", [0, 1])
def test_gmp_paper_succeeds_without_collisions_on_table_i(scenario, seed):
    m, pol = run_episode("gmp_paper", scenario, seed)
    assert m["success"] and m["collisions"] == 0
    assert 0 < m["time_s"] < 600 and m["path_length_m"] > 0
    dbg = pol.debug_state()
    k = len(dbg["mission_points"])
    assert sorted(np.concatenate(dbg["routes"]).tolist()) == list(range(k))
    assert dbg["labels"].shape == (len(dbg["samples"]),)
    if scenario.startswith("find_target"):
        assert m["target_found"] and 0 < m["time_to_find_s"] <= m["time_s"]
        assert any("OBJECT_FOUND" in text for _, text in dbg["events"])
    else:  # Explore: every point scanned (Land follows the last scan), coverage reached
        assert m["coverage"] >= 0.95 and dbg["visited"] == list(range(k))


def record_actions(policy_name, scenario, seed):
    env = uav_swarm_v1.parallel_env(scenario=scenario)
    obs, infos = env.reset(seed=seed)
    pol = make_policy(policy_name, seed=seed)
    pol.reset(env.unwrapped.brief, obs, infos)
    out = []
    while env.agents:
        act = pol.act(obs, infos)
        out.append(b"".join(a.encode() + act[a].tobytes() for a in sorted(act)))
        obs, _r, _te, _tr, infos = env.step(act)
    return out


def test_gmp_paper_is_deterministic_per_seed_bit_for_bit():
    a = record_actions("gmp_paper", "find_target_9x10", 3)
    assert a == record_actions("gmp_paper", "find_target_9x10", 3)
    assert a != record_actions("gmp_paper", "find_target_9x10", 4)


def test_random_never_succeeds():
    for seed in (0, 1):
        m, _ = run_episode("random", "find_target_9x10", seed)
        assert not m["success"]


def test_one_drone_failing_paper_short_replan_reaches_goal():
    # The drone with the most mission points fails at 10 s (early, mid-mission).
    seed = 0
    env = uav_swarm_v1.parallel_env(scenario="explore_20x30")
    obs, infos = env.reset(seed=seed)
    pol = make_policy("gmp_paper", seed=seed)
    pol.reset(env.unwrapped.brief, obs, infos)
    victim = int(np.argmax([len(r) for r in pol.debug_state()["routes"]]))
    faults = [{"agent": victim, "time_s": 10.0}]
    paper, _ = run_episode("gmp_paper", "explore_20x30", seed, faults=faults, max_steps=1800)
    replan, pol = run_episode(
        "gmp_paper_replan", "explore_20x30", seed, faults=faults, max_steps=1800
    )
    goal = env.unwrapped.brief.coverage_goal
    assert not paper["success"] and paper["coverage"] < goal
    assert replan["success"] and replan["coverage"] >= goal and replan["collisions"] == 0
    assert pol.debug_state()["lost"] == [f"uav_{victim}"]


def test_lossy_network_mission_still_ends():
    m, pol = run_episode(
        "gmp_paper_replan", "find_target_9x10", 2, comms_latency_s=0.2, comms_loss_prob=0.3
    )
    assert m["success"] and m["collisions"] == 0
    assert pol.channel.stats.dropped > 0  # the loss was real


def test_lossy_explore_scenario_ends_for_the_paper_gmp():
    m, pol = run_episode("gmp_paper", "explore_20x30_lossy", 0)
    assert pol.brief.comms.loss_prob == pytest.approx(0.3) and pol.channel.stats.dropped > 0
    assert m["success"] and m["collisions"] == 0


def test_false_lost_alarms_do_not_break_the_mission():
    # A 2.5 s heartbeat timeout at 30 % loss raises false "lost" alarms on healthy drones:
    # their points are handed over and taken back, and the mission still succeeds.
    env = uav_swarm_v1.parallel_env(
        scenario="explore_20x30", comms_latency_s=0.2, comms_loss_prob=0.3
    )
    obs, infos = env.reset(seed=3)
    pol = make_policy("gmp_paper_replan", seed=3)
    pol.reset(env.unwrapped.brief, obs, infos)
    pol.gmp.heartbeat_timeout_s = 2.5
    while env.agents:
        obs, _r, _te, _tr, infos = env.step(pol.act(obs, infos))
    m = env.unwrapped.episode_metrics()
    assert any("heard from again" in text for _, text in pol.gmp.events)
    assert m["success"] and m["collisions"] == 0


def test_bad_input_gives_clear_errors():
    with pytest.raises(TypeError, match="gmp_params"):
        make_policy("gmp_paper", speed=2.0)  # the error lists what is allowed
    with pytest.raises(TypeError, match="unknown keyword"):
        make_policy("random", strategy=None)
    for name in ("gmp_paper", "random"):
        with pytest.raises(RuntimeError, match="before reset"):
            make_policy(name).act({}, {})
    env = uav_swarm_v1.parallel_env(scenario="find_target_9x10")
    obs, infos = env.reset(seed=0)
    brief = env.unwrapped.brief
    pol = make_policy("gmp_paper")
    pol.reset(brief, obs, infos)
    with pytest.raises(ValueError, match="unknown agent 'uav_7'"):
        pol.act({**obs, "uav_7": obs["uav_0"]}, infos)
    with pytest.raises(ValueError, match="shape"):
        pol.act({"uav_0": obs["uav_0"][:5]}, infos)
    with pytest.raises(ValueError, match="n_mission_points"):
        make_policy("gmp_paper").reset(dataclasses.replace(brief, n_mission_points=0), obs, infos)
    with pytest.raises(ValueError, match="agents"):
        make_policy("gmp_paper").reset(
            dataclasses.replace(brief, agents=(), takeoff_points=np.zeros((0, 2))), {}, {}
        )


def test_two_d_mode_actions_have_three_values():
    env = uav_swarm_v1.parallel_env(scenario="find_target_9x10", mode="2d")
    obs, infos = env.reset(seed=0)
    pol = make_policy("gmp_paper", seed=0)
    pol.reset(env.unwrapped.brief, obs, infos)
    acts = pol.act(obs, infos)
    assert set(acts) == set(obs) and all(a.shape == (3,) for a in acts.values())
