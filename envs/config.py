"""Validated, frozen configuration of a scenario.

Two dataclasses split what a scenario *is* (`ScenarioConfig`: mission, zone, swarm, obstacles,
target, step limit, comms, faults) from how the platform *flies and senses* (`EnvConfig`, in
`swarmzoo.envs.platform_config`: time step, hull radius, speed/acceleration/yaw-rate limits,
lidar, coverage grid, collision handling, reward weights, 2.5D or 2D). `ScenarioConfig.physics`
holds the `EnvConfig`. `EnvConfig` and `RewardWeights` are importable from here too.

Everything is validated at construction: an impossible value raises `ValueError` naming the field
and what is allowed (budgets: `swarmzoo.envs.config_limits`; checks spanning several fields:
`swarmzoo.envs.scenario_checks`). `ScenarioConfig.from_dict` / `with_overrides` accept flat keys
of either dataclass (their names are disjoint), so ``load_scenario("explore_20x30",
max_speed=2.0, n_agents=4)`` works; an unknown key raises `ValueError` listing the allowed keys.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from swarmzoo.envs import scenario_checks
from swarmzoo.envs.brief import MISSIONS, CameraModel
from swarmzoo.envs.config_limits import (
    MAX_AGENTS,
    MAX_FAULTS,
    MAX_GRID_CELLS,
    MAX_MISSION_POINTS,
    MAX_OBSTACLES,
    MAX_STEPS,
    MAX_TIME_S,
    MAX_TOTAL_RAYS,
    MAX_ZONE_M,
    MIN_ZONE_M,
)
from swarmzoo.envs.platform_config import EnvConfig, RewardWeights
from swarmzoo.envs.validation import as_tuple as _seq
from swarmzoo.envs.validation import build as _build
from swarmzoo.envs.validation import check as _check
from swarmzoo.envs.validation import check_int as _check_int
from swarmzoo.envs.validation import check_real as _check_real
from swarmzoo.envs.validation import did_you_mean, finite_and
from swarmzoo.envs.validation import finite as _finite
from swarmzoo.envs.validation import one_of as _one_of
from swarmzoo.envs.validation import plain_numbers as _plain_numbers
from swarmzoo.envs.validation import short as _short

__all__ = ["EnvConfig", "FaultSpec", "RandomRanges", "RewardWeights", "ScenarioConfig"]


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
        scenario_checks.normalise_obstacles(self)
        scenario_checks.normalise_takeoff(self)
        scenario_checks.normalise_target(self)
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
        scenario_checks.check_coverage_cells(self)
        scenario_checks.check_packing(self)
        # Geometric feasibility (takeoff points fit, explicit obstacles clear of them).
        from swarmzoo.envs.layout import validate_static_geometry

        validate_static_geometry(self)

    @property
    def largest_zone(self) -> tuple[float, float]:
        """``(W, H)`` (m) that every zone this scenario draws fits in (the rule:
        `swarmzoo.envs.scenario_checks.largest_zone`)."""
        return scenario_checks.largest_zone(self)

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
