"""The `MissionBrief`: what a swarm is told before a mission starts.

The brief is the only description of the world that planners and policies receive at reset
(docs/design.md, "Contracts"). It carries the mission zone, the takeoff points, the *known* obstacle
map (the paper's obstacles carry visual markers and are mapped), the flight envelope and the
camera model. It never carries the target's position, the scenario's id or name, or the seed
(a registered scenario's fixed target follows from its id).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from swarmzoo.envs.channel import ChannelModel
from swarmzoo.envs.observation_layout import ObsLayout, StationLayout

MISSIONS = ("find_target", "explore")
MODES = ("2.5d", "2d")


@dataclass(frozen=True)
class CameraModel:
    """Forward-looking camera of the Parrot AR.Drone 2.0 and what it takes to read a marker.

    Every option defaults to the Table I model (an ideal reader of a marker in range):

    * **Image width** ``width_px`` (and ``height_px``). The front camera has a 92° diagonal field
      of view, about 84° horizontal by 54° vertical; the sensor is 1280 x 720 (default), but
      the AR.Drone 2.0's usual video stream is 640 x 360. The field of view does not change with
      the stream, the focal length in pixels does: ``f = (width_px / 2) / tan(hfov / 2)``, 711 px
      at 1280 and 355 px at 640. ``detection_range_m`` follows from it (3.05 m at 1280,
      1.52 m at 640): see that property. It bounds detection and the coverage map alike.
    * **Facing and viewing angle**: ``marker_facing_deg`` is the world-frame yaw of the marker's
      normal (0 = +x, counter-clockwise; the marker stands upright, so its normal is level),
      None = a marker seen from any direction (the default). ``max_view_angle_deg`` is the largest
      angle between that normal and the line from the marker to the camera at which the marker
      is still read, None = no limit (the default). Why a limit: a planar marker seen at angle θ off
      its normal is foreshortened by cos θ and its bit cells are skewed by perspective; ArUco's
      corner refinement and bit sampling fail well before grazing view, and 60° (cos θ = 0.5:
      half the marker's width) is a common practical limit. The foreshortening of the span
      itself is not modelled (inside the limit the range is the frontal one).
    * **Detection probability with range**: with ``sure_marker_px`` set (None = always detected
      inside the range, the default), a marker spanning ``n = f * s / d`` pixels is read with
      probability ``p = clip((n - min_marker_px) / (sure_marker_px - min_marker_px), 0, 1)``,
      drawn per frame (per step) from the env's seeded generator. Why: ArUco must resolve each
      of the marker's bit cells (a 4 x 4 dictionary plus border is 6 cells across, so 35 px is
      ~6 px per cell, the edge of reliable decoding); the decode rate rises with the pixels per
      cell until it saturates, and a ramp in the span (which is ``1 / d``) is the simplest
      monotone model of that. E.g. ``sure_marker_px = 70`` gives p = 1 up to half the range and
      ``p = d_max / d - 1`` beyond: 0.33 at 0.75 ``d_max``, 0 at ``d_max``.
    * **Position noise**: ``position_noise_px`` (default 0 = exact) is the standard deviation of
      the error, in pixels, of the marker's measured corners. A pinhole pose estimate puts the
      marker at depth ``d = f * s / n``, so a span error of σ px moves it by
      ``σ_depth = d * σ / n = d² σ / (f s)`` along the line of sight, and an image-position error
      of σ px by ``σ_lat = d σ / f`` across it; the reported offset (``target`` dx, dy, dz of the
      observation) gets Gaussian noise with those deviations (drawn from the env's generator).
      At 1280 px, σ = 1 px and d = 3 m: σ_depth ≈ 8.4 cm, σ_lat ≈ 0.4 cm.
    """

    hfov_rad: float = math.radians(84.0)
    vfov_rad: float = math.radians(54.0)
    width_px: int = 1280
    height_px: int = 720
    marker_size_m: float = 0.15
    min_marker_px: float = 35.0
    marker_facing_deg: float | None = None
    max_view_angle_deg: float | None = None
    sure_marker_px: float | None = None
    position_noise_px: float = 0.0

    def __post_init__(self) -> None:
        def number(v) -> bool:
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                return False
            try:
                return math.isfinite(float(v))
            except OverflowError:  # an int beyond the float range
                return False

        f = self.marker_facing_deg
        if f is not None and not number(f):
            raise ValueError(
                f"camera.marker_facing_deg: must be None (any direction) or a "
                f"finite angle in degrees, got {f!r}"
            )
        a = self.max_view_angle_deg
        if a is not None and not (number(a) and 0 < a <= 90):
            raise ValueError(
                f"camera.max_view_angle_deg: must be None (no limit) or an angle "
                f"in (0, 90] degrees, got {a!r}"
            )
        p = self.sure_marker_px
        if p is not None and not (
            number(p) and number(self.min_marker_px) and p > self.min_marker_px
        ):
            raise ValueError(
                f"camera.sure_marker_px: must be None (always detected) or a number "
                f"> min_marker_px ({self.min_marker_px!r}), got {p!r}"
            )
        n = self.position_noise_px
        if not (number(n) and n >= 0):
            raise ValueError(f"camera.position_noise_px: must be a finite number >= 0, got {n!r}")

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
        (f = 640 / tan(42°) ≈ 711 px), a 0.15 m marker and 35 px: d_max ≈ 3.05 m; on the
        640 px stream (f ≈ 355 px) half of it, ≈ 1.52 m.
        """
        return self.focal_px * self.marker_size_m / self.min_marker_px

    @property
    def deterministic(self) -> bool:
        """True when detection needs no random draw (no range ramp, no position noise)."""
        return self.sure_marker_px is None and self.position_noise_px == 0


#: Tracking allowance of the K rule: scans are planned with the camera range less this much.
SCAN_MARGIN_M = 0.25


def default_mission_points(
    zone: tuple[float, float], obstacles: np.ndarray, detection_range_m: float
) -> int:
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
        comms: the env's radio channel in this scenario (`swarmzoo.envs.channel.ChannelModel`:
            latency, loss, jitter, range, bandwidth and payloads). A description: the env
            applies the scenario's own, whatever a policy does with this copy.
        lidar_range_m: maximum lidar range.
        station_layout: the named layout of the ground station's observation (None when the
            scenario has no station).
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
    comms: ChannelModel = field(default_factory=ChannelModel)
    lidar_range_m: float = 4.0
    station_layout: StationLayout | None = None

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
            raise ValueError(
                f"MissionBrief.obstacles: shape {self.obstacles.shape}, expected (M, 3)"
            )

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    def takeoff_point(self, agent: str) -> np.ndarray:
        """Home position ``(x, y)`` of ``agent``."""
        return self.takeoff_points[self.agents.index(agent)]
