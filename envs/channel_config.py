"""Validation of a scenario's channel keys, and the `ChannelModel` they describe.

The keys live on `swarmzoo.envs.config.ScenarioConfig` (flat, like every scenario key); what they
mean is in `swarmzoo.envs.channel`. Limits: ``comm_dim`` <= 64 floats, ``comms_slots`` <= 64
messages per party per step, ``comms_packet_bytes`` in [16, 4096] (the codec's header needs 16).
Budgets (per world, `MAX_CHANNEL_CELLS` values each): the comm mailboxes and the vectors in
flight, ``(delay steps + 2) x P x P x (comm_dim + 3)`` for ``P`` parties and the longest delay
``ceil((comms_latency_s + comms_jitter_s) / dt)``; the packet inboxes read per step,
``P x comms_slots x (comms_packet_bytes + 4)``.
"""

from __future__ import annotations

from typing import Any

from swarmzoo.envs.channel import (
    COMM_SLOT_EXTRA,
    PACKET_IN_HEADER,
    ChannelModel,
    n_parties,
)
from swarmzoo.envs.validation import check, check_int, check_real, one_of, short

STATION_MODES = ("party", "none")
MAX_COMM_DIM = 64
MAX_SLOTS = 64
MAX_STATION_SLOTS = 4096
MAX_QUEUE_LEN = 1_000_000
MIN_PACKET_BYTES = 16
MAX_PACKET_BYTES = 4096
#: Channel memory budget per world (values; ~256 MB of float32).
MAX_CHANNEL_CELLS = 2**26


def check_channel_keys(cfg: Any) -> None:
    """Raise ValueError naming the first bad channel key of ``cfg`` (a `ScenarioConfig`)."""
    check_real(cfg.comms_latency_s, "comms_latency_s", 0.0, 3600.0, lo_open=False)
    check(
        isinstance(cfg.comms_loss_prob, (int, float))
        and not isinstance(cfg.comms_loss_prob, bool)
        and 0 <= cfg.comms_loss_prob < 1,
        "comms_loss_prob",
        f"must be in [0, 1), got {short(cfg.comms_loss_prob)}",
    )
    check_real(cfg.comms_jitter_s, "comms_jitter_s", 0.0, 3600.0, lo_open=False)
    if cfg.comms_range_m is not None:
        check_real(cfg.comms_range_m, "comms_range_m", 0.0, 1e6)
    check_int(cfg.comms_slots, "comms_slots", 1, MAX_SLOTS)
    if cfg.comms_station_slots is not None:
        check_int(cfg.comms_station_slots, "comms_station_slots", 1, MAX_STATION_SLOTS)
    check_int(cfg.comms_queue_len, "comms_queue_len", 1, MAX_QUEUE_LEN)
    check_int(cfg.comms_packet_bytes, "comms_packet_bytes", MIN_PACKET_BYTES, MAX_PACKET_BYTES)
    check_int(cfg.comm_dim, "comm_dim", 0, MAX_COMM_DIM)
    check(
        isinstance(cfg.packets, bool),
        "packets",
        f"must be true or false, got {short(cfg.packets)}",
    )
    one_of(cfg.station, "station", STATION_MODES)
    m = channel_model(cfg)
    P = n_parties(cfg.n_agents, m)
    if m.comm_dim:
        steps = m.delay_steps(cfg.physics.dt, m.jitter_s)
        cells = (steps + 2) * P * P * (m.comm_dim + COMM_SLOT_EXTRA)
        check(
            cells <= MAX_CHANNEL_CELLS,
            "comm_dim",
            f"the comm mailboxes of {P} parties x {m.comm_dim} floats over {steps} steps of "
            f"latency and jitter need {cells:.3g} values; the budget is {MAX_CHANNEL_CELLS:.3g} "
            "(lower comm_dim, n_agents or comms_latency_s + comms_jitter_s)",
        )
    if m.packets:
        cells = (P * m.slots + m.station_slots) * (m.packet_bytes + PACKET_IN_HEADER)
        check(
            cells <= MAX_CHANNEL_CELLS,
            "comms_slots",
            f"the packet inboxes of {P} parties x {m.slots} slots x {m.packet_bytes} bytes need "
            f"{cells:.3g} values; the budget is {MAX_CHANNEL_CELLS:.3g} (lower comms_slots, "
            "comms_packet_bytes or n_agents)",
        )


def channel_model(cfg: Any) -> ChannelModel:
    """The `ChannelModel` of a validated `ScenarioConfig`."""
    return ChannelModel(
        latency_s=float(cfg.comms_latency_s),
        loss_prob=float(cfg.comms_loss_prob),
        jitter_s=float(cfg.comms_jitter_s),
        range_m=None if cfg.comms_range_m is None else float(cfg.comms_range_m),
        slots=int(cfg.comms_slots),
        station_slots=int(
            max(cfg.comms_slots, cfg.n_agents)
            if cfg.comms_station_slots is None
            else cfg.comms_station_slots
        ),
        queue_len=int(cfg.comms_queue_len),
        packet_bytes=int(cfg.comms_packet_bytes),
        comm_dim=int(cfg.comm_dim),
        packets=bool(cfg.packets),
        station=cfg.station == "party",
    )
