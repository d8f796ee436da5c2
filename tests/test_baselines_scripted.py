"""End-to-end: the scripted policies in the real env (few, short episodes)."""

import dataclasses

import numpy as np
import pytest
from swarmzoo.baselines.protocol import PartyPolicy, Team
from swarmzoo.baselines.registry import POLICIES, list_policies, make_team
from swarmzoo.baselines.team_run import TeamRun, env_overrides, party_seeds
from swarmzoo.envs import uav_swarm_v2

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


@pytest.fixture
def run_episode(play):
    def run(policy_name, scenario, seed, **overrides):
        m, run, _env = play(policy_name, scenario, seed, **overrides)
        return m, run.parties.get("gcs", run)

    return run


def test_registry_names_and_errors():
    assert NAMES <= set(list_policies()) and list_policies() == sorted(POLICIES)
    with pytest.raises(ValueError, match="did you mean 'gmp_paper'"):
        make_team("gmp_papr")
    for name in NAMES:
        team = make_team(name)
        assert isinstance(team, Team) and team.name == name
        assert isinstance(team.party("uav_0", 1), PartyPolicy)
        assert isinstance(team.party("gcs", 1), PartyPolicy)


TABLE_I = ("find_target_9x10", "find_target_20x20", "explore_20x30")


@pytest.mark.parametrize("scenario", TABLE_I)
@pytest.mark.parametrize("seed", [0, 1])
def test_gmp_paper_succeeds_without_collisions_on_table_i(run_episode, scenario, seed):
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
    team = make_team(policy_name)
    env = uav_swarm_v2.parallel_env(scenario=scenario, **env_overrides(team, {}))
    obs, infos = env.reset(seed=seed)
    run = TeamRun(team, party_seeds(seed, list(obs), env.n))
    run.reset(env.brief, obs, infos)
    out = []
    while env.agents:
        act = run.act(obs, infos)
        out.append(b"".join(a.encode() + act[a].tobytes() for a in sorted(act)))
        obs, _r, _te, _tr, infos = env.step(act)
    return out


def test_gmp_paper_is_deterministic_per_seed_bit_for_bit():
    a = record_actions("gmp_paper", "find_target_9x10", 3)
    assert a == record_actions("gmp_paper", "find_target_9x10", 3)
    assert a != record_actions("gmp_paper", "find_target_9x10", 4)


def test_random_never_succeeds(run_episode):
    for seed in (0, 1):
        m, _ = run_episode("random", "find_target_9x10", seed)
        assert not m["success"]


def test_one_drone_failing_paper_short_replan_reaches_goal(run_episode, play):
    # The drone with the most mission points fails at 10 s (early, mid-mission).
    seed = 0
    _m, pol = run_episode("gmp_paper", "explore_20x30", seed, max_steps=3)
    victim = int(np.argmax([len(r) for r in pol.debug_state()["routes"]]))
    faults = [{"agent": victim, "time_s": 10.0}]
    paper, _ = run_episode("gmp_paper", "explore_20x30", seed, faults=faults, max_steps=1800)
    replan, pol = run_episode(
        "gmp_paper_replan", "explore_20x30", seed, faults=faults, max_steps=1800
    )
    goal = pol.brief.coverage_goal
    assert not paper["success"] and paper["coverage"] < goal
    assert replan["success"] and replan["coverage"] >= goal and replan["collisions"] == 0
    # The failed drone sent nothing more: the GMP learned of it from its silence.
    assert pol.debug_state()["lost"] == [f"uav_{victim}"]
    assert any("heartbeat timeout" in text for _, text in pol.gmp.events)


def test_lossy_network_mission_still_ends(play):
    m, _run, env = play(
        "gmp_paper_replan", "find_target_9x10", 2, comms_latency_s=0.2, comms_loss_prob=0.3
    )
    assert m["success"] and m["collisions"] == 0
    assert env.channel_stats().packets_lost > 0  # the env dropped packets


