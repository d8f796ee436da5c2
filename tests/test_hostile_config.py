"""Hostile overrides and scenario configs: every bad value is a ValueError/TypeError naming the
field, raised within a second and bounded memory; documented limits hold; reset never hangs."""

from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from swarmzoo.envs import config as C
from swarmzoo.envs import config_limits as limits
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.scenario_registry import load_scenario

RAW = (
    MemoryError,
    OverflowError,
    RecursionError,
    KeyError,
    AttributeError,
    IndexError,
    ZeroDivisionError,
    UnicodeError,
)


def refused(overrides: dict, scenario: str = "explore_20x30", reset: bool = True) -> str:
    """The error message of building (and resetting) the env with ``overrides``."""
    t0 = time.perf_counter()
    try:
        env = uav_swarm_v2.parallel_env(scenario, **overrides)
        if reset:
            env.reset(seed=0)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
    else:
        pytest.fail(f"accepted {str(overrides)[:200]}")
    assert time.perf_counter() - t0 < 2.0, overrides.keys()
    assert len(msg) <= 1000
    return msg


@pytest.mark.parametrize(
    "overrides, field",
    [
        ({"zone": [1e9, 1e9]}, "zone"),
        ({"zone": [3, 60000]}, "zone"),
        ({"zone": [10**400, 10]}, "zone"),
        ({"zone": [[[[]]]]}, "zone"),
        ({"coverage_cell": 1e-6}, "coverage_cell"),
        ({"coverage_cell": 0.05, "zone": [390, 390]}, "coverage_cell"),
        ({"camera": {"marker_size_m": 1e9}}, "camera.marker_size_m"),
        ({"camera": {"width_px": 10**9}}, "camera.width_px"),
        ({"camera": {"min_marker_px": 1e-9}}, "camera"),
        ({"camera": {"hfov_deg": 10**400}}, "camera.hfov_deg"),
        ({"camera": {5: 1}}, "camera"),
        ({"camera": {"position_noise_px": 1e300}}, "camera.position_noise_px"),
        ({"camera": {"sure_marker_px": 10**400}}, "camera.sure_marker_px"),
        ({"lidar_rays": 10**12}, "lidar_rays"),
        ({"lidar_rays": 1024, "n_agents": 100, "zone": [150, 150]}, "lidar_rays"),
        ({"lidar_range": 1e300}, "lidar_range"),
        ({"lidar_range": 10**400}, "lidar_range"),
        ({"n_obstacles": 10**100}, "n_obstacles"),
        ({"n_obstacles": 10**6}, "n_obstacles"),
        ({"n_obstacles": 200}, "n_obstacles"),  # packing limit of a 20 x 30 m zone (94)
        ({"n_agents": 10**400}, "n_agents"),
        ({"n_agents": 10**5}, "n_agents"),
        ({"max_steps": 10**30}, "max_steps"),
        ({"n_mission_points": 10**9}, "n_mission_points"),
        ({"n_teammates": 10**6}, "n_teammates"),
        ({"dt": 5e-324}, "dt"),
        ({"max_speed": 10**400}, "max_speed"),
        ({"max_altitude": 1e300}, "max_altitude"),
        ({"drone_radius": 1e200}, "drone_radius"),
        ({"obstacle_radius": 1e308}, "obstacle_radius"),
        ({"comms_latency_s": 1e300}, "comms_latency_s"),
        ({"comms_loss_prob": complex(0.1, 0)}, "comms_loss_prob"),
        # Channel memory budgets: P x P comm mailboxes over the delay, P packet inboxes.
        ({"comm_dim": 8, "comms_latency_s": 3600, "n_agents": 64}, "comm_dim"),
        ({"comm_dim": 8, "comms_jitter_s": 3600, "n_agents": 64}, "comm_dim"),
        ({"comm_dim": 64, "n_agents": 1100}, "comm_dim"),
        (
            {"packets": True, "comms_slots": 64, "comms_packet_bytes": 4096, "n_agents": 300},
            "comms_slots",
        ),
        ({"cruise_altitude": Fraction(10**400, 1)}, "cruise_altitude"),
        ({"mission": ["explore"]}, "mission"),
        ({"mode": np.zeros(3)}, "mode"),
        ({"collision_mode": {"crash"}}, "collision_mode"),
        ({"target": "x" * 10**6}, "target"),
        ({"id": "x" * 10**6}, "id"),
        ({"obstacles": [[1.0, 1.0, 0.1]] * 10**5}, "obstacles"),
        ({"obstacles": [[5, 5, 1e300]]}, "obstacles"),
        ({"takeoff_layout": [[1, 1]] * 10**5}, "takeoff_layout"),
        ({"faults": [{"time_s": 1.0}] * 5000}, "faults"),
        ({"faults": [{"time_s": 10**400}]}, "faults.time_s"),
        ({"faults": [{"window_s": [0, 1e300]}]}, "faults.window_s"),
        ({"faults": [{(1, 2): 3}]}, "faults"),
        ({"faults": "boom"}, "faults"),
        ({"rewards": {"time": 1e300}}, "rewards.time"),
        ({"random": {"zone_m": [8, 5000]}}, "random.zone_m"),
        ({"random": {"obstacles_per_100m2": [0, 1e6]}}, "random.obstacles_per_100m2"),
        ({"random": {"zone_m": [10**400, 10**401]}}, "random.zone_m"),
        ({"random": {"zone_m": [3, 3], "obstacles_per_100m2": [30, 30]}}, "random"),
        ({"layout_seed": 10**400}, "layout_seed"),
    ],
)
def test_hostile_override_is_a_named_error(overrides, field):
    msg = refused(overrides)
    assert msg.startswith(field) or f"{field}:" in msg or f"{field} " in msg, msg


