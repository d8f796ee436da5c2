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
=================  =====  ===========================================================

Every field is an *onboard* quantity (DESIGN.md, "Contracts"): what the drone's own state
estimator, lidar, proximity sensor, camera and clock give it. Team knowledge (coverage so far,
whether someone found the target) is not observed; it travels through the planners' lossy
channel. (``uav_swarm_v0`` had a ``progress`` field holding the env's ground-truth team coverage
and "target found by anyone": judge state, removed in v1.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLIGHT_STATES = ("landed", "flying", "crashed", "failed")


@dataclass(frozen=True)
class ObsLayout:
    """Slices of the named fields of one agent's observation vector."""

    n_lidar_rays: int
    n_teammates: int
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
        ]
        slices: dict[str, slice] = {}
        start = 0
        for name, n in sizes:
            slices[name] = slice(start, start + n)
            start += n
        object.__setattr__(self, "slices", slices)
        object.__setattr__(self, "size", start)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.slices)

    def get(self, obs: np.ndarray, name: str) -> np.ndarray:
        """The field ``name`` of an observation (works on ``(..., size)`` batches)."""
        try:
            return obs[..., self.slices[name]]
        except KeyError:
            raise KeyError(f"unknown observation field {name!r}; fields are {self.names}") from None

    def flight_state(self, obs: np.ndarray) -> str:
        """Name of the flight state encoded in a single observation."""
        return FLIGHT_STATES[int(np.argmax(self.get(obs, "flight_state")))]

    def teammates(self, obs: np.ndarray) -> np.ndarray:
        """``(M, 4)`` rows of dx, dy, dz, valid."""
        return self.get(obs, "teammates").reshape(self.n_teammates, 4)
