"""Shared pytest set-up: Hypothesis profiles and the fixtures several test modules use.

Hypothesis runs derandomised (the same examples on every run, so CI cannot flake) and writes no
example database into the checkout. ``HYPOTHESIS_PROFILE=explore`` draws fresh random examples
(what a developer runs locally to hunt for new failures).

Fixtures (test modules never import each other, nor this file: they ask for these by name):

* ``make_brief`` — a factory of small hand-built `MissionBrief` objects (9 x 10 m zone, two
  drones, ``ObsLayout(16, 3)``); keywords override any field. ``gmp_brief``: the same with one
  obstacle mid-zone and six mission points.
* ``play`` — ``play(name, scenario, seed, **overrides)`` runs the registered team ``name`` for one
  episode through the env, each party fed only its own data (`TeamRun`), and returns
  ``(episode_metrics, run, env)``; ``team=`` plays a `Team` object instead of a name.
* ``amp_harness`` — an `AgentMissionPlanner` driven by a point-mass stand-in for the env
  (`AmpHarness`): ``setup(mission)`` and ``run(amp, drone, t0, seconds)``.

The tests folder is put on ``sys.path`` so that ``hostile_teams`` (the attackers of the isolation
tests) is importable by name in the isolated runner's worker processes.
"""

from __future__ import annotations

import functools
import math
import os
import sys

import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False, database=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def _make_brief(mission="explore", takeoff=((1.0, 0.5), (8.0, 0.5)), **kw):
    """A `MissionBrief` on a 9 x 10 m zone with one drone per ``takeoff`` point; ``kw``
    overrides any field (``agents`` and ``takeoff_points`` follow ``takeoff`` unless given)."""
    from swarmzoo.envs.brief import CameraModel, MissionBrief
    from swarmzoo.envs.observation_layout import ObsLayout

    d = {
        "mission": mission,
        "zone_size": (9.0, 10.0),
        "agents": tuple(f"uav_{i}" for i in range(len(takeoff))),
        "takeoff_points": np.array(takeoff, dtype=np.float64).reshape(-1, 2),
        "obstacles": np.zeros((0, 3)),
        "cruise_altitude_m": 1.3,
        "camera": CameraModel(),
        "dt": 0.1,
        "max_steps": 3000,
        "drone_radius_m": 0.3,
        "max_speed_mps": 1.0,
        "max_vz_mps": 0.7,
        "max_yaw_rate_rps": math.pi / 2,
        "max_accel_mps2": 2.0,
        "home_radius_m": 0.5,
        "coverage_goal": 0.95,
        "n_mission_points": 4,
        "obs_layout": ObsLayout(16, 3),
    }
    d.update(kw)
    return MissionBrief(**d)


@pytest.fixture(scope="session")
def make_brief():
    """The brief factory: ``make_brief(mission="explore", takeoff=((1, 0.5), (8, 0.5)), **kw)``."""
    return _make_brief


@pytest.fixture(scope="session")
def gmp_brief(make_brief):
    """``make_brief`` with one obstacle mid-zone, at (4.5, 5), and six mission points: the
    briefs the GMP and paper-fidelity tests hand-check plans on."""
    return functools.partial(make_brief, obstacles=np.array([[4.5, 5.0, 0.2]]), n_mission_points=6)


class Drone:
    """A point-mass stand-in for the env: builds observations by the brief's layout."""

    def __init__(self, brief, xy):
        self.b = brief
        self.layout = brief.obs_layout
        self.pos = np.array([xy[0], xy[1], 0.0])
        self.vel = np.zeros(3)
        self.yaw = 0.0
        self.state = "landed"
        self.target = None  # (dx, dy, dz) when visible
        self.mates = []

    def obs(self):
        from swarmzoo.envs.observation_layout import FLIGHT_STATES

        lay = self.layout
        o = np.zeros(lay.size, dtype=np.float32)
        o[lay.slices["pos"]] = self.pos
        o[lay.slices["yaw"]] = self.yaw
        o[lay.slices["vel"]] = self.vel
        o[lay.slices["flight_state"]] = np.eye(4)[FLIGHT_STATES.index(self.state)]
        o[lay.slices["lidar"]] = 4.0
        tm = np.zeros((3, 4))
        for i, m in enumerate(self.mates[:3]):
            tm[i] = [*m, 1.0]
        o[lay.slices["teammates"]] = tm.ravel()
        if self.target is not None:
            o[lay.slices["target"]] = [1.0, *self.target]
        return o

    def apply(self, act):
        b, dt = self.b, self.b.dt
        if self.state == "landed":
            if act[2] > 0:
                self.state = "flying"
            else:
                return
        cmd = np.array([act[0] * b.max_speed_mps, act[1] * b.max_speed_mps, act[2] * b.max_vz_mps])
        dv = np.clip(cmd - self.vel, -b.max_accel_mps2 * dt, b.max_accel_mps2 * dt)
        self.vel = self.vel + dv
        self.pos = self.pos + self.vel * dt
        self.yaw = (self.yaw + act[3] * b.max_yaw_rate_rps * dt + math.pi) % (2 * math.pi) - math.pi
        if self.pos[2] <= 0.0:
            self.pos[2], self.vel[:] = 0.0, 0.0
            self.state = "landed"


