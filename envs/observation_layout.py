"""The named layout of each agent's flat observation vector.

Planners and learned controllers index observations by name through `ObsLayout`, never by a
magic number. All quantities are SI and in the world frame (x right, y up, z altitude).

Each layout's fields, their order, sizes and bounds are the rows of the field table
(`swarmzoo.envs.field_table`; rendered in docs/observations.md). The ground station's
observation (`StationLayout`) is ``elapsed``, ``comm`` and ``packets`` only: what its clock says
and what it received.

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
from swarmzoo.envs.field_table import ACTION, DRONE_OBS, FLIGHT_STATES, STATION_OBS, sizes

__all__ = ["FLIGHT_STATES", "ActionLayout", "ObsLayout", "StationLayout"]


def _unknown(what: str, name: str, names: tuple[str, ...]) -> str:
    import difflib

    close = difflib.get_close_matches(str(name), names, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {what} {name!r}{hint}; fields are {names}"


def _set_slices(lay, rows: list[tuple[str, int]]) -> None:
    slices: dict[str, slice] = {}
    start = 0
    for name, n in rows:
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
        _set_slices(self, sizes(DRONE_OBS, self))

    def flight_state(self, obs: np.ndarray) -> str:
        """Name of the flight state encoded in a single observation."""
        return FLIGHT_STATES[int(self.get(obs, "flight_state").argmax())]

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
        _set_slices(self, sizes(STATION_OBS, self))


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
        _set_slices(self, sizes(ACTION, self))
