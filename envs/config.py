"""Validated, frozen configuration of a scenario and of the simulated platform.

Two dataclasses split what a scenario *is* (`ScenarioConfig`: mission, zone, swarm, obstacles,
target, step limit, comms, faults) from how the platform *flies and senses* (`EnvConfig`: time
step, hull radius, speed/acceleration/yaw-rate limits, lidar, coverage grid, collision handling,
reward weights, 2.5D or 2D). `ScenarioConfig.physics` holds the `EnvConfig`.

Everything is validated at construction: an impossible value raises `ValueError` naming the field
and what is allowed. `ScenarioConfig.from_dict` / `with_overrides` accept flat keys of either
dataclass (their names are disjoint), so ``load_scenario("explore_20x30", max_speed=2.0,
n_agents=4)`` works; an unknown key raises `ValueError` listing the allowed keys.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from swarmzoo.envs.brief import MISSIONS, MODES, CameraModel
from swarmzoo.envs.validation import as_tuple as _seq
from swarmzoo.envs.validation import build as _build
from swarmzoo.envs.validation import check as _check
from swarmzoo.envs.validation import check_camera as _check_camera
from swarmzoo.envs.validation import check_int as _check_int
from swarmzoo.envs.validation import check_real as _check_real
from swarmzoo.envs.validation import did_you_mean
from swarmzoo.envs.validation import finite as _finite
from swarmzoo.envs.validation import one_of as _one_of
from swarmzoo.envs.validation import plain_numbers as _plain_numbers
from swarmzoo.envs.validation import short as _short

COLLISION_MODES = ("crash", "penalty")
TAKEOFF_LAYOUTS = ("edge", "clustered")
MIN_ZONE_M = 3.0

# ---- explicit limits (documented in the module docstring) ------------------------------------
#: Most cells of any grid the env builds: the 0.1 m reachability grid of the layout
#: (`swarmzoo.envs.layout.GRID_RES_M`) and the padded coverage grid. 16 M cells keep each grid
#: under ~100 MB and a flood fill well under a second; it caps the zone area at 160,000 m^2.
MAX_GRID_CELLS = 16_000_000
MAX_ZONE_M = 4000.0
#: Coverage stencil budget: ceil(camera detection range / coverage_cell) <= this (32: ~300 MB
#: and ~0.5 s to build the stencils once; the default 3.05 m / 0.25 m is 13).
MAX_STENCIL_RATIO = 32
MAX_COVERAGE_CELL_M = 5.0
MAX_LIDAR_RAYS = 1024
#: Ray budget: n_agents * lidar_rays.
MAX_TOTAL_RAYS = 65536
MAX_LIDAR_RANGE_M = 200.0
MAX_AGENTS = 4096
MAX_TEAMMATES = 64
MAX_OBSTACLES = 4096
MAX_MISSION_POINTS = 100_000
MAX_STEPS = 10**9
MAX_FAULTS = 1024
MAX_TIME_S = 1e9
MIN_DT = 1e-4
MAX_REWARD = 1e6
#: Obstacle packing limit: obstacles drawn by the layout generator, as discs of the minimum
#: centre spacing s, may fill at most this fraction of the area their centres can reach
#: (``(W - 2 wall + s) x (H - 2 wall + s)``, see `swarmzoo.envs.layout.obstacle_spacing`).
#: Random sequential packing jams near 0.55; below 0.35 the rejection sampler succeeds within its
#: budget. Table I's densest scenario (find_target_9x10) is at 0.18.
MAX_PACKING = 0.35


def finite_and(v: Any, cond: Any) -> bool:
    """``v`` is a finite real number and ``cond(v)`` holds."""
    return _finite(v) and bool(cond(v))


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


@dataclass(frozen=True)
class FaultSpec:
    """One injected drone failure.

    ``agent``: index of the drone that fails, or None for one drawn from the reset seed.
    Exactly one of ``time_s`` (fails at that simulated time) or ``window_s`` ``(t0, t1)`` (fails
    at a time drawn uniformly in the window from the reset seed) is given.
    """

    agent: int | None = None
    time_s: float | None = None
    window_s: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        _plain_numbers(self)
        if self.agent is not None:
            _check(
                isinstance(self.agent, int)
                and not isinstance(self.agent, bool)
                and self.agent >= 0,
                "faults.agent",
                f"must be a drone index >= 0 or null, got {_short(self.agent)}",
            )
        _check(
            (self.time_s is None) != (self.window_s is None),
            "faults",
            "give exactly one of time_s or window_s",
        )
        if self.time_s is not None:
            _check_real(self.time_s, "faults.time_s", 0.0, MAX_TIME_S, lo_open=False)
        if self.window_s is not None:
            w = _seq(self.window_s, "faults.window_s", "must be [t0, t1]", 2)
            _check(
                len(w) == 2 and all(_finite(x) for x in w) and 0 <= w[0] <= w[1] <= MAX_TIME_S,
                "faults.window_s",
                f"must be [t0, t1] with 0 <= t0 <= t1 <= {MAX_TIME_S:g}, "
                f"got {_short(self.window_s)}",
            )
            object.__setattr__(self, "window_s", (float(w[0]), float(w[1])))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FaultSpec:
        if isinstance(d, FaultSpec):
            return d
        _check(isinstance(d, Mapping), "faults", f"each fault must be a mapping, got {_short(d)}")
        allowed = {f.name for f in dataclasses.fields(cls)}
        unknown = [k for k in d if not (isinstance(k, str) and k in allowed)]
        _check(
            not unknown,
            "faults",
            f"unknown keys {_short(unknown, 300)}; allowed: {sorted(allowed)}",
        )
        return cls(**d)


@dataclass(frozen=True)
class RandomRanges:
    """Ranges the ``random`` scenario draws from at each reset (zone side, obstacle density).

    The number of drones stays ``n_agents``: PettingZoo fixes ``possible_agents`` and the spaces
    for the env's lifetime.
    """

    zone_m: tuple[float, float] = (8.0, 30.0)
    obstacles_per_100m2: tuple[float, float] = (1.0, 3.0)

    def __post_init__(self) -> None:
        for name in ("zone_m", "obstacles_per_100m2"):
            v = _seq(getattr(self, name), f"random.{name}", "must be [lo, hi]", 2)
            _check(
                len(v) == 2 and all(_finite(x) for x in v) and 0 <= v[0] <= v[1],
                f"random.{name}",
                f"must be [lo, hi] with 0 <= lo <= hi, got {_short(v)}",
            )
            object.__setattr__(self, name, (float(v[0]), float(v[1])))
        _check(self.zone_m[0] >= MIN_ZONE_M, "random.zone_m", f"lo must be >= {MIN_ZONE_M} m")
        hi = math.sqrt(MAX_GRID_CELLS) * 0.1  # square zones of the reachability grid budget
        _check(
            self.zone_m[1] <= hi,
            "random.zone_m",
            f"hi must be <= {hi:g} m (cell budget), got {self.zone_m[1]:g}",
        )
        # The density's feasibility against the packing limit is checked by ScenarioConfig,
        # which knows the obstacle and drone radii.


@dataclass(frozen=True)
class ScenarioConfig:
    """A mission scenario.

    Attributes:
        id: scenario id.
        mission: ``"find_target"`` or ``"explore"``.
        zone: ``(W, H)`` in metres.
        n_agents: number of drones.
        n_obstacles: number of cylinders drawn by the layout generator (ignored when
            ``obstacles`` is given).
        obstacle_radius: cylinder radius (m); the paper's poles are 0.2 m.
        obstacles: explicit rows ``(x, y, r)``, or None to draw a layout.
        layout_seed: seed of the obstacle layout; None = drawn from the reset seed.
        takeoff_layout: ``"edge"``, ``"clustered"`` or an explicit list of ``(x, y)``.
        target: ``(x, y, z)``, ``"random"`` (drawn free at reset) or None (no target).
        n_mission_points: suggested K for the planners' k-means; None (the default) = the
            rule of `swarmzoo.envs.brief.default_mission_points` (free area / scan spacing²).
        cruise_altitude: mission altitude (m).
        max_steps: step limit (truncation).
        coverage_goal: Explore succeeds at this fraction of free area seen.
        home_radius: Find Target needs drones landed within this of their takeoff point.
        comms_latency_s, comms_loss_prob, comms_jitter_s, comms_range_m, comms_slots,
            comms_packet_bytes: the env's radio channel between the parties (latency, loss,
            extra uniform delay, drone <-> drone range or None, messages per party per step,
            bytes per packet); see `swarmzoo.envs.channel`. Carried in the brief.
        comms_station_slots: packets the station sends and reads per step (None: one per drone,
            at least ``comms_slots``).
        comms_queue_len: packets a receiver's queue holds; one arriving at a full queue is lost.
        comm_dim: floats each drone (and the station) broadcasts per step (0: none).
        packets: give every party a byte-packet outbox and inbox (the scripted planners' link).
        station: ``"party"`` (the ground station ``gcs`` is an agent of the env) or ``"none"``.
        faults: injected drone failures.
        random: if not None, zone and obstacle count are drawn at reset from these ranges.
        physics: the `EnvConfig`.
    """

    id: str
    mission: str
    zone: tuple[float, float]
    n_agents: int
    n_obstacles: int = 0
    obstacle_radius: float = 0.2
    obstacles: tuple[tuple[float, float, float], ...] | None = None
    layout_seed: int | None = None
    takeoff_layout: str | tuple[tuple[float, float], ...] = "edge"
    target: tuple[float, float, float] | str | None = None
    n_mission_points: int | None = None
    cruise_altitude: float = 1.3
    max_steps: int = 3000
    coverage_goal: float = 0.95
    home_radius: float = 0.5
    comms_latency_s: float = 0.0
    comms_loss_prob: float = 0.0
    comms_jitter_s: float = 0.0
    comms_range_m: float | None = None
    comms_slots: int = 4
    comms_station_slots: int | None = None
    comms_queue_len: int = 256
    comms_packet_bytes: int = 256
    comm_dim: int = 0
    packets: bool = False
    station: str = "party"
    faults: tuple[FaultSpec, ...] = ()
    random: RandomRanges | None = None
    physics: EnvConfig = field(default_factory=EnvConfig)

    def __post_init__(self) -> None:
        _plain_numbers(self)
        _check(
            isinstance(self.id, str) and 0 < len(self.id) <= 200,
            "id",
            f"must be a non-empty string of at most 200 characters, got {_short(self.id)}",
        )
        _one_of(self.mission, "mission", MISSIONS)
        _check(isinstance(self.physics, EnvConfig), "physics", "must be an EnvConfig")
        z = tuple(self.zone) if isinstance(self.zone, (list, tuple)) and len(self.zone) == 2 else ()
        _check(
            len(z) == 2 and all(_finite(v) for v in z),
            "zone",
            f"must be [W, H] in metres, got {_short(self.zone)}",
        )
        _check(
            min(z) >= MIN_ZONE_M,
            "zone",
            f"zone too small: {_short(z)}; each side must be >= {MIN_ZONE_M} m",
        )
        z = (float(z[0]), float(z[1]))
        _check(
            max(z) <= MAX_ZONE_M and z[0] * z[1] <= MAX_GRID_CELLS * 0.01,
            "zone",
            f"zone too large: {_short(z)}; each side must be <= {MAX_ZONE_M:g} m and the area "
            f"<= {MAX_GRID_CELLS * 0.01:g} m^2 (cell budget: {MAX_GRID_CELLS} cells of 0.1 m)",
        )
        object.__setattr__(self, "zone", z)
        _check_int(self.n_agents, "n_agents", 1, MAX_AGENTS)
        _check_int(self.n_obstacles, "n_obstacles", 0, MAX_OBSTACLES)
        if self.n_mission_points is not None:
            _check_int(self.n_mission_points, "n_mission_points", 1, MAX_MISSION_POINTS)
        _check_int(self.max_steps, "max_steps", 1, MAX_STEPS)
        _check_real(self.obstacle_radius, "obstacle_radius", 0.0, 100.0)
        ph = self.physics
        _check(
            finite_and(self.cruise_altitude, lambda v: 0 < v <= ph.max_altitude),
            "cruise_altitude",
            f"must be in (0, max_altitude={ph.max_altitude}], got {_short(self.cruise_altitude)}",
        )
        _check_real(self.coverage_goal, "coverage_goal", 0.0, 1.0)
        _check_real(self.home_radius, "home_radius", 0.0, 1e4)
        from swarmzoo.envs.channel_config import check_channel_keys

        check_channel_keys(self)
        _check(
            self.layout_seed is None
            or (
                isinstance(self.layout_seed, int)
                and not isinstance(self.layout_seed, bool)
                and 0 <= self.layout_seed < 2**128
            ),
            "layout_seed",
            f"must be an int in [0, 2**128) or null, got {_short(self.layout_seed)}",
        )
        rays = self.n_agents * ph.lidar_rays
        _check(
            rays <= MAX_TOTAL_RAYS,
            "lidar_rays",
            f"n_agents * lidar_rays = {self.n_agents} * {ph.lidar_rays} = {rays}; the ray "
            f"budget is {MAX_TOTAL_RAYS}",
        )
        self._normalise_obstacles()
        self._normalise_takeoff()
        self._normalise_target()
        fl = self.faults if self.faults is not None else ()
        _check(isinstance(fl, (list, tuple)), "faults", f"must be a list, got {_short(fl)}")
        _check(len(fl) <= MAX_FAULTS, "faults", f"at most {MAX_FAULTS} faults, got {len(fl)}")
        faults = tuple(FaultSpec.from_dict(f) for f in fl)
        for f in faults:
            _check(
                f.agent is None or f.agent < self.n_agents,
                "faults.agent",
                f"drone index {f.agent} out of range for n_agents={self.n_agents}",
            )
        object.__setattr__(self, "faults", faults)
        if self.random is not None and not isinstance(self.random, RandomRanges):
            _check(isinstance(self.random, Mapping), "random", "must be a mapping or null")
            object.__setattr__(self, "random", _build(RandomRanges, self.random, "random."))
        self._check_coverage_cells()
        self._check_packing()
        # Geometric feasibility (takeoff points fit, explicit obstacles clear of them).
        from swarmzoo.envs.layout import validate_static_geometry

        validate_static_geometry(self)

    def _check_coverage_cells(self) -> None:
        """The padded coverage grid (`swarmzoo.envs.coverage.CoverageGrid`) fits the cell budget
        for every zone this scenario can draw."""
        ph = self.physics
        W, H = self.zone
        if self.random is not None:
            W = H = max(W, H, self.random.zone_m[1])
        cell = ph.coverage_cell
        pad = math.ceil(ph.camera.detection_range_m / cell) + 3
        cells = (math.ceil(W / cell) + 2 * pad) * (math.ceil(H / cell) + 2 * pad)
        _check(
            cells <= MAX_GRID_CELLS,
            "coverage_cell",
            f"a {W:g} x {H:g} m zone in cells of {cell:g} m needs {cells} coverage cells; the "
            f"cell budget is {MAX_GRID_CELLS} (raise coverage_cell or shrink the zone)",
        )

    def _check_packing(self) -> None:
        """Obstacle packing limit (`MAX_PACKING`) of drawn layouts: count or density."""
        if self.obstacles is not None:
            return
        from swarmzoo.envs.layout import obstacle_spacing

        s, wall = obstacle_spacing(self.obstacle_radius, self.physics.drone_radius)
        disc = math.pi * s * s / 4.0
        if self.random is not None:
            dhi = self.random.obstacles_per_100m2[1]
            lo, hi = self.random.zone_m
            worst = 0.0  # the packing fraction is highest in the smallest / largest zone
            for side in (lo, hi):
                reach = max(side - 2 * wall + s, 1e-9) ** 2
                n = round(dhi * side * side / 100.0)
                worst = max(worst, n * disc / reach if n else 0.0)
            _check(
                worst <= MAX_PACKING,
                "random.obstacles_per_100m2",
                f"hi = {dhi:g} per 100 m^2 packs obstacles to {worst:.2f} of the area (spacing "
                f"{s:.2f} m); the packing limit is {MAX_PACKING}",
            )
            _check(
                round(dhi * hi * hi / 100.0) <= MAX_OBSTACLES,
                "random.obstacles_per_100m2",
                f"hi = {dhi:g} per 100 m^2 gives more than {MAX_OBSTACLES} obstacles in a "
                f"{hi:g} m zone",
            )
            return
        if self.n_obstacles == 0:
            return
        W, H = self.zone
        reach = max(W - 2 * wall + s, 0.0) * max(H - 2 * wall + s, 0.0)
        frac = self.n_obstacles * disc / reach if reach > 0 else math.inf
        _check(
            frac <= MAX_PACKING,
            "n_obstacles",
            f"{self.n_obstacles} obstacles (centre spacing {s:.2f} m, {wall:.2f} m from the "
            f"walls) would fill {min(frac, 99.0):.2f} of a {W:g} x {H:g} m zone; the packing "
            f"limit is {MAX_PACKING} (at most {int(MAX_PACKING * reach / disc)} here)",
        )

    def _normalise_obstacles(self) -> None:
        if self.obstacles is None:
            return
        rows = []
        rows_in = _seq(
            self.obstacles, "obstacles", "must be a list of [x, y, r] rows", MAX_OBSTACLES
        )
        for i, row in enumerate(rows_in):
            r = _seq(row, "obstacles", f"row {i} must be [x, y, r]", 3)
            _check(
                len(r) == 3 and all(_finite(v) for v in r),
                "obstacles",
                f"row {i} must be [x, y, r], got {_short(row)}",
            )
            _check(r[2] > 0, "obstacles", f"row {i}: negative or zero radius {r[2]}")
            rows.append((float(r[0]), float(r[1]), float(r[2])))
        object.__setattr__(self, "obstacles", tuple(rows))

    def _normalise_takeoff(self) -> None:
        t = self.takeoff_layout
        if isinstance(t, str):
            _check(
                t in TAKEOFF_LAYOUTS,
                "takeoff_layout",
                f"{_short(t)} is not one of {TAKEOFF_LAYOUTS} or a list of [x, y]",
            )
            return
        pts = []
        what = f"must be one of {TAKEOFF_LAYOUTS} or a list of [x, y]"
        seq = _seq(t, "takeoff_layout", what)
        _check(
            len(seq) == self.n_agents,
            "takeoff_layout",
            f"{len(seq)} points given for n_agents={self.n_agents}",
        )
        for i, p in enumerate(seq):
            q = _seq(p, "takeoff_layout", f"point {i} must be [x, y]", 2)
            _check(
                len(q) == 2 and all(_finite(v) for v in q),
                "takeoff_layout",
                f"point {i} must be [x, y], got {_short(p)}",
            )
            pts.append((float(q[0]), float(q[1])))
        _check(
            len(pts) == self.n_agents,
            "takeoff_layout",
            f"{len(pts)} points given for n_agents={self.n_agents}",
        )
        object.__setattr__(self, "takeoff_layout", tuple(pts))

    def _normalise_target(self) -> None:
        t = self.target
        if t is None:
            _check(
                self.mission != "find_target",
                "target",
                "find_target needs a target [x, y, z] or 'random'",
            )
            return
        if isinstance(t, str):
            _check(t == "random", "target", f"{_short(t)}: allowed are [x, y, z], 'random' or null")
            return
        q = _seq(t, "target", "must be [x, y, z], 'random' or null", 3)
        _check(
            len(q) == 3 and all(_finite(v) for v in q),
            "target",
            f"must be [x, y, z], 'random' or null, got {_short(t)}",
        )
        W, H = self.zone
        _check(
            0 < q[0] < W and 0 < q[1] < H and 0 <= q[2] <= self.physics.max_altitude,
            "target",
            f"{q} lies outside the zone [0,{W}]x[0,{H}]x[0,max_altitude]",
        )
        object.__setattr__(self, "target", (float(q[0]), float(q[1]), float(q[2])))

    # ---- construction from plain dicts (YAML, overrides) ------------------------------------

    @classmethod
    def allowed_keys(cls) -> tuple[str, ...]:
        scen = [f.name for f in dataclasses.fields(cls) if f.name != "physics"]
        phys = [f.name for f in dataclasses.fields(EnvConfig)]
        return tuple(scen + phys)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ScenarioConfig:
        """Build from flat keys of `ScenarioConfig` and `EnvConfig`; unknown keys raise."""
        _check(isinstance(d, Mapping), "scenario", f"must be a mapping, got {type(d).__name__}")
        allowed = cls.allowed_keys()
        unknown = [k for k in d if not (isinstance(k, str) and k in allowed)]
        _check(
            not unknown,
            "scenario",
            f"unknown keys {_short(unknown, 300)}{did_you_mean(unknown, allowed)}; allowed keys: "
            f"{list(allowed)}",
        )
        no_default = dataclasses.MISSING
        required = [
            f.name
            for f in dataclasses.fields(cls)
            if f.default is no_default and f.default_factory is no_default
        ]
        missing = [k for k in required if k not in d]
        _check(not missing, "scenario", f"missing required keys {missing}")
        scen_names = {f.name for f in dataclasses.fields(cls)} - {"physics"}
        phys_names = {f.name for f in dataclasses.fields(EnvConfig)}
        phys = {k: v for k, v in d.items() if k in phys_names}
        if "rewards" in phys and not isinstance(phys["rewards"], RewardWeights):
            _check(isinstance(phys["rewards"], Mapping), "rewards", "must be a mapping")
            phys["rewards"] = _build(RewardWeights, phys["rewards"], "rewards.")
        if "camera" in phys and not isinstance(phys["camera"], CameraModel):
            _check(isinstance(phys["camera"], Mapping), "camera", "must be a mapping")
            cam = dict(phys["camera"])
            for k, v in cam.items():  # before CameraModel converts them: no raw OverflowError
                _check(
                    not (isinstance(v, int) and abs(v) > 2**1000),
                    f"camera.{k}",
                    f"must be a number in a float's range, got {_short(v)}",
                )
            for k in ("hfov_deg", "vfov_deg"):
                if k in cam:
                    _check(
                        _finite(cam[k]), f"camera.{k}", f"must be a number, got {_short(cam[k])}"
                    )
                    cam[k.replace("_deg", "_rad")] = math.radians(cam.pop(k))
            phys["camera"] = _build(CameraModel, cam, "camera.")
        scen = {k: v for k, v in d.items() if k in scen_names}
        # Lists from YAML (zone, obstacles, takeoff_layout, target) are normalised to tuples,
        # with their shape checked, by ScenarioConfig.__post_init__.
        if "faults" in scen:
            _check(
                isinstance(scen["faults"], (list, tuple)),
                "faults",
                f"must be a list, got {_short(scen['faults'])}",
            )
            scen["faults"] = tuple(scen["faults"])
        return cls(**scen, physics=_build(EnvConfig, phys, ""))

    def to_dict(self) -> dict[str, Any]:
        """Flat dict accepted by `from_dict` (round trip)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "physics"}
        for f in dataclasses.fields(EnvConfig):
            d[f.name] = getattr(self.physics, f.name)
        return d

    def with_overrides(self, **overrides: Any) -> ScenarioConfig:
        """A copy with flat-key overrides applied (validated like a fresh config)."""
        if not overrides:
            return self
        d = self.to_dict()
        unknown = [k for k in overrides if k not in d]
        _check(
            not unknown,
            "overrides",
            f"unknown keys {_short(unknown, 300)}{did_you_mean(unknown, d)}; allowed keys: "
            f"{list(self.allowed_keys())}",
        )
        d.update(overrides)
        return ScenarioConfig.from_dict(d)
