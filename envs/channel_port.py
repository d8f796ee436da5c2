"""`ChannelPort`: where the batched core meets its channel (`swarmzoo.envs.channel`).

The core hands the port each step's messages (`send`, from where the drones are when the step
starts) and asks it for the channel's part of every observation (`observe`): the drones'
``comm`` and ``packets`` fields, and the ground station's whole observation (its clock and what
it received), kept in `station_obs`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from swarmzoo.envs.channel import BatchChannel
from swarmzoo.envs.spaces import PartySpaces


class ChannelPort:
    """The channel of ``B`` worlds with the parties of ``sp``."""

    def __init__(self, sp: PartySpaces, B: int, dt: float, horizon_s: float) -> None:
        self.sp, self.ch, self.B, self.n, self.P = sp, sp.channel, B, sp.n_agents, sp.n_parties
        self.dt = dt
        self.channel = BatchChannel(self.ch, B, self.n, dt, horizon_s)
        self.station = sp.station_layout is not None
        #: ``(B, station_obs_dim)``: the station's observation of the last `observe`.
        self.station_obs = (
            np.zeros((B, sp.station_layout.size), dtype=np.float32) if self.station else None
        )

    def reset_world(self, b: int, rng: np.random.Generator) -> None:
        self.channel.reset_world(b, rng)

    def send(
        self,
        steps: np.ndarray,
        live: np.ndarray,
        pos3: np.ndarray,
        comm: np.ndarray | None,
        packets: Any,
        station_sends: bool,
    ) -> None:
        """Hand this step's messages to the channel (``live``: the drones live at its start)."""
        n = self.n
        if comm is not None:
            sending = np.zeros((self.B, self.P), dtype=bool)
            sending[:, :n] = live
            if self.station:
                sending[:, n] = station_sends
            self.channel.send_comm(steps, comm, sending, pos3)
        if packets:
            for b, sends in enumerate(packets):
                for src, pk in sends:
                    if pk and (src >= n or live[b, src]):
                        self.channel.send_packets(b, int(steps[b]), src, pk, pos3[b])

    def _alive(self, live: np.ndarray) -> np.ndarray:
        alive = np.ones((len(live), self.P), dtype=bool)
        alive[:, : self.n] = live
        return alive

    def observe(self, steps: np.ndarray, live: np.ndarray, ix: Any, B: int) -> list[np.ndarray]:
        """Deliver what is due now; return the drones' ``comm`` / ``packets`` fields of worlds
        ``ix`` (all: None) and fill their rows of `station_obs`."""
        ch, n, out = self.ch, self.n, []
        if not (ch.comm_dim or ch.packets or self.station):
            return out
        sel = slice(None) if ix is None else ix
        if not (ch.comm_dim or ch.packets):  # the station's clock alone
            st = (steps[sel] * self.dt).astype(np.float32)[:, None]
            if ix is None:
                self.station_obs = st
            else:
                self.station_obs[ix] = st
            return out
        alive = self._alive(live[sel])
        st = None
        at = self.sp.station_layout.slices if self.station else {}
        if self.station:
            st = np.zeros((B, self.sp.station_layout.size), dtype=np.float32)
            st[:, at["elapsed"]] = (steps[sel] * self.dt)[:, None]
        if ch.comm_dim:
            worlds = np.arange(self.B) if ix is None else np.asarray(ix)
            if ix is None:
                self.channel.deliver_comm(steps, alive)
            slots = self.channel.comm_slots(steps, slice(None), worlds)
            out.append(slots[:, :n].reshape(B, n, -1))
            if st is not None:
                st[:, at["comm"]] = slots[:, n].reshape(B, -1)
        if ch.packets:
            worlds = range(self.B) if ix is None else np.asarray(ix).tolist()
            pk = np.stack(
                [
                    self.channel.packet_slots(b, int(steps[b]), alive[i])
                    for i, b in enumerate(worlds)
                ]
            )
            out.append(pk[:, :n, : ch.slots].reshape(B, n, -1))
            if st is not None:
                st[:, at["packets"]] = pk[:, n, : ch.station_slots].reshape(B, -1)
        if st is not None:
            np.minimum(st, self.sp.station_high, out=st)
            np.maximum(st, self.sp.station_low, out=st)
            if ix is None:
                self.station_obs = st
            else:
                self.station_obs[ix] = st
        return out
