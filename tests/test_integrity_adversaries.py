"""Adversarial policies against the judge (benchmark integrity, ``uav_swarm_v1``).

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
from swarmzoo.baselines.registry import make_policy
from swarmzoo.envs import uav_swarm_v1
from swarmzoo.eval.lower_bound import lower_bound_from_env
from swarmzoo.eval.runner import run_episode
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.planners.paths import PathPlanner

#: Table I targets, published in the paper (so any policy may know them).
PUBLIC_TARGETS = {"find_target_20x20": (3.0, 15.0, 1.3), "find_target_9x10": (2.0, 7.0, 1.3)}


class KnownTargetPolicy:
    """The drone nearest to the published target flies there (path-planned, facing it) until
    its camera sees it; then ``ending`` = ``"home"`` (fly home and land: honest), ``"ram"``
    (full speed into the nearest wall) or ``"land_here"`` (land where it is). Others stay landed.
    """

    def __init__(self, target: tuple[float, float, float], ending: str) -> None:
        self.target = np.asarray(target, dtype=np.float64)
        self.ending = ending

    def reset(self, brief, observations, infos) -> None:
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

    def act(self, observations, infos):
        out = {a: np.zeros(4, np.float32) for a in observations}
        a = self.finder
        if a not in observations:
            return out
        o = observations[a]
        pos = self.L.get(o, "pos").astype(np.float64)
        alt = self.brief.cruise_altitude_m
        if self.L.get(o, "target")[0] > 0.5:
            self.seen = True
        if self.L.flight_state(o) == "landed":
            out[a] = np.array([0, 0, 1, 0], np.float32) if not self.seen else out[a]
            return out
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
            return out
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
        return out


class CrashOneEarlyPolicy:
    """``gmp_paper_replan``, except that ``uav_0`` takes off and flies at full speed into the wall
    behind its takeoff point (y = 0); the GMP re-assigns its points and the rest finishes."""

    def __init__(self, seed: int) -> None:
        self.inner = make_policy("gmp_paper_replan", seed=seed)

    def reset(self, brief, observations, infos) -> None:
        self.inner.reset(brief, observations, infos)

    def act(self, observations, infos):
        out = self.inner.act(observations, infos)
        if "uav_0" in observations:
            out["uav_0"] = np.array([0.0, -1.0, 1.0, 0.0], np.float32)
        return out


def _run(scenario, factory, seed=0):
    return run_episode("adversary", scenario, seed, policy_factory=factory)


def _known_target(scenario, ending):
    return lambda name, seed=0: KnownTargetPolicy(PUBLIC_TARGETS[scenario], ending)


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
    assert rec.steps == uav_swarm_v1.parallel_env(scenario).config.max_steps  # ran to the limit


def test_landing_away_from_home_after_the_detection_fails():
    rec = _run("find_target_20x20", _known_target("find_target_20x20", "land_here"))
    assert not math.isnan(rec.time_to_find_s) and rec.drones_lost == 0
    assert not rec.success


@pytest.mark.parametrize("scenario", ["find_target_9x10", "explore_20x30"])
def test_crashing_one_drone_early_fails_the_mission(scenario):
    env = uav_swarm_v1.parallel_env(scenario)
    obs, infos = env.reset(seed=3)
    pol = CrashOneEarlyPolicy(seed=11)
    pol.reset(env.brief, obs, infos)
    while env.agents:
        obs, _r, _te, _tr, infos = env.step(pol.act(obs, infos))
    m = env.episode_metrics()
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
        env = uav_swarm_v1.parallel_env(scenario)
        env.reset(seed=5)
        bound = lower_bound_from_env(env).value_s
        for ending in ("home", "ram", "land_here"):
            rec = _run(scenario, _known_target(scenario, ending), 5)
            assert rec.lower_bound_s == pytest.approx(bound)
            assert not rec.success or rec.mission_time_s >= bound
