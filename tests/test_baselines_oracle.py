"""``oracle_published_target``: a reference team, built with the scenario file's published target,
that flies there and back; it succeeds without a collision and never beats the lower bound."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from swarmzoo.baselines import published_target_oracle as oracle
from swarmzoo.baselines.registry import REFERENCE_POLICIES, list_policies, make_team
from swarmzoo.envs import load_scenario, uav_swarm_v2
from swarmzoo.eval.runner import run_episode
from swarmzoo.eval.secret_seeds import SecretSeeds

NAME = oracle.NAME
SECRET = SecretSeeds(base=3, salt="91" * 16)


def _factory(scenario):
    return functools.partial(make_team, target=load_scenario(scenario).target)


def test_a_reference_team_outside_the_policy_list():
    assert NAME in REFERENCE_POLICIES and NAME not in list_policies()
    team = make_team(NAME, target=(2.0, 7.0, 1.3))
    assert team.name == NAME and team.make_station is None and dict(team.env_options) == {}
    with pytest.raises(ValueError, match="needs target"):
        make_team(NAME)
    with pytest.raises(ValueError, match="three finite numbers"):
        make_team(NAME, target=(1.0, float("nan"), 1.3))
    with pytest.raises(ValueError, match="did you mean 'oracle_published_target'"):
        make_team("oracle_published_targt")


@pytest.mark.parametrize("seed", SECRET.episode_seeds("find_target_9x10", 3))
def test_it_finds_the_published_target_and_lands_no_faster_than_the_bound(seed):
    rec = run_episode(NAME, "find_target_9x10", seed, policy_factory=_factory("find_target_9x10"))
    assert rec.success and rec.collisions == 0 and rec.drones_lost == 0, rec
    assert rec.violation == "" and rec.fault == ""
    assert rec.mission_time_s > rec.lower_bound_s > 0 and rec.gap > 1.0


def test_only_the_drone_nearest_the_target_flies_around_the_obstacles():
    env = uav_swarm_v2.parallel_env(scenario="find_target_20x20")
    env.reset(seed=SECRET.episode_seeds("find_target_20x20", 1)[0])
    brief = env.unwrapped.brief
    target = np.asarray(load_scenario("find_target_20x20").target)
    finder = oracle.finder_of(brief, target)
    d = np.hypot(*(brief.takeoff_points - target[:2]).T)
    assert finder == brief.agents[int(np.argmin(d))]
    drone = oracle.OracleDrone(finder, target)
    drone.reset(brief, None, {})
    assert drone.planner.last_reachable
    for a, b in zip(drone.path_out[1:-1], drone.path_out[2:]):  # the planned legs are free
        assert drone.planner.is_segment_free(a, b)
    r = oracle.standoff_radius(brief, target)
    assert 0 < r <= oracle.STANDOFF_FRACTION * brief.camera.detection_range_m
    assert np.hypot(*(drone.aim - target[:2])) == pytest.approx(r)


def test_isolated_and_on_a_marker_seen_from_one_side():
    scenario = "find_target_20x20_harsh_camera"  # the marker is read within 60° of +x only
    seed = SECRET.episode_seeds(scenario, 1)[0]
    rec = run_episode(
        NAME,
        scenario,
        seed,
        policy_factory=_factory(scenario),
        isolation="process",
        secret=SECRET,
    )
    assert rec.success and rec.collisions == 0 and rec.fault == "", rec
    assert rec.mission_time_s > rec.lower_bound_s
