"""Validated, frozen configuration of the simulated platform: how a drone flies and senses.

`EnvConfig` holds the time step, hull radius, speed/acceleration/yaw-rate limits, lidar,
coverage grid, collision handling, camera, reward weights (`RewardWeights`) and 2.5D or 2D mode;
a scenario (`swarmzoo.envs.config.ScenarioConfig`) carries one as ``physics``. An impossible
value raises `ValueError` naming the field and what is allowed (budgets:
`swarmzoo.envs.config_limits`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from swarmzoo.envs.brief import MODES, CameraModel
from swarmzoo.envs.config_limits import (
    COLLISION_MODES,
    MAX_COVERAGE_CELL_M,
    MAX_LIDAR_RANGE_M,
    MAX_LIDAR_RAYS,
    MAX_REWARD,
    MAX_STENCIL_RATIO,
    MAX_TEAMMATES,
    MIN_DT,
)
from swarmzoo.envs.validation import check as _check
from swarmzoo.envs.validation import check_camera as _check_camera
from swarmzoo.envs.validation import check_int as _check_int
from swarmzoo.envs.validation import check_real as _check_real
from swarmzoo.envs.validation import finite as _finite
from swarmzoo.envs.validation import one_of as _one_of
from swarmzoo.envs.validation import plain_numbers as _plain_numbers
from swarmzoo.envs.validation import short as _short


@dataclass(frozen=True)
class RewardWeights:
    """Reward weights (see `swarmzoo.envs.rewards` for the exact terms).

    Team terms (every live agent receives them): ``coverage`` x newly seen fraction of the free
    area, ``detection`` on the first target detection, ``success`` when the mission succeeds.
    Individual terms: ``landed_home`` the first time an agent lands where the mission wants it
    after the goal is met (home after the target was found; anywhere after the coverage goal),
    ``collision`` per collision event, ``crash`` when the agent crashes, ``time`` per step alive.
    """

    coverage: float = 10.0
    detection: float = 10.0
    success: float = 10.0
    landed_home: float = 1.0
    collision: float = -1.0
    crash: float = -5.0
    time: float = -0.01

    def __post_init__(self) -> None:
        _plain_numbers(self)
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            _check(
                _finite(v) and abs(v) <= MAX_REWARD,
                f"rewards.{f.name}",
                f"must be a finite number in [-{MAX_REWARD:g}, {MAX_REWARD:g}], got {_short(v)}",
            )


@dataclass(frozen=True)
class EnvConfig:
    """Platform and simulation parameters (defaults: Parrot AR.Drone 2.0, indoor).

    Attributes:
        dt: control period (s); one env step. 0.1 s keeps a 1 m/s drone moving 0.1 m per step,
            well under the 0.4 m obstacle diameter, so no tunnelling with one physics step.
        drone_radius: hull radius (m); the indoor hull is about 0.52 x 0.45 m -> 0.3 m circle.
        max_speed: horizontal speed at action magnitude 1 (m/s); the command vector's norm is
            clipped to it.
        max_vz: vertical speed at |action| = 1 (m/s).
        max_yaw_rate: yaw rate at |action| = 1 (rad/s); pi/2 -> a 360 deg scan takes 4 s.
        max_accel: horizontal acceleration limit of the velocity tracker (m/s^2).
        max_altitude: ceiling (m).
        land_speed: a drone touching z = 0 lands only when its horizontal speed is below this.
        lidar_rays, lidar_range: planar lidar, ray i at yaw + 2 pi i / rays.
        n_teammates: nearest teammates reported in the observation.
        coverage_cell: side of a coverage-grid cell (m).
        collision_mode: ``"crash"`` (default: a drone touching an obstacle, a wall or another
            drone crashes and is terminated, as a real quadrotor would) or ``"penalty"`` (the
            contact is counted and penalised, physics keeps the drone out, it keeps flying).
        drone_overlap_dz: two drones only touch when their altitudes differ by less than this.
        substeps: pymunk steps per env step. Contacts are detected once shapes overlap, so a
            drone at full speed first sinks ``max_speed * dt / substeps`` into what it hits;
            4 keeps that at 2.5 cm.
        mode: ``"2.5d"`` (take-off, landing, altitude) or ``"2d"`` (fixed cruise altitude).
        camera: camera model (field of view, marker-based detection range).
        rewards: reward weights.
    """

    dt: float = 0.1
    drone_radius: float = 0.3
    max_speed: float = 1.0
    max_vz: float = 0.7
    max_yaw_rate: float = math.pi / 2
    max_accel: float = 2.0
    max_altitude: float = 3.0
    land_speed: float = 0.2
    lidar_rays: int = 16
    lidar_range: float = 4.0
    n_teammates: int = 3
    coverage_cell: float = 0.25
    collision_mode: str = "crash"
    drone_overlap_dz: float = 0.4
    substeps: int = 4
    mode: str = "2.5d"
    camera: CameraModel = field(default_factory=CameraModel)
    rewards: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        _plain_numbers(self)
        for name, hi in (
            ("drone_radius", 5.0),
            ("max_speed", 100.0),
            ("max_vz", 100.0),
            ("max_yaw_rate", 100.0),
            ("max_accel", 1000.0),
            ("max_altitude", 1000.0),
            ("land_speed", 100.0),
            ("lidar_range", MAX_LIDAR_RANGE_M),
            ("coverage_cell", MAX_COVERAGE_CELL_M),
            ("drone_overlap_dz", 1000.0),
        ):
            _check_real(getattr(self, name), name, 0.0, hi)
        _check_real(self.dt, "dt", MIN_DT, 0.5, lo_open=False)
        _check(
            self.max_speed * self.dt < self.drone_radius,
            "max_speed",
            f"max_speed * dt must stay below drone_radius (no tunnelling), got "
            f"{self.max_speed} * {self.dt}",
        )
        _check_int(self.lidar_rays, "lidar_rays", 1, MAX_LIDAR_RAYS)
        _check_int(self.n_teammates, "n_teammates", 0, MAX_TEAMMATES)
        _check_int(self.substeps, "substeps", 1, 64)
        _one_of(self.collision_mode, "collision_mode", COLLISION_MODES)
        _one_of(self.mode, "mode", MODES)
        _check(isinstance(self.camera, CameraModel), "camera", "must be a CameraModel")
        _check_camera(self.camera)
        q = self.camera.detection_range_m / self.coverage_cell
        ratio = math.ceil(q) if math.isfinite(q) else math.inf  # a tiny cell overflows to inf
        _check(
            ratio <= MAX_STENCIL_RATIO,
            "coverage_cell",
            f"camera detection range {self.camera.detection_range_m:.3g} m / coverage_cell "
            f"{self.coverage_cell:.3g} m = {ratio} cells; the coverage stencil budget allows at "
            f"most {MAX_STENCIL_RATIO} (raise coverage_cell or shorten the camera range)",
        )
        _check(isinstance(self.rewards, RewardWeights), "rewards", "must be a RewardWeights")