class LossyLoopback:
    """A `Loopback` that drops each message with probability ``loss`` (seeded): the AMP tests'
    stand-in for a lossy env link."""

    def __init__(self, latency: float, loss: float, seed: int) -> None:
        from swarmzoo.planners.radio import Loopback

        self.inner, self.loss = Loopback(latency), loss
        self.rng = np.random.default_rng(seed)

    def send(self, msg, now):
        if self.rng.random() < self.loss:
            return False
        return self.inner.send(msg, now)

    def receive(self, dest, now):
        return self.inner.receive(dest, now)


class AmpHarness:
    """``uav_0``'s AMP on a find-target brief (drones at (1, 1) and (8, 1), one obstacle at
    (3, 3)), flying a `Drone`; the tests play the GMP by hand on the channel."""

    Drone = Drone

    def brief(self, **kw):
        kw = {"obstacles": np.array([[3.0, 3.0, 0.2]]), **kw}
        return _make_brief("find_target", takeoff=((1.0, 1.0), (8.0, 1.0)), **kw)

    @property
    def layout(self):
        return self.brief().obs_layout

    def setup(self, mission=None, latency=0.0, loss=0.0, seed=0):
        """(brief, channel, amp, drone); ``mission`` (if any) is sent to ``uav_0`` at t = 0."""
        from swarmzoo.planners.amp import AgentMissionPlanner
        from swarmzoo.planners.messages import MissionAssigned
        from swarmzoo.planners.paths import PathPlanner
        from swarmzoo.planners.radio import Loopback

        b = self.brief()
        ch = Loopback(latency) if not loss else LossyLoopback(latency, loss, seed)
        planner = PathPlanner(b.obstacles, b.zone_size, b.drone_radius_m + 0.2)
        amp = AgentMissionPlanner("uav_0", b, ch, planner)
        drone = Drone(b, (1.0, 1.0))
        if mission is not None:
            ch.send(MissionAssigned("gcs", "uav_0", 0.0, mission), 0.0)
        return b, ch, amp, drone

    @staticmethod
    def run(amp, drone, t0, seconds, dt=0.1, until=None):
        """Step the AMP and the drone for ``seconds`` (or until ``until()``); returns the time."""
        t = t0
        for _ in range(round(seconds / dt)):
            drone.apply(amp.step(drone.obs(), t))
            t = round(t + dt, 6)
            if until is not None and until():
                break
        return t


@pytest.fixture(scope="session")
def amp_harness():
    """The AMP test harness (`AmpHarness`)."""
    return AmpHarness()


def _play(name, scenario, seed, team=None, max_steps=None, **overrides):
    from swarmzoo.baselines.registry import make_team
    from swarmzoo.baselines.team_run import TeamRun, env_overrides, party_seeds
    from swarmzoo.envs import uav_swarm_v2

    team = team if team is not None else make_team(name)
    env = uav_swarm_v2.parallel_env(scenario=scenario, **env_overrides(team, overrides))
    obs, infos = env.reset(seed=seed)
    run = TeamRun(team, party_seeds(seed, list(obs), env.n))
    run.reset(env.brief, obs, infos)
    steps = 0
    while env.agents and (max_steps is None or steps < max_steps):
        obs, _r, _te, _tr, infos = env.step(run.act({a: obs[a] for a in env.agents}, infos))
        steps += 1
    return env.episode_metrics(), run, env


@pytest.fixture(scope="session")
def play():
    """Play one episode of a registered team (`_play`)."""
    return _play