def test_limits_are_explicit_and_existing_scenarios_fit():
    assert limits.MAX_GRID_CELLS == 16_000_000 and limits.MAX_STENCIL_RATIO == 32
    assert limits.MAX_LIDAR_RAYS == 1024 and limits.MAX_TOTAL_RAYS == 65536
    assert limits.MAX_OBSTACLES == 4096 and limits.MAX_PACKING == 0.35
    from swarmzoo.envs import list_scenarios

    for sid in list_scenarios():
        load_scenario(sid)


def test_largest_allowed_world_builds_and_resets_in_bounded_time():
    t0 = time.perf_counter()
    env = uav_swarm_v2.parallel_env("explore_20x30", zone=[400, 400], n_obstacles=4096)
    env.reset(seed=3)
    assert time.perf_counter() - t0 < 10.0


def test_packing_limit_boundary_resets():
    # 94 obstacles is the most a 20 x 30 m zone takes under the 0.35 packing limit
    env = uav_swarm_v2.parallel_env("explore_20x30", n_obstacles=94)
    for s in range(3):
        t0 = time.perf_counter()
        env.reset(seed=s)
        assert time.perf_counter() - t0 < 2.0
    assert "packing limit" in refused({"n_obstacles": 95}, reset=False)


def test_random_scenario_bounded_ranges_and_feasibility():
    env = uav_swarm_v2.parallel_env(
        "random", random={"zone_m": [8, 400], "obstacles_per_100m2": [0, 2.0]}
    )
    t0 = time.perf_counter()
    for s in range(3):
        env.reset(seed=s)
    assert time.perf_counter() - t0 < 10.0
    msg = refused({"n_agents": 2, "random": {"zone_m": [5.0, 5.5]}}, scenario="random")
    assert msg.startswith(("random", "target")), msg


def test_messages_truncate_long_values():
    msg = refused({"mission": "m" * 100_000})
    assert len(msg) < 400 and "..." in msg
    deep: list = []
    for _ in range(100_000):
        deep = [deep]
    msg = refused({"zone": deep})
    assert msg.startswith("zone") and len(msg) < 400


_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**500), max_value=10**500),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=50),
    st.complex_numbers(),
    st.fractions(),
    st.lists(st.one_of(st.floats(), st.integers(), st.text(max_size=5)), max_size=5),
    st.dictionaries(st.text(max_size=8), st.integers(), max_size=3),
)
_keys = st.sampled_from(sorted(set(C.ScenarioConfig.allowed_keys()) - {"id"}))


@settings(max_examples=250, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(_keys, _values, min_size=1, max_size=3))
def test_property_overrides_error_contract(overrides):
    t0 = time.perf_counter()
    try:
        env = uav_swarm_v2.parallel_env("find_target_9x10", **overrides)
        env.reset(seed=0)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        assert len(msg) <= 1000
        named = [k for k in overrides if k in msg] + [
            k
            for k in (
                "camera",
                "rewards",
                "random",
                "faults",
                "scenario",
                "n_obstacles",
                "n_agents",
                "obstacles",
                "target",
                "takeoff_layout",
                "zone",
                "coverage_cell",
                "max_speed",
                "lidar_rays",
                "cruise_altitude",
            )
            if k in msg
        ]
        assert named, msg
    except RAW as exc:  # pragma: no cover - the contract
        pytest.fail(f"raw {type(exc).__name__} for {str(overrides)[:200]}: {exc}")
    assert time.perf_counter() - t0 < 2.0
    assert math.isfinite(time.perf_counter())
