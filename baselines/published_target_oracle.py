"""``oracle_published_target``: the flight that knowing a published target buys (a reference).

The Table I Find Target scenarios fix the target where the paper puts it (their YAML's
``target:``), so anyone who reads the paper knows it. This team shows what that knowledge is
worth: the drone whose takeoff point is nearest the target takes off and flies toward it at the
cruise altitude (around the brief's obstacles, `swarmzoo.planners.paths.PathPlanner`: the straight
line where it is clear), facing it, until its camera reads the marker; then it flies home and lands
straight down over its takeoff point. The other drones stay landed. It stops short of the target
(`standoff_radius`); where it arrives there without having read the marker (one read only within
some angle of its normal, a direction the brief does not give), it circles the target at that
radius, facing it, until it reads it.

It is no policy for an unknown target: the leaderboard runs it only on scenarios whose target is
published, as a reference row beside the lower bound, and ranks it nowhere. The target reaches it
only through the factory (``make_team("oracle_published_target", target=(x, y, z))``), which the
evaluation fills from the scenario file's published ``target``, never from the env.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from swarmzoo.baselines.protocol import Team, drone_action
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.planners.paths import PathPlanner

NAME = "oracle_published_target"
#: Path clearance beyond the drone's hull (m).
CLEARANCE_MARGIN_M = 0.15
#: The standoff from the target: this fraction of the camera's range (`standoff_radius`).
STANDOFF_FRACTION = 0.5
#: The least standoff (m), whatever the obstacles.
MIN_STANDOFF_M = 0.3
#: The finder has arrived at its standoff point this close to it (m).
ARRIVED_M = 0.2
#: While circling, the goal leads the drone's bearing from the target by this angle (rad).
CIRCLE_LEAD_RAD = 0.5
#: The drone lands once this close to its takeoff point (m).
HOME_TOLERANCE_M = 0.15
#: Horizontal gain (1/s) that holds the landing drone over its takeoff point.
LANDING_GAIN = 1.5


def finder_of(brief: MissionBrief, target: np.ndarray) -> str:
    """The drone whose takeoff point is nearest the target (the first such, on a tie)."""
    d = np.hypot(*(np.asarray(brief.takeoff_points, dtype=np.float64) - target[:2]).T)
    return brief.agents[int(np.argmin(d))]


def standoff_radius(brief: MissionBrief, target: np.ndarray) -> float:
    """How far from the target the finder stops (and circles): `STANDOFF_FRACTION` of the camera's
    range, less where an obstacle's surface is nearer than that plus the drone's clearance."""
    r = STANDOFF_FRACTION * brief.camera.detection_range_m
    obs = np.asarray(brief.obstacles, dtype=np.float64).reshape(-1, 3)
    if len(obs):
        gap = np.hypot(*(obs[:, :2] - target[:2]).T) - obs[:, 2]
        r = min(r, float(gap.min()) - brief.drone_radius_m - CLEARANCE_MARGIN_M)
    return max(r, MIN_STANDOFF_M)


def _bearing(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


class OracleDrone:
    """One drone of the oracle team (see the module docstring); decides from the brief, the
    published target and its own observation."""

    def __init__(self, agent: str, target: np.ndarray) -> None:
        self.agent, self.target = agent, target

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict) -> None:
        self.brief, self.L = brief, brief.obs_layout
        self.finder = finder_of(brief, self.target) == self.agent
        self.home = np.asarray(brief.takeoff_point(self.agent), dtype=np.float64)
        self.planner = PathPlanner(
            brief.obstacles, brief.zone_size, brief.drone_radius_m + CLEARANCE_MARGIN_M
        )
        self.radius = standoff_radius(brief, self.target)
        a = _bearing(self.home - self.target[:2])
        self.aim = self.target[:2] + self.radius * np.array([math.cos(a), math.sin(a)])
        self.path_out = self.planner.plan(self.home, self.aim)
        self.path_home: np.ndarray | None = None
        self.follower = PathFollower(brief)
        self.seen = self.circling = self.landing = False

    def _move(self, cmd: np.ndarray) -> np.ndarray:
        """A ``[vx, vy, vz, yaw_rate]`` command as this brief's action (no vz in 2d)."""
        move = np.delete(cmd, 2) if self.brief.mode == "2d" else cmd
        return drone_action(self.brief, move.astype(np.float32))

    def act(self, observation: np.ndarray, info: dict) -> np.ndarray:
        o = observation
        if not self.finder:
            return self._move(np.zeros(4))
        self.seen = self.seen or bool(self.L.get(o, "target")[0] > 0.5)
        if self.L.flight_state(o) == "landed":
            return self._move(np.array([0.0, 0.0, 0.0 if self.seen else 1.0, 0.0]))
        pos = self.L.get(o, "pos").astype(np.float64)[:2]
        return self._move(self._home(o, pos) if self.seen else self._search(o, pos))

    def _search(self, o: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Toward the standoff point, facing the target; there, around the target."""
        alt, t = self.brief.cruise_altitude_m, self.target[:2]
        face = _bearing(t - pos)
        self.circling = self.circling or float(np.hypot(*(pos - self.aim))) <= ARRIVED_M
        if not self.circling:
            goal = np.r_[self.aim, alt]
            return self.follower.command(o, self.L, goal, yaw_target=face, path=self.path_out)
        a = _bearing(pos - t) + CIRCLE_LEAD_RAD
        goal = np.r_[t + self.radius * np.array([math.cos(a), math.sin(a)]), alt]
        return self.follower.command(o, self.L, goal, yaw_target=face)

    def _home(self, o: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Home at the cruise altitude, then straight down over the takeoff point."""
        if self.path_home is None:
            self.follower.reset()
            self.path_home = self.planner.plan(pos, self.home)
        self.landing = self.landing or float(np.hypot(*(pos - self.home))) <= HOME_TOLERANCE_M
        if not self.landing:
            goal = np.r_[self.home, self.brief.cruise_altitude_m]
            return self.follower.command(o, self.L, goal, path=self.path_home)
        # Holding the spot by itself: teammates parked beside it do not push it off.
        hold = LANDING_GAIN * (self.home - pos) / self.brief.max_speed_mps
        return np.r_[np.clip(hold, -1.0, 1.0), -1.0, 0.0]


def make_oracle_published_target(target: Sequence[float] | None = None) -> Team:
    """The oracle team for the published target ``(x, y, z)`` (see the module docstring)."""
    if target is None:
        raise ValueError(
            f"{NAME}: needs target=(x, y, z), the scenario's published target; it runs only on "
            "scenarios whose file fixes the target (the Table I Find Target rows)"
        )
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f"{NAME}: target must be three finite numbers (x, y, z), got {target!r}")
    t.setflags(write=False)
    return Team(NAME, lambda agent, seed: OracleDrone(agent, t))
