"""The named layout of each agent's flat observation vector.

Planners and learned controllers index observations by name through `ObsLayout`, never by a
magic number. All quantities are SI and in the world frame (x right, y up, z altitude).

Fields, in order (``K`` = number of lidar rays, ``M`` = number of teammates reported):

=================  =====  ===========================================================
name               size   meaning
=================  =====  ===========================================================
``pos``            3      x, y, z of the drone (m)
``yaw``            1      heading (rad, wrapped to [-pi, pi)); 0 = +x, counter-clockwise
``vel``            3      vx, vy, vz (m/s), world frame
``yaw_rate``       1      rad/s
``flight_state``   4      one-hot: landed, flying, crashed, failed
``lidar``          K      range of each ray (m), ray i at yaw + 2*pi*i/K; max range = no hit
``teammates``      4*M    per nearest teammate: dx, dy, dz (m, relative), valid (0/1);
                          sorted by distance, zero-padded when fewer teammates are alive
                          within the proximity sensor's range (the lidar range)
``target``         4      visible (0/1), dx, dy, dz (m, relative) of the target when the
                          camera sees it this step, zeros otherwise
``elapsed``        1      time since the mission started (s): the drone's own clock
``comm``           C*(D+3) with ``comm_dim`` D > 0: one slot per other party (C = parties
                          - 1, in party index order): the newest D-float vector delivered
                          from it, its sender index, age (s) and valid (0/1)
``packets``        S*(4+P) with ``packets``: S slots of delivered byte packets, oldest first:
                          valid (0/1), sender index, age (s), length, then P bytes (0-255)
=================  =====  ===========================================================

The ground station's observation (`StationLayout`) is ``elapsed``, ``comm`` and ``packets``
only: what its clock says and what it received.

Every field is an *onboard* quantity (docs/design.md, "Contracts"): what the drone's own state
estimator, lidar, proximity sensor, camera and clock give it, and what its radio received
(``comm``, ``packets``). Team knowledge (coverage so far, whether someone found the target) is
not observed; it reaches a drone only as messages through the env's lossy channel.
(``uav_swarm_v0`` had a ``progress`` field holding the env's ground-truth team coverage
and "target found by anyone": judge state, removed in v1.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLIGHT_STATES = ("landed", "flying", "crashed", "failed")


def _unknown(what: str, name: str, names: tuple[str, ...]) -> str:
    import difflib

    close = difflib.get_close_matches(str(name), names, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {what} {name!r}{hint}; fields are {names}"


def _channel_fields(lay) -> list[tuple[str, int]]:
    out = []
    if lay.comm_dim:
        out.append(("comm", lay.comm_slots * (lay.comm_dim + 3)))
    if lay.packet_slots:
        out.append(("packets", lay.packet_slots * (4 + lay.packet_bytes)))
    return out


def _set_slices(lay, sizes: list[tuple[str, int]]) -> None:
    slices: dict[str, slice] = {}
    start = 0
    for name, n in sizes:
        slices[name] = slice(start, start + n)
        start += n
    object.__setattr__(lay, "slices", slices)
    object.__setattr__(lay, "size", start)


class _Fields:
    """Named-field access shared by the layouts."""

    slices: dict[str, slice]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.slices)

    def get(self, vec: np.ndarray, name: str) -> np.ndarray:
        """The field ``name`` of a vector (works on ``(..., size)`` batches)."""
        try:
            return vec[..., self.slices[name]]
        except KeyError:
            raise KeyError(_unknown("observation field", name, self.names)) from None

    def comm_slots_of(self, vec: np.ndarray) -> np.ndarray:
        """``(C, D + 3)`` rows of the ``comm`` field: payload, sender, age, valid."""
        return self.get(vec, "comm").reshape(self.comm_slots, self.comm_dim + 3)


@dataclass(frozen=True)
class ObsLayout(_Fields):
    """Slices of the named fields of one agent's observation vector."""

    n_lidar_rays: int
    n_teammates: int
    comm_slots: int = 0
    comm_dim: int = 0
    packet_slots: int = 0
    packet_bytes: int = 0
    slices: dict[str, slice] = field(init=False, repr=False, compare=False)
    size: int = field(init=False)

    def __post_init__(self) -> None:
        if self.n_lidar_rays < 1:
            raise ValueError(f"ObsLayout.n_lidar_rays must be >= 1, got {self.n_lidar_rays}")
        if self.n_teammates < 0:
            raise ValueError(f"ObsLayout.n_teammates must be >= 0, got {self.n_teammates}")
        sizes = [
            ("pos", 3),
            ("yaw", 1),
            ("vel", 3),
            ("yaw_rate", 1),
            ("flight_state", len(FLIGHT_STATES)),
            ("lidar", self.n_lidar_rays),
            ("teammates", 4 * self.n_teammates),
            ("target", 4),
            ("elapsed", 1),
            *_channel_fields(self),
        ]
        _set_slices(self, sizes)

    def flight_state(self, obs: np.ndarray) -> str:
        """Name of the flight state encoded in a single observation."""
        return FLIGHT_STATES[int(np.argmax(self.get(obs, "flight_state")))]

    def teammates(self, obs: np.ndarray) -> np.ndarray:
        """``(M, 4)`` rows of dx, dy, dz, valid."""
        return self.get(obs, "teammates").reshape(self.n_teammates, 4)


@dataclass(frozen=True)
class StationLayout(_Fields):
    """Slices of the ground station's observation: ``elapsed`` (s), ``comm``, ``packets``."""

    comm_slots: int = 0
    comm_dim: int = 0
    packet_slots: int = 0
    packet_bytes: int = 0
    slices: dict[str, slice] = field(init=False, repr=False, compare=False)
    size: int = field(init=False)

    def __post_init__(self) -> None:
        _set_slices(self, [("elapsed", 1), *_channel_fields(self)])


@dataclass(frozen=True)
class ActionLayout(_Fields):
    """Slices of one party's action: ``move`` (the drone's ``[vx, vy, (vz,) yaw_rate]``, absent
    for the station), ``comm`` (``comm_dim`` floats in [-1, 1], broadcast) and ``packets``
    (``slots`` x (destination, length, ``packet_bytes`` bytes); length 0 = no packet; the
    destination is a party index, or the number of parties for a broadcast)."""

    move_dim: int
    comm_dim: int = 0
    packet_slots: int = 0
    packet_bytes: int = 0
    slices: dict[str, slice] = field(init=False, repr=False, compare=False)
    size: int = field(init=False)

    def __post_init__(self) -> None:
        sizes = [("move", self.move_dim)] if self.move_dim else []
        if self.comm_dim:
            sizes.append(("comm", self.comm_dim))
        if self.packet_slots:
            sizes.append(("packets", self.packet_slots * (2 + self.packet_bytes)))
        _set_slices(self, sizes)
