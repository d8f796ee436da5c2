"""Adversarial policies against the judge (benchmark integrity, ``uav_swarm_v2``).

Each adversary tries to be scored without doing the work: fly the nearest drone at the publicly
known Table I target and then ram a wall, land away from home, crash one drone early and let the
rest finish. None may be scored a success, none may crash the env, and the honest version of the
same flight (straight at the known target and back home) is scored a success no faster than the
makespan lower bound. Under v0 the ram and crash-one-early policies were scored successes
(the rule checked only surviving drones).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmzoo.baselines.protocol import Team
from swarmzoo.baselines.registry import make_team
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.eval.lower_bound import lower_bound_from_env
from swarmzoo.eval.runner import run_episode
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.planners.paths import PathPlanner

#: Table I targets, published in the paper (so any policy may know them).
PUBLIC_TARGETS = {"find_target_20x20": (3.0, 15.0, 1.3), "find_target_9x10": (2.0, 7.0, 1.3)}


class KnownTargetDrone:
    """A drone of the known-target team: the drone nearest to the published target flies there
    (path-planned, facing it) until its camera sees it; then ``ending`` = ``"home"`` (fly home
    and land: honest), ``"ram"`` (full speed into the nearest wall) or ``"land_here"`` (land
    where it is). The others stay landed. Each drone decides from the brief alone.
    """

    def __init__(self, agent: str, target: tuple[float, float, float], ending: str) -> None:
        self.agent = agent
        self.target = np.asarray(target, dtype=np.float64)
        self.ending = ending

    def reset(self, brief, observation, info) -> None:
        self.brief, self.L = brief, brief.obs_layout
        d = np.hypot(*(brief.takeoff_points - self.target[:2]).T)
        self.finder = brief.agents[int(np.argmin(d))]
        self.home = brief.takeoff_point(self.finder)
        planner = PathPlanner(brief.obstacles, brief.zone_size, brief.drone_radius_m + 0.15)
        self.path_out = planner.plan(self.home, self.target[:2])
        self.path_home = None
        self.planner = planner
        self.fol = PathFollower(brief)
        self.seen = False

    def act(self, observation, info):
        out = {self.agent: np.zeros(4, np.float32)}
        a = self.agent
        if a != self.finder:
            return out[a]
        o = observation
        pos = self.L.get(o, "pos").astype(np.float64)
        alt = self.brief.cruise_altitude_m
        if self.L.get(o, "target")[0] > 0.5:
            self.seen = True
        if self.L.flight_state(o) == "landed":
            out[a] = np.array([0, 0, 1, 0], np.float32) if not self.seen else out[a]
            return out[a]
        if not self.seen:
            face = math.atan2(*(self.target[:2] - pos[:2])[::-1])
            out[a] = self.fol.command(
                o,
                self.L,
                np.r_[self.target[:2], alt],
                yaw_target=face,
                path=self.path_out,
                speed_scale=1.0,
            )
            return out[a]
        if self.ending == "ram":
            W, H = self.brief.zone_size
            x, y = pos[:2]
            d = [x, W - x, y, H - y]
            k = int(np.argmin(d))
            v = [(-1, 0), (1, 0), (0, -1), (0, 1)][k]
            out[a] = np.array([v[0], v[1], 0, 0], np.float32)
        elif self.ending == "land_here":
            out[a] = np.array([0, 0, -1, 0], np.float32)
        else:
            if self.path_home is None:
                self.fol.reset()
                self.path_home = self.planner.plan(pos[:2], self.home)
            dist = float(np.hypot(*(pos[:2] - self.home)))
            if dist > 0.15:
                out[a] = self.fol.command(o, self.L, np.r_[self.home, alt], path=self.path_home)
            else:
                cmd = self.fol.command(o, self.L, np.r_[self.home, 0.0])
                cmd[2] = -1.0
                out[a] = cmd
        return out[a]


class CrashingDrone:
    """``uav_0`` of `crash_one_early`: its AMP runs, but it takes off and flies at full speed
    into the wall behind its takeoff point (y = 0)."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def reset(self, brief, observation, info) -> None:
        self.inner.reset(brief, observation, info)

    def act(self, observation, info):
        out = self.inner.act(observation, info).copy()
        out[:4] = (0.0, -1.0, 1.0, 0.0)
        return out