def test_lossy_explore_scenario_ends_for_the_paper_gmp(play):
    m, run, env = play("gmp_paper", "explore_20x30_lossy", 0)
    assert run.brief.comms.loss_prob == pytest.approx(0.3)
    assert env.channel_stats().packets_lost > 0
    assert m["success"] and m["collisions"] == 0


@pytest.mark.xfail(
    strict=True,
    reason="known bug: over the env's lossy channel, false lost alarms at a 2.5 s heartbeat "
    "timeout hand points over and back until two drones' re-planned legs meet and they crash "
    "(seed 3: 2 of 6 drones); the re-planning does not deconflict yet",
)
def test_false_lost_alarms_do_not_break_the_mission():
    # A 2.5 s heartbeat timeout at 30 % loss raises false "lost" alarms on healthy drones:
    # their points are handed over and taken back, and the mission still succeeds.
    team = make_team("gmp_paper_replan")
    env = uav_swarm_v2.parallel_env(
        scenario="explore_20x30", comms_latency_s=0.2, comms_loss_prob=0.3, packets=True
    )
    obs, infos = env.reset(seed=3)
    run = TeamRun(team, party_seeds(3, list(obs), env.n))
    run.reset(env.brief, obs, infos)
    gmp = run.parties["gcs"].gmp
    gmp.heartbeat_timeout_s = 2.5
    while env.agents:
        obs, _r, _te, _tr, infos = env.step(run.act(obs, infos))
    m = env.episode_metrics()
    assert any("heard from again" in text for _, text in gmp.events)
    assert m["success"] and m["collisions"] == 0


def test_bad_input_gives_clear_errors():
    with pytest.raises(TypeError, match="gmp_params"):
        make_team("gmp_paper", speed=2.0)  # the error lists what is allowed
    with pytest.raises(TypeError, match="unknown keyword"):
        make_team("random", strategy=None)
    for name in ("gmp_paper", "random"):
        with pytest.raises(RuntimeError, match="before reset"):
            make_team(name).party("uav_0", 0).act(np.zeros(3), {})
    with pytest.raises(RuntimeError, match="before reset"):
        make_team("gmp_paper").party("gcs", 0).act(np.zeros(3), {})
    team = make_team("gmp_paper")
    env = uav_swarm_v2.parallel_env(scenario="find_target_9x10", packets=True)
    obs, infos = env.reset(seed=0)
    brief = env.brief
    drone = team.party("uav_0", 0)
    drone.reset(brief, obs["uav_0"], infos["uav_0"])
    with pytest.raises(ValueError, match="shape"):
        drone.act(obs["uav_0"][:5], {})
    with pytest.raises(ValueError, match="not a drone"):
        team.party("uav_7", 0).reset(brief, obs["uav_0"], {})
    station = team.party("gcs", 0)
    with pytest.raises(ValueError, match="n_mission_points"):
        station.reset(dataclasses.replace(brief, n_mission_points=0), obs["gcs"], {})
    with pytest.raises(ValueError, match="agents"):
        team.party("gcs", 0).reset(
            dataclasses.replace(brief, agents=(), takeoff_points=np.zeros((0, 2))), obs["gcs"], {}
        )
    plain = uav_swarm_v2.parallel_env(scenario="find_target_9x10")  # no packets: no link
    pobs, _ = plain.reset(seed=0)
    with pytest.raises(ValueError, match="packets=True"):
        team.party("uav_0", 0).reset(plain.brief, pobs["uav_0"], {})


def test_two_d_mode_actions_have_three_moves(play):
    team = make_team("gmp_paper")
    env = uav_swarm_v2.parallel_env(scenario="find_target_9x10", mode="2d", packets=True)
    obs, infos = env.reset(seed=0)
    run = TeamRun(team, party_seeds(0, list(obs), env.n))
    run.reset(env.brief, obs, infos)
    acts = run.act(obs, infos)
    assert set(acts) == set(obs)
    assert all(acts[a].shape == env.action_space(a).shape for a in acts)
    assert env.act_layout.slices["move"] == slice(0, 3)
