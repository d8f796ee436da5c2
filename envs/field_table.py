"""The one table of the parties' observation, state and action fields.

Each row (`Field`) gives a field's name, its size (as a rule over the layout's dimensions and as
the symbol the documentation shows), units, bounds (as a rule over the scenario's `Extents` and
as text) and what computes it. Everything else reads these rows: the layouts' order and sizes
(`swarmzoo.envs.observation_layout`), the spaces' bounds, which observations are clipped to, and
the global state's layout (`swarmzoo.envs.spaces`), the order `SwarmCore.observe` and
`SwarmCore.state` write (`swarmzoo.envs.swarm_core`), and the documentation: docs/observations.md
and the table of `UavSwarmEnv`'s page are renders of it (`swarmzoo.envs.field_docs`), checked by
the test suite.

Symbols: ``K`` lidar rays, ``M`` teammates reported, ``C`` parties - 1 (the other parties),
``D`` ``comm_dim``, ``S`` packet slots (``comms_slots``; the station: ``comms_station_slots``),
``P`` ``comms_packet_bytes``, ``N`` drones, ``W x H`` the largest zone the scenario draws
(`swarmzoo.envs.config.ScenarioConfig.largest_zone`), ``z_max`` ``max_altitude``,
``T = max_steps * dt``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

FLIGHT_STATES = ("landed", "flying", "crashed", "failed")

#: The fields a drone's action and observation carry only when the channel has them.
CHANNEL_FIELDS = ("comm", "packets")


@dataclass(frozen=True)
class Extents:
    """What the fields' bounds depend on (from the scenario: `swarmzoo.envs.spaces`).

    ``W``, ``H``: the largest zone (m); ``z_max``: ceiling (m); ``v_max``, ``vz_max``: the
    horizontal / vertical speed bounds (2 x ``max_speed``, 2 x ``max_vz``); ``yaw_rate_max``;
    ``lidar_range``; ``horizon`` (s, ``T``); ``parties``: number of parties; ``comm_dim`` and
    ``packet_bytes`` of the channel.
    """

    W: float
    H: float
    z_max: float
    v_max: float
    vz_max: float
    yaw_rate_max: float
    lidar_range: float
    horizon: float
    parties: int
    comm_dim: int
    packet_bytes: int


Bounds = tuple[list[float], list[float]]


@dataclass(frozen=True)
class Field:
    """One field of a vector: ``size(layout)`` values (None: absent from that layout), bounds
    ``bounds(extents) -> (low, high)`` repeated to fill the field (one slot's pattern), and the
    documentation's ``size_doc``, ``units``, ``range_doc`` (bounds) and ``source`` (what
    computes it)."""

    name: str
    size: Callable[[Any], int | None]
    size_doc: str
    units: str
    bounds: Callable[[Extents], Bounds]
    range_doc: str
    source: str


def _pos(e: Extents) -> Bounds:
    return [0, 0, 0], [e.W, e.H, e.z_max]


def _unit(e: Extents) -> Bounds:
    return [0], [1]


def _comm(lay: Any) -> int | None:
    return lay.comm_slots * (lay.comm_dim + 3) if lay.comm_dim else None


def _packets(lay: Any) -> int | None:
    return lay.packet_slots * (4 + lay.packet_bytes) if lay.packet_slots else None


ELAPSED = Field(
    "elapsed", lambda lay: 1, "1", "s", lambda e: ([0], [e.horizon]), "[0, T]",
    "the party's clock: steps x ``dt`` since the start",
)  # fmt: skip
COMM = Field(
    "comm", _comm, "C x (D + 3)", "--",
    lambda e: ([-1.0] * e.comm_dim + [0, 0, 0], [1.0] * e.comm_dim + [e.parties - 1, e.horizon, 1]),
    "with ``comm_dim`` D > 0: one slot per other party (C = parties - 1, in party index order): "
    "payload in [-1, 1]^D (the newest delivered from it), sender index, age in [0, T] s, "
    "valid {0, 1}; zeros until a first message arrives",
    "the env's channel (`ChannelPort.observe`): the newest ``comm`` vector delivered per sender",
)  # fmt: skip
PACKETS = Field(
    "packets", _packets, "S x (4 + P)", "--",
    lambda e: (
        [0, 0, 0, 0] + [0] * e.packet_bytes,
        [1, e.parties - 1, e.horizon, e.packet_bytes] + [255] * e.packet_bytes,
    ),
    "with ``packets``: S delivered packets, oldest first: valid {0, 1}, sender index, age (s), "
    "length in [0, P], then P = ``comms_packet_bytes`` bytes in [0, 255]",
    "the env's channel (`ChannelPort.observe`): the byte packets delivered this step",
)  # fmt: skip

#: A drone's observation, in order (`ObsLayout`).
DRONE_OBS: tuple[Field, ...] = (
    Field(
        "pos", lambda lay: 3, "3", "m", _pos, "x in [0, W], y in [0, H], z in [0, z_max]",
        "the drone's position and altitude (its state estimator), world frame",
    ),
    Field(
        "yaw", lambda lay: 1, "1", "rad", lambda e: ([-math.pi], [math.pi]),
        "[-pi, pi]; 0 = +x, counter-clockwise", "the drone's heading, wrapped to [-pi, pi)",
    ),
    Field(
        "vel", lambda lay: 3, "3", "m/s",
        lambda e: ([-e.v_max, -e.v_max, -e.vz_max], [e.v_max, e.v_max, e.vz_max]),
        "vx, vy in +-2 ``max_speed`` (+-2); vz in +-2 ``max_vz`` (+-1.4)",
        "the drone's velocity vx, vy, vz, world frame",
    ),
    Field(
        "yaw_rate", lambda lay: 1, "1", "rad/s",
        lambda e: ([-e.yaw_rate_max], [e.yaw_rate_max]), "+- ``max_yaw_rate`` (+-pi/2)",
        "the drone's yaw rate",
    ),
    Field(
        "flight_state", lambda lay: len(FLIGHT_STATES), "4", "--", _unit,
        "one-hot {0, 1}: landed, flying, crashed, failed", "the drone's flight state, one-hot",
    ),
    Field(
        "lidar", lambda lay: lay.n_lidar_rays, "K", "m", lambda e: ([0], [e.lidar_range]),
        "[0, ``lidar_range``] (4 m); ``lidar_range`` = no hit",
        "planar lidar: ray i at yaw + 2 pi i / K, against obstacles, walls and flying drones",
    ),
    Field(
        "teammates", lambda lay: 4 * lay.n_teammates, "4 x M", "m, --",
        lambda e: ([-e.W, -e.H, -e.z_max, 0], [e.W, e.H, e.z_max, 1]),
        "per nearest teammate dx in +-W, dy in +-H, dz in +-z_max, valid {0, 1}; zero rows when "
        "fewer are within range",
        "proximity sensor: the M nearest alive (landed or flying) drones within ``lidar_range``, "
        "nearest first, relative offsets",
    ),
    Field(
        "target", lambda lay: 4, "4", "--, m",
        lambda e: ([0, -e.W, -e.H, -e.z_max], [1, e.W, e.H, e.z_max]),
        "visible {0, 1}, dx in +-W, dy in +-H, dz in +-z_max (zeros when the camera does not see "
        "it this step)",
        "forward camera: the target's relative offset when its marker is read this step",
    ),
    ELAPSED,
    COMM,
    PACKETS,
)  # fmt: skip

#: The ground station's observation, in order (`StationLayout`): its clock and what it received.
STATION_OBS: tuple[Field, ...] = (ELAPSED, COMM, PACKETS)

#: A drone's action, in order (`ActionLayout`); the station's has no ``move``.
ACTION: tuple[Field, ...] = (
    Field(
        "move", lambda lay: lay.move_dim or None, "4 (2d: 3)", "--", lambda e: ([-1.0], [1.0]),
        "[-1, 1]", "normalised world-frame ``[vx, vy, (vz,) yaw_rate]``, scaled by "
        "``max_speed``, ``max_vz``, ``max_yaw_rate``",
    ),
    Field(
        "comm", lambda lay: lay.comm_dim or None, "D", "--", lambda e: ([-1.0], [1.0]),
        "[-1, 1]", "the floats the party broadcasts this step",
    ),
    Field(
        "packets", lambda lay: lay.packet_slots * (2 + lay.packet_bytes) or None,
        "S x (2 + P)", "--",
        lambda e: (
            [0, 0] + [0] * e.packet_bytes, [e.parties, e.packet_bytes] + [255] * e.packet_bytes
        ),
        "destination in [0, parties] (parties = broadcast), length in [0, P] (0 = no packet), "
        "P bytes in [0, 255]; read as their floor", "the party's byte-packet outbox",
    ),
)  # fmt: skip

#: The drone fields each drone's row of the global state repeats, in order (``N x 11``).
STATE_DRONE_FIELDS = ("pos", "yaw", "vel", "flight_state")

#: The global state's fields after the drones' rows, in order (`StateLayout`).
STATE: tuple[Field, ...] = (
    Field(
        "elapsed_frac", lambda lay: 1, "1", "--", _unit, "[0, 1]",
        "elapsed fraction of the step limit: steps / ``max_steps``",
    ),
    Field(
        "coverage", lambda lay: 1, "1", "--", _unit, "[0, 1]",
        "team coverage: fraction of the free area seen",
    ),
    Field("target_found", lambda lay: 1, "1", "--", _unit, "{0, 1}", "someone saw the target"),
    Field(
        "target_present", lambda lay: 1, "1", "--", _unit, "{0, 1}", "the scenario has a target",
    ),
    Field(
        "target_xyz", lambda lay: 3, "3", "m", _pos, "as ``pos``",
        "the target's position (zeros without a target)",
    ),
)  # fmt: skip


def row_of(table: tuple[Field, ...], name: str) -> Field:
    """The row ``name`` of ``table``."""
    return next(f for f in table if f.name == name)


def sizes(table: tuple[Field, ...], layout: Any) -> list[tuple[str, int]]:
    """``[(name, size)]`` of the fields of ``table`` present in ``layout``, in order."""
    out = []
    for f in table:
        n = f.size(layout)
        if n is not None:
            out.append((f.name, n))
    return out


def state_per_drone() -> int:
    """Entries of one drone's row of the global state (pos 3, yaw 1, vel 3, flight_state 4)."""
    return sum(row_of(DRONE_OBS, k).size(None) for k in STATE_DRONE_FIELDS)
