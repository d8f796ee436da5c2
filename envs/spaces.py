"""The parties' observation, action and state spaces of a scenario, and action checking.

One home for the bounds of every field (`ObsLayout`, `StationLayout`, `ActionLayout`, the state
layout): the PettingZoo env, the vector env and the core all read a `PartySpaces`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from swarmzoo.envs.channel import STATION, ChannelModel, n_parties
from swarmzoo.envs.channel_config import channel_model
from swarmzoo.envs.observation_layout import ActionLayout, ObsLayout, StationLayout
from swarmzoo.envs.validation import short

#: Global-state entries per drone: pos(3), yaw(1), vel(3), flight_state one-hot(4).
STATE_PER_DRONE = 11


class StateLayout(dict):
    """Named slices of the global state vector (a dict) with the vector's ``size``.

    ``drones`` is ``n_agents`` rows of pos(3), yaw(1), vel(3), flight_state(4), flattened; then
    ``elapsed_frac``, ``coverage``, ``target_found``, ``target_present``, ``target_xyz`` (3).
    """

    def __init__(self, n_agents: int) -> None:
        d = n_agents * STATE_PER_DRONE
        super().__init__(
            drones=slice(0, d),
            elapsed_frac=slice(d, d + 1),
            coverage=slice(d + 1, d + 2),
            target_found=slice(d + 2, d + 3),
            target_present=slice(d + 3, d + 4),
            target_xyz=slice(d + 4, d + 7),
        )
        self.size = d + 7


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


def _filler(layout: Any, size: int):
    lo = np.zeros(size, dtype=np.float32)
    hi = np.zeros(size, dtype=np.float32)

    def put(name: str, low: list[float], high: list[float]) -> None:
        s = layout.slices[name]
        k = s.stop - s.start
        lo[s] = np.resize(np.asarray(low, dtype=np.float32), k)
        hi[s] = np.resize(np.asarray(high, dtype=np.float32), k)

    return lo, hi, put


def _channel_bounds(put, ch: ChannelModel, P: int, horizon: float) -> None:
    if ch.comm_dim:
        k = ch.comm_dim
        put("comm", [-1.0] * k + [0, 0, 0], [1.0] * k + [P - 1, horizon, 1])
    if ch.packets:
        b = ch.packet_bytes
        put("packets", [0, 0, 0, 0] + [0] * b, [1, P - 1, horizon, b] + [255] * b)


def build_spaces(cfg: Any) -> PartySpaces:
    """The `PartySpaces` of a validated `ScenarioConfig`."""
    ph, ch = cfg.physics, channel_model(cfg)
    n = cfg.n_agents
    P = n_parties(n, ch)
    horizon = cfg.max_steps * ph.dt
    pk_slots = ch.slots if ch.packets else 0
    L = ObsLayout(ph.lidar_rays, ph.n_teammates, P - 1, ch.comm_dim, pk_slots, ch.packet_bytes)
    W, H = cfg.zone
    if cfg.random is not None:
        W = H = max(W, H, cfg.random.zone_m[1])
    zmax, vmax = ph.max_altitude, 2.0 * ph.max_speed
    lo, hi, put = _filler(L, L.size)
    put("pos", [0, 0, 0], [W, H, zmax])
    put("yaw", [-math.pi], [math.pi])
    put("vel", [-vmax, -vmax, -2 * ph.max_vz], [vmax, vmax, 2 * ph.max_vz])
    put("yaw_rate", [-ph.max_yaw_rate], [ph.max_yaw_rate])
    put("flight_state", [0], [1])
    put("lidar", [0], [ph.lidar_range])
    put("teammates", [-W, -H, -zmax, 0], [W, H, zmax, 1])
    put("target", [0, -W, -H, -zmax], [1, W, H, zmax])
    put("elapsed", [0], [horizon])
    _channel_bounds(put, ch, P, horizon)
    move = 3 if ph.mode == "2d" else 4
    A = ActionLayout(move, ch.comm_dim, pk_slots, ch.packet_bytes)
    alo, ahi, aput = _filler(A, A.size)
    aput("move", [-1.0], [1.0])
    _action_channel_bounds(aput, ch, P)
    st_lay = st_lo = st_hi = st_act = sa_lo = sa_hi = None
    if ch.station:
        st_slots = ch.station_slots if ch.packets else 0
        st_lay = StationLayout(n, ch.comm_dim, st_slots, ch.packet_bytes)
        st_lo, st_hi, sput = _filler(st_lay, st_lay.size)
        sput("elapsed", [0], [horizon])
        _channel_bounds(sput, ch, P, horizon)
        st_act = ActionLayout(0, ch.comm_dim, st_slots, ch.packet_bytes)
        sa_lo, sa_hi, saput = _filler(st_act, st_act.size)
        _action_channel_bounds(saput, ch, P)
    S = state_layout(n)
    s_lo = np.zeros(S.size, dtype=np.float32)
    s_hi = np.ones(S.size, dtype=np.float32)
    per = [L.slices[k] for k in ("pos", "yaw", "vel", "flight_state")]
    for i in range(n):
        j = i * STATE_PER_DRONE
        for sl in per:
            k = sl.stop - sl.start
            s_lo[j : j + k], s_hi[j : j + k] = lo[sl], hi[sl]
            j += k
    t = S["target_xyz"]
    s_lo[t], s_hi[t] = lo[L.slices["pos"]], hi[L.slices["pos"]]
    # The marker's facing is a property of the (hidden) target, not of the camera: the brief's
    # camera model leaves it out; the env's own sensors keep it.
    camera = dataclasses.replace(ph.camera, marker_facing_deg=None)
    return PartySpaces(
        ch, n, P, L, st_lay, A, st_act, lo, hi, st_lo, st_hi, alo, ahi, sa_lo, sa_hi,
        S, s_lo, s_hi, camera,
    )  # fmt: skip


def _action_channel_bounds(put, ch: ChannelModel, P: int) -> None:
    if ch.comm_dim:
        put("comm", [-1.0], [1.0])
    if ch.packets:
        b = ch.packet_bytes
        put("packets", [0, 0] + [0] * b, [P, b] + [255] * b)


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