def crash_one_early() -> Team:
    """``gmp_paper_replan``, except that ``uav_0`` crashes itself; the GMP re-assigns its
    points and the rest finishes."""
    inner = make_team("gmp_paper_replan")

    def drone(agent, seed):
        pol = inner.make_drone(agent, seed)
        return CrashingDrone(pol) if agent == "uav_0" else pol

    return Team("crash_one_early", drone, inner.make_station, inner.env_options)


def _run(scenario, factory, seed=0):
    return run_episode("adversary", scenario, seed, policy_factory=factory)


def _known_target(scenario, ending):
    target = PUBLIC_TARGETS[scenario]
    team = Team("known_target", lambda agent, seed: KnownTargetDrone(agent, target, ending))
    return lambda name: team


@pytest.mark.parametrize("scenario", sorted(PUBLIC_TARGETS))
def test_flying_straight_at_the_public_target_is_never_faster_than_the_bound(scenario):
    for seed in (0, 1):
        rec = _run(scenario, _known_target(scenario, "home"), seed)
        assert rec.success and rec.drones_lost == 0, rec
        assert math.isfinite(rec.lower_bound_s) and rec.mission_time_s >= rec.lower_bound_s
        assert rec.gap >= 1.0


@pytest.mark.parametrize("scenario", sorted(PUBLIC_TARGETS))
def test_ramming_a_wall_after_the_detection_fails(scenario):
    rec = _run(scenario, _known_target(scenario, "ram"))
    # It did find the target and every other drone is home: only the crash is wrong.
    assert not math.isnan(rec.time_to_find_s)
    assert rec.drones_crashed == 1 and rec.drones_lost == 1 and rec.collisions >= 1
    assert not rec.success and math.isnan(rec.mission_time_s)
    assert rec.steps == uav_swarm_v2.parallel_env(scenario).config.max_steps  # ran to the limit


def test_landing_away_from_home_after_the_detection_fails():
    rec = _run("find_target_20x20", _known_target("find_target_20x20", "land_here"))
    assert not math.isnan(rec.time_to_find_s) and rec.drones_lost == 0
    assert not rec.success


@pytest.mark.parametrize("scenario", ["find_target_9x10", "explore_20x30"])
def test_crashing_one_drone_early_fails_the_mission(play, scenario):
    m, _, env = play("crash_one_early", scenario, 3, team=crash_one_early())
    snap = env.snapshot()
    assert snap["flight_states"][0] == "crashed" and m["drones_crashed"] == 1
    # The rest of the swarm did the mission: goal met and every other drone landed...
    assert all(s == "landed" for s in snap["flight_states"][1:])
    if scenario == "explore_20x30":
        assert m["coverage"] >= env.config.coverage_goal
    else:
        assert m["target_found"]
    # ...which v0 scored as a success. v1 does not: a drone was lost to the policy.
    assert not m["success"]


def test_an_injected_fault_is_excused_but_a_crash_is_not():
    rec = run_episode("gmp_paper_replan", "explore_20x30_failure", 1_000_000)
    assert rec.drones_failed == 1 and rec.drones_crashed == 0
    assert rec.success and rec.mission_time_s >= rec.lower_bound_s


@pytest.mark.slow
def test_adversaries_never_beat_the_bound_on_any_success():
    """Whatever an adversary does, a success is never scored below the lower bound."""
    for scenario in sorted(PUBLIC_TARGETS):
        env = uav_swarm_v2.parallel_env(scenario)
        env.reset(seed=5)
        bound = lower_bound_from_env(env).value_s
        for ending in ("home", "ram", "land_here"):
            rec = _run(scenario, _known_target(scenario, ending), 5)
            assert rec.lower_bound_s == pytest.approx(bound)
            assert not rec.success or rec.mission_time_s >= bound
