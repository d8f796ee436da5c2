"""The `MissionBrief`: what a swarm is told before a mission starts.

The brief is the only description of the world that planners and policies receive at reset
(DESIGN.md, "Contracts"). It carries the mission zone, the takeoff points, the *known* obstacle
map (the paper's obstacles carry visual markers and are mapped), the flight envelope and the
camera model. It never carries the target's position, the scenario's id or name, or the seed
(v0 carried ``scenario_id``, from which a registered scenario's fixed target followed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swarmzoo.envs.observation_layout import ObsLayout

MISSIONS = ("find_target", "explore")
MODES = ("2.5d", "2d")


@dataclass(frozen=True)
class CameraModel:
    """Forward-looking camera of the Parrot AR.Drone 2.0.

    The front camera has a 92° diagonal field of view at 1280 x 720, about 84° horizontal by
    54° vertical. ``detection_range_m`` is how far a target marker can be recognised (and how far
    the coverage map counts ground as "seen"); the env derives it from the marker size, see
    ``swarmzoo.envs.sensors.detection_range``.
    """

    hfov_rad: float = math.radians(84.0)
    vfov_rad: float = math.radians(54.0)
    width_px: int = 1280
    height_px: int = 720
    marker_size_m: float = 0.15
    min_marker_px: float = 35.0

    @property
    def focal_px(self) -> float:
        """Horizontal focal length in pixels (pinhole model)."""
        return (self.width_px / 2.0) / math.tan(self.hfov_rad / 2.0)

    @property
    def detection_range_m(self) -> float:
        """Farthest distance at which a marker is recognised.

        A square marker of side ``s`` at distance ``d`` spans ``f * s / d`` pixels in a pinhole
        camera of focal length ``f`` (pixels). ArUco detection needs the marker to span at least
        ``min_marker_px`` pixels, so ``d_max = f * s / min_marker_px``. For the AR.Drone 2.0
        (f = 640 / tan(42°) ≈ 711 px), a 0.15 m marker and 35 px: d_max ≈ 3.05 m.
        """
        return self.focal_px * self.marker_size_m / self.min_marker_px


#: Tracking allowance of the K rule: scans are planned with the camera range less this much.
SCAN_MARGIN_M = 0.25


def default_mission_points(zone: tuple[float, float], obstacles: np.ndarray,
                           detection_range_m: float) -> int:
    """The default number of mission points K for a zone: ``ceil(free area / a)``.

    A 360° scan at a mission point sees a disc of radius ``r = detection_range - SCAN_MARGIN_M``
    (the margin allows for tracking error). Discs of radius ``r`` on a square grid cover the plane
    when the grid spacing is ``r * sqrt(2)``, so each point accounts for ``a = 2 r²`` of free
    area (15.7 m² for the AR.Drone 2.0's 3.05 m range: the ~16 m² per point of the Table I
    scenario files). Free area = zone area less the obstacles' discs.
    """
    W, H = float(zone[0]), float(zone[1])
    obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    free = max(W * H - float(np.sum(math.pi * obs[:, 2] ** 2)), 0.0)
    r = max(float(detection_range_m) - SCAN_MARGIN_M, 0.5)
    return max(1, math.ceil(free / (2.0 * r * r)))


@dataclass(frozen=True)
class CommsConfig:
    """The simulated GMP <-> AMP network: one-way latency and independent message loss."""

    latency_s: float = 0.0
    loss_prob: float = 0.0


@dataclass(frozen=True)
class MissionBrief:
    """Everything the swarm knows at reset. Frozen; arrays are read-only copies.

    Attributes:
        mission: ``"find_target"`` or ``"explore"``.
        zone_size: ``(W, H)`` in metres; the zone is ``[0, W] x [0, H]``.
        agents: agent names in order (``uav_0``, ``uav_1``, ...).
        takeoff_points: ``(N, 2)`` takeoff (home) positions, one row per agent in ``agents`` order.
        obstacles: ``(M, 3)`` known cylinders as rows ``(x, y, radius)``.
        cruise_altitude_m: flight altitude of the mission (the paper's targets sit at 1.3 m).
        camera: the camera model.
        dt: control period in seconds (one env step).
        max_steps: step limit (truncation).
        drone_radius_m: hull radius of one drone, for path clearance.
        max_speed_mps: horizontal speed at action magnitude 1.
        max_vz_mps: vertical speed at action magnitude 1.
        max_yaw_rate_rps: yaw rate at action magnitude 1.
        max_accel_mps2: horizontal acceleration limit of the velocity tracker.
        home_radius_m: how close to its takeoff point a drone must land to count as home.
        coverage_goal: fraction of free area the camera must see for Explore to succeed.
        n_mission_points: the scenario's suggested number of mission points K for k-means (its
            file's value, else `default_mission_points`).
        obs_layout: the named layout of each agent's observation vector.
        mode: ``"2.5d"`` (take-off and landing) or ``"2d"`` (fixed altitude).
        comms: latency and loss of the GMP <-> AMP channel in this scenario.
        lidar_range_m: maximum lidar range.
    """

    mission: str
    zone_size: tuple[float, float]
    agents: tuple[str, ...]
    takeoff_points: np.ndarray
    obstacles: np.ndarray
    cruise_altitude_m: float
    camera: CameraModel
    dt: float
    max_steps: int
    drone_radius_m: float
    max_speed_mps: float
    max_vz_mps: float
    max_yaw_rate_rps: float
    max_accel_mps2: float
    home_radius_m: float
    coverage_goal: float
    n_mission_points: int
    obs_layout: ObsLayout
    mode: str = "2.5d"
    comms: CommsConfig = field(default_factory=CommsConfig)
    lidar_range_m: float = 4.0

    def __post_init__(self) -> None:
        if self.mission not in MISSIONS:
            raise ValueError(f"MissionBrief.mission: {self.mission!r} is not one of {MISSIONS}")
        if self.mode not in MODES:
            raise ValueError(f"MissionBrief.mode: {self.mode!r} is not one of {MODES}")
        for name in ("takeoff_points", "obstacles"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.takeoff_points.shape != (len(self.agents), 2):
            raise ValueError(
                f"MissionBrief.takeoff_points: shape {self.takeoff_points.shape}, "
                f"expected ({len(self.agents)}, 2)"
            )
        if self.obstacles.size == 0:
            object.__setattr__(self, "obstacles", np.zeros((0, 3)))
        if self.obstacles.ndim != 2 or self.obstacles.shape[1] != 3:
            raise ValueError(f"MissionBrief.obstacles: shape {self.obstacles.shape}, expected (M, 3)")

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    def takeoff_point(self, agent: str) -> np.ndarray:
        """Home position ``(x, y)`` of ``agent``."""
        return self.takeoff_points[self.agents.index(agent)]
