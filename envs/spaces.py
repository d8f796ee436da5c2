"""The parties' observation, action and state spaces of a scenario, and action checking.

The layouts (`ObsLayout`, `StationLayout`, `ActionLayout`, `StateLayout`) and the bounds of every
field come from the rows of the field table (`swarmzoo.envs.field_table`), evaluated on the
scenario's `Extents` (`extents`): the PettingZoo env, the vector env and the core all read the
resulting `PartySpaces`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from swarmzoo.envs.channel import STATION, ChannelModel, n_parties
from swarmzoo.envs.channel_config import channel_model
from swarmzoo.envs.field_table import (
    ACTION,
    DRONE_OBS,
    STATE,
    STATE_DRONE_FIELDS,
    STATION_OBS,
    Extents,
    Field,
    sizes,
    state_per_drone,
)
from swarmzoo.envs.observation_layout import ActionLayout, ObsLayout, StationLayout
from swarmzoo.envs.validation import short

#: Global-state entries per drone: pos(3), yaw(1), vel(3), flight_state one-hot(4).
STATE_PER_DRONE = state_per_drone()


class StateLayout(dict):
    """Named slices of the global state vector (a dict) with the vector's ``size``.

    ``drones`` is ``n_agents`` rows of the drone fields `STATE_DRONE_FIELDS` (pos(3), yaw(1),
    vel(3), flight_state(4)), flattened; then the fields of `STATE` (``elapsed_frac``,
    ``coverage``, ``target_found``, ``target_present``, ``target_xyz`` (3)).
    """

    def __init__(self, n_agents: int) -> None:
        start = n_agents * STATE_PER_DRONE
        slices = {"drones": slice(0, start)}
        for name, k in sizes(STATE, None):
            slices[name] = slice(start, start + k)
            start += k
        super().__init__(slices)
        self.size = start

    @property
    def slices(self) -> dict[str, slice]:
        """The named slices (this dict), as the other layouts name theirs."""
        return self


def state_layout(n_agents: int) -> StateLayout:
    """Named slices of the global state vector of an ``n_agents`` swarm (`UavSwarmEnv.state`)."""
    return StateLayout(n_agents)


@dataclass(frozen=True)
class PartySpaces:
    """Layouts and bounds of every party of a scenario (see the module docstring)."""

    channel: ChannelModel
    n_agents: int
    n_parties: int
    obs_layout: ObsLayout
    station_layout: StationLayout | None
    act_layout: ActionLayout
    station_act_layout: ActionLayout | None
    obs_low: np.ndarray
    obs_high: np.ndarray
    station_low: np.ndarray | None
    station_high: np.ndarray | None
    act_low: np.ndarray
    act_high: np.ndarray
    station_act_low: np.ndarray | None
    station_act_high: np.ndarray | None
    state_layout: StateLayout
    state_low: np.ndarray
    state_high: np.ndarray
    brief_camera: Any

    @property
    def agents(self) -> list[str]:
        names = [f"uav_{i}" for i in range(self.n_agents)]
        return names + [STATION] if self.station_layout is not None else names

    def observation_space(self, station: bool = False) -> spaces.Box:
        if station:
            return spaces.Box(self.station_low, self.station_high, dtype=np.float32)
        return spaces.Box(self.obs_low, self.obs_high, dtype=np.float32)

    def action_space(self, station: bool = False) -> spaces.Box:
        if station:
            return spaces.Box(self.station_act_low, self.station_act_high, dtype=np.float32)
        return spaces.Box(self.act_low, self.act_high, dtype=np.float32)

    def state_space(self) -> spaces.Box:
        return spaces.Box(self.state_low, self.state_high, dtype=np.float32)


def extents(cfg: Any) -> Extents:
    """The `Extents` the field bounds of a validated `ScenarioConfig` are evaluated on."""
    ph, ch = cfg.physics, channel_model(cfg)
    W, H = cfg.largest_zone
    return Extents(
        W=W,
        H=H,
        z_max=ph.max_altitude,
        v_max=2.0 * ph.max_speed,
        vz_max=2 * ph.max_vz,
        yaw_rate_max=ph.max_yaw_rate,
        lidar_range=ph.lidar_range,
        horizon=cfg.max_steps * ph.dt,
        parties=n_parties(cfg.n_agents, ch),
        comm_dim=ch.comm_dim,
        packet_bytes=ch.packet_bytes,
    )


def field_bounds(table: tuple[Field, ...], layout: Any, e: Extents) -> tuple[np.ndarray, ...]:
    """``(low, high)`` float32 vectors of ``layout``: each field of ``table`` it holds gets its
    row's bounds, one slot's pattern repeated to fill the field."""
    lo = np.zeros(layout.size, dtype=np.float32)
    hi = np.zeros(layout.size, dtype=np.float32)
    for f in table:
        s = layout.slices.get(f.name)
        if s is None:
            continue
        low, high = f.bounds(e)
        k = s.stop - s.start
        lo[s] = np.resize(np.asarray(low, dtype=np.float32), k)
        hi[s] = np.resize(np.asarray(high, dtype=np.float32), k)
    return lo, hi


def build_spaces(cfg: Any) -> PartySpaces:
    """The `PartySpaces` of a validated `ScenarioConfig`."""
    ph, ch = cfg.physics, channel_model(cfg)
    n = cfg.n_agents
    e = extents(cfg)
    P = e.parties
    pk_slots = ch.slots if ch.packets else 0
    L = ObsLayout(ph.lidar_rays, ph.n_teammates, P - 1, ch.comm_dim, pk_slots, ch.packet_bytes)
    lo, hi = field_bounds(DRONE_OBS, L, e)
    move = 3 if ph.mode == "2d" else 4
    A = ActionLayout(move, ch.comm_dim, pk_slots, ch.packet_bytes)
    alo, ahi = field_bounds(ACTION, A, e)
    st_lay = st_lo = st_hi = st_act = sa_lo = sa_hi = None
    if ch.station:
        st_slots = ch.station_slots if ch.packets else 0
        st_lay = StationLayout(n, ch.comm_dim, st_slots, ch.packet_bytes)
        st_lo, st_hi = field_bounds(STATION_OBS, st_lay, e)
        st_act = ActionLayout(0, ch.comm_dim, st_slots, ch.packet_bytes)
        sa_lo, sa_hi = field_bounds(ACTION, st_act, e)
    S = state_layout(n)
    s_lo, s_hi = field_bounds(STATE, S, e)
    per = [L.slices[k] for k in STATE_DRONE_FIELDS]
    for i in range(n):
        j = i * STATE_PER_DRONE
        for sl in per:
            k = sl.stop - sl.start
            s_lo[j : j + k], s_hi[j : j + k] = lo[sl], hi[sl]
            j += k
    # The marker's facing is a property of the (hidden) target, not of the camera: the brief's
    # camera model leaves it out; the env's own sensors keep it.
    camera = dataclasses.replace(ph.camera, marker_facing_deg=None)
    return PartySpaces(
        ch, n, P, L, st_lay, A, st_act, lo, hi, st_lo, st_hi, alo, ahi, sa_lo, sa_hi,
        S, s_lo, s_hi, camera,
    )  # fmt: skip


def parse_outbox(
    values: np.ndarray, party: str, ch: ChannelModel, P: int, station: bool = False
) -> list[tuple[int, bytes]]:
    """The ``[(dst, payload)]`` packets of one party's finite ``packets`` action field.

    Each value is read as ``floor(value)`` (so every sample of the action space is a valid
    outbox); a destination outside ``[0, P]`` (``P`` = broadcast), a length outside
    ``[0, packet_bytes]`` or a byte outside ``[0, 255]`` raises ValueError naming the party,
    the slot and the field. Bytes past a packet's length are not sent.
    """
    b = ch.packet_bytes
    slots = ch.station_slots if station else ch.slots
    rows = np.asarray(values, dtype=np.float64).reshape(slots, 2 + b)
    lengths = np.floor(rows[:, 1])
    if not lengths.any():
        return []  # the common case: nothing to send
    rows = np.floor(rows)
    out: list[tuple[int, bytes]] = []
    for j, row in enumerate(rows):
        dst, k = row[0], row[1]
        if k == 0:
            continue
        where = f"actions[{short(party, 60)}] packets slot {j}"
        if not 0 <= k <= b:
            why = "comms_packet_bytes: oversized packet" if k > b else "negative"
            raise ValueError(f"{where}: length {k:g} is not in [0, {b}] ({why})")
        if not 0 <= dst <= P:
            raise ValueError(
                f"{where}: destination {dst:g} is not a party; parties are 0..{P - 1}, "
                f"{P} = broadcast"
            )
        payload = row[2 : 2 + int(k)]
        if payload.min() < 0 or payload.max() > 255:
            raise ValueError(f"{where}: bytes must lie in [0, 255], got {short(payload.tolist())}")
        out.append((int(dst), payload.astype(np.uint8).tobytes()))
    return out
