"""End-to-end: the scripted policies in the real env (few, short episodes)."""

import numpy as np
import pytest
from swarmzoo.baselines.protocol import Policy
from swarmzoo.baselines.registry import POLICIES, list_policies, make_policy
from swarmzoo.envs import uav_swarm_v0

NAMES = {"random", "gmp_paper", "gmp_paper_replan", "gmp_2opt", "gmp_balanced", "gmp_minmax",
         "auction_minmax", "lawnmower"}


def run_episode(policy_name, scenario, seed, **overrides):
    env = uav_swarm_v0.parallel_env(scenario=scenario, **overrides)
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


@pytest.mark.parametrize("seed", [0, 1])
def test_gmp_paper_finds_target_and_lands_home_without_collisions(seed):
    m, pol = run_episode("gmp_paper", "find_target_9x10", seed)
    assert m["success"] and m["target_found"] and m["collisions"] == 0
    dbg = pol.debug_state()
    k = len(dbg["mission_points"])
    assert sorted(np.concatenate(dbg["routes"]).tolist()) == list(range(k))
    assert dbg["labels"].shape == (len(dbg["samples"]),)
    assert any("OBJECT_FOUND" in text for _, text in dbg["events"])


def test_gmp_paper_is_deterministic_per_seed():
    a, _ = run_episode("gmp_paper", "find_target_9x10", 3)
    b, _ = run_episode("gmp_paper", "find_target_9x10", 3)
    assert a["time_s"] == b["time_s"] and a["path_length_m"] == b["path_length_m"]


def test_random_never_succeeds():
    for seed in (0, 1):
        m, _ = run_episode("random", "find_target_9x10", seed)
        assert not m["success"]


def test_one_drone_failing_paper_short_replan_reaches_goal():
    # The drone with the most mission points fails at 10 s (early, mid-mission).
    seed = 0
    env = uav_swarm_v0.parallel_env(scenario="explore_20x30")
    obs, infos = env.reset(seed=seed)
    pol = make_policy("gmp_paper", seed=seed)
    pol.reset(env.unwrapped.brief, obs, infos)
    victim = int(np.argmax([len(r) for r in pol.debug_state()["routes"]]))
    faults = [{"agent": victim, "time_s": 10.0}]
    paper, _ = run_episode("gmp_paper", "explore_20x30", seed, faults=faults, max_steps=1800)
    replan, pol = run_episode("gmp_paper_replan", "explore_20x30", seed, faults=faults,
                              max_steps=1800)
    goal = env.unwrapped.brief.coverage_goal
    assert not paper["success"] and paper["coverage"] < goal
    assert replan["success"] and replan["coverage"] >= goal and replan["collisions"] == 0
    assert pol.debug_state()["lost"] == [f"uav_{victim}"]


def test_lossy_network_mission_still_ends():
    m, pol = run_episode("gmp_paper_replan", "find_target_9x10", 2, comms_latency_s=0.2,
                         comms_loss_prob=0.3)
    assert m["success"] and m["collisions"] == 0
    assert pol.channel.stats.dropped > 0  # the loss was real


def test_two_d_mode_actions_have_three_values():
    env = uav_swarm_v0.parallel_env(scenario="find_target_9x10", mode="2d")
    obs, infos = env.reset(seed=0)
    pol = make_policy("gmp_paper", seed=0)
    pol.reset(env.unwrapped.brief, obs, infos)
    acts = pol.act(obs, infos)
    assert set(acts) == set(obs) and all(a.shape == (3,) for a in acts.values())
