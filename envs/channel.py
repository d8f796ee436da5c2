"""The env's radio channel: every message between parties, with latency, loss, range, bandwidth.

Parties are the drones ``uav_0 ... uav_{n-1}`` (party indices ``0 ... n-1``) and, unless the
scenario hides it (``station="none"``), the ground station ``gcs`` (party index ``n``). A party
sends in its action and receives in its observation; nothing else links them. Two payloads
share the one channel model:

* **comm vectors** (``comm_dim = K > 0``): every live drone broadcasts its ``K`` floats each step
  to every teammate in range and to the station; the station broadcasts its ``K`` floats to
  every drone. A receiver keeps one slot per other party holding the newest vector delivered
  from it (the mailbox of VMAS/MPE's communication state, behind a real link);
* **packets** (``packets=True``): up to ``comms_slots`` byte packets per drone per step (the
  station: ``comms_station_slots``, by default one per drone: a ground computer on a wired
  access point), each at most ``comms_packet_bytes`` bytes, addressed to one party or
  broadcast. A receiver's observation shows as many delivered packets per step, oldest first;
  the rest wait in its queue (at most ``comms_queue_len`` packets: one arriving at a full queue
  is lost, and counted, as a radio's buffer overflows) for the next steps (bandwidth). ``swarmzoo.planners.codec`` is the scripted
  planners' codec; the first byte of a packet is its kind, which `ChannelStats` counts.

The link (scenario keys): a message sent with the action of the step at time ``t`` reaches the
observation at the first step time ``>= t + comms_latency_s + U * comms_jitter_s`` (``U``
uniform in [0, 1), never before the next observation), is dropped with probability
``comms_loss_prob`` (each receiver independently), and drone <-> drone links reach
``comms_range_m`` (measured between the drones when sent; None = unlimited). The station reaches
the whole zone, as the paper's Wi-Fi does. Each (sender, receiver) link is FIFO: jitter never
reorders it. A message to a party that is out (crashed or failed) when it would arrive is lost.

All draws come from the world's channel generator, spawned from the episode seed at reset: comm
vectors draw a fixed ``(P, P)`` table per step for loss and one for jitter (only when those are
non-zero), so what the parties send never shifts the stream; packets draw one loss and one jitter
number per (packet, receiver). No value a policy holds changes what the channel does.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

#: Name of the ground-station party.
STATION = "gcs"
#: Per comm slot after the payload: sender (party index), age (s), valid (0/1).
COMM_SLOT_EXTRA = 3
#: Per packet slot of an observation before the bytes: valid, sender, age (s), length.
PACKET_IN_HEADER = 4
#: Per packet slot of an action before the bytes: destination (party index, P = broadcast),
#: length (0 = no packet).
PACKET_OUT_HEADER = 2


@dataclass(frozen=True)
class ChannelModel:
    """The link and its payloads (from the scenario; see the module docstring).

    Also in the brief (``brief.comms``), so planners can adapt to it; what a policy does with
    its copy changes nothing the env does.
    """

    latency_s: float = 0.0
    loss_prob: float = 0.0
    jitter_s: float = 0.0
    range_m: float | None = None
    slots: int = 4
    station_slots: int = 4
    queue_len: int = 256
    packet_bytes: int = 256
    comm_dim: int = 0
    packets: bool = False
    station: bool = True

    def slots_of(self, party: int, n_agents: int) -> int:
        """Packets party ``party`` may send and read per step (the station: ``station_slots``)."""
        return self.station_slots if party == n_agents and self.station else self.slots

    def delay_steps(self, dt: float, extra_s: float = 0.0) -> int:
        """Steps from sending to delivery for a delay of ``latency_s + extra_s``."""
        return max(1, math.ceil((self.latency_s + extra_s) / dt - 1e-9))


@dataclass
class ChannelStats:
    """What one world's channel carried this episode (packets by kind: their first byte)."""

    comm_sent: int = 0
    comm_delivered: int = 0
    comm_lost: int = 0
    comm_out_of_range: int = 0
    packets_sent: int = 0
    packets_delivered: int = 0
    packets_lost: int = 0
    packets_out_of_range: int = 0
    packets_undeliverable: int = 0
    packets_overflow: int = 0
    sent_by_kind: dict[int, int] = field(default_factory=dict)


def n_parties(n_agents: int, model: ChannelModel) -> int:
    return n_agents + (1 if model.station else 0)


def comm_obs_size(model: ChannelModel, n_slots: int) -> int:
    return n_slots * (model.comm_dim + COMM_SLOT_EXTRA) if model.comm_dim else 0


def packet_out_size(model: ChannelModel, station: bool = False) -> int:
    """Size of the ``packets`` field of a drone's (or the station's) action."""
    if not model.packets:
        return 0
    k = model.station_slots if station else model.slots
    return k * (PACKET_OUT_HEADER + model.packet_bytes)


class _PacketWorld:
    """One world's packets in flight and waiting in receivers' queues."""

    def __init__(self, P: int) -> None:
        self.heap: list[tuple[int, int, int, int, bytes, int]] = []
        self.queues: list[deque] = [deque() for _ in range(P)]
        self.last: dict[tuple[int, int], int] = {}
        self.seq = 0


class BatchChannel:
    """The channel of ``B`` worlds of ``n`` drones (party ``n`` is the station, if any)."""

    def __init__(self, model: ChannelModel, B: int, n: int, dt: float, horizon_s: float) -> None:
        self.model, self.B, self.n, self.dt = model, B, n, dt
        self.P = P = n_parties(n, model)
        self.horizon_s = horizon_s
        self.rngs: list[np.random.Generator | None] = [None] * B
        self._stats = [ChannelStats() for _ in range(B)]
        # Comm-vector counters per world (sent, delivered, lost, out of range), as one array
        # (``stats`` copies them into the `ChannelStats`).
        self._comm_counts = np.zeros((B, 4), dtype=np.int64)
        K = model.comm_dim
        self._dmax = model.delay_steps(dt, model.jitter_s)
        L = self._dmax + 1
        self._w = np.arange(B)
        if K:
            self.ring = np.zeros((B, L, P, P, K), dtype=np.float32)
            self.ring_sent = np.zeros((B, L, P, P))
            self.ring_valid = np.zeros((B, L, P, P), dtype=bool)
            self.last_link = np.full((B, P, P), -1, dtype=np.int64)
            # The mailboxes, [b, receiver, slot] (slot j of receiver r: sender others[r, j]), in
            # the layout of the observation's comm slots: payload, sender, age (filled when
            # read), valid; all zero until a first vector arrives. Sent step apart.
            self.box = np.zeros((B, P, P - 1, K + COMM_SLOT_EXTRA), dtype=np.float32)
            self.box_sent = np.zeros((B, P, P - 1))
            self.box_valid = np.zeros((B, P, P - 1), dtype=bool)
            # Who may hear whom: nobody hears itself; drones hear drones (range permitting) and
            # the station; the station hears every drone.
            self._links = ~np.eye(P, dtype=bool)
            # Slot order of receiver r: the other parties in index order.
            self._others = np.array([[s for s in range(P) if s != r] for r in range(P)])
            # The same (receiver, sender) pairs as flat indices into a (P * P) axis.
            self._off_flat = (np.arange(P)[:, None] * P + self._others).reshape(-1)
        self._pk = [_PacketWorld(P) for _ in range(B)]

    # ---- episodes ---------------------------------------------------------------------------

    @property
    def stats(self) -> list[ChannelStats]:
        """What each world's channel carried this episode (one `ChannelStats` per world)."""
        if self.model.comm_dim:
            for st, row in zip(self._stats, self._comm_counts.tolist()):
                st.comm_sent, st.comm_delivered, st.comm_lost, st.comm_out_of_range = row
        return self._stats

    def reset_world(self, b: int, rng: np.random.Generator) -> None:
        self.rngs[b] = rng
        self._stats[b] = ChannelStats()
        self._comm_counts[b] = 0
        if self.model.comm_dim:
            self.ring[b] = 0.0
            self.ring_valid[b] = False
            self.last_link[b] = -1
            self.box[b] = 0.0
            self.box_valid[b] = False
            self.box_sent[b] = 0.0
        self._pk[b] = _PacketWorld(self.P)

    # ---- comm vectors -----------------------------------------------------------------------

    def send_comm(
        self, step: int | np.ndarray, comm: np.ndarray, sending: np.ndarray, pos: np.ndarray
    ) -> None:
        """Broadcast ``comm`` ``(B, P, K)`` from the parties ``sending`` ``(B, P)`` at ``step``
        (each world's step index, ``(B,)``); ``pos`` ``(B, n, 3)`` are the drones when sent."""
        m, B, P, n = self.model, self.B, self.P, self.n
        steps = np.broadcast_to(np.asarray(step, dtype=np.int64), (B,))
        link = sending[:, None, :] & self._links[None]  # [b, receiver, sender]
        if m.range_m is not None and n > 1:
            d = pos[:, :, None, :] - pos[:, None, :, :]
            far = np.einsum("bijk,bijk->bij", d, d) > m.range_m**2
            link[:, :n, :n] &= ~far
            out_of_range = sending[:, None, :] & self._links[None] & ~link
        else:
            out_of_range = None
        lost = None
        delay: np.ndarray | int = m.delay_steps(self.dt)
        if m.loss_prob or m.jitter_s:
            u_loss = np.empty((B, P, P))
            u_jit = np.empty((B, P, P))
            for b in range(B):
                rng = self.rngs[b]
                if m.loss_prob:
                    u_loss[b] = rng.random((P, P))
                if m.jitter_s:
                    u_jit[b] = rng.random((P, P))
            if m.loss_prob:
                lost = link & (u_loss < m.loss_prob)
            if m.jitter_s:
                lat = m.latency_s + m.jitter_s * u_jit
                delay = np.maximum(1, np.ceil(lat / self.dt - 1e-9)).astype(np.int64)
        ok = link if lost is None else link & ~lost
        L = self.ring.shape[1]
        if isinstance(delay, int):
            # One delay for every link (no jitter): each world's messages of this step all
            # land in one ring slot, free since its last delivery, and FIFO holds by itself.
            k = (steps + delay) % L
            w = self._w
            self.ring[w, k] = comm[:, None]
            self.ring_sent[w, k] = steps[:, None, None]
            self.ring_valid[w, k] = ok
        else:
            arrive = steps[:, None, None] + delay
            arrive = np.maximum(arrive, self.last_link)  # FIFO per link
            self.last_link = np.where(ok, arrive, self.last_link)
            slot = arrive % L
            bb, rr, ss = np.nonzero(ok)
            if bb.size:
                k = slot[bb, rr, ss]
                self.ring[bb, k, rr, ss] = comm[bb, ss]
                self.ring_sent[bb, k, rr, ss] = steps[bb]
                self.ring_valid[bb, k, rr, ss] = True
        counts = self._comm_counts
        if out_of_range is None:
            counts[:, 0] += np.count_nonzero(link, axis=(1, 2))
        else:
            counts[:, 0] += np.count_nonzero(link | out_of_range, axis=(1, 2))
            counts[:, 3] += np.count_nonzero(out_of_range, axis=(1, 2))
        if lost is not None:
            counts[:, 2] += np.count_nonzero(lost, axis=(1, 2))

    def deliver_comm(self, step: np.ndarray, alive: np.ndarray) -> None:
        """Move the comm vectors due at ``step`` ``(B,)`` into the receivers' mailboxes;
        ``alive`` ``(B, P)``: receivers that are still in the episode."""
        B, P, K = self.B, self.P, self.model.comm_dim
        k = step % self.ring.shape[1]
        w, flat = self._w, self._off_flat
        due = self.ring_valid[w, k]  # (B, P, P); nobody sends to itself
        due &= alive[:, :, None]
        self._comm_counts[:, 1] += np.count_nonzero(due, axis=(1, 2))
        self.ring_valid[w, k] = False
        due = np.take(due.reshape(B, P * P), flat, axis=1).reshape(B, P, P - 1)
        pay = np.take(self.ring[w, k].reshape(B, P * P, K), flat, axis=1)
        box = self.box
        np.copyto(box[..., :K], pay.reshape(B, P, P - 1, K), where=due[..., None])
        sent = np.take(self.ring_sent[w, k].reshape(B, P * P), flat, axis=1)
        np.copyto(self.box_sent, sent.reshape(B, P, P - 1), where=due)
        np.copyto(box[..., K], self._others, where=due)
        np.copyto(box[..., K + 2], 1.0, where=due)
        self.box_valid |= due

    def comm_slots(self, step: np.ndarray, receivers: np.ndarray | slice, ix=None) -> np.ndarray:
        """``(b, len(receivers), P - 1, K + 3)`` mailbox rows of worlds ``ix`` (all: None):
        payload, sender index, age (s), valid; the slots of receiver ``r`` are the other parties
        in index order."""
        if ix is not None:
            ix = np.asarray(ix)
            if ix.dtype.kind in "iu" and ix.shape == (self.B,) and np.array_equal(ix, self._w):
                ix = None  # every world, in order
        sel = slice(None) if ix is None else ix
        now = np.asarray(step, dtype=np.float64)[sel]
        out, sent, valid = self.box[sel], self.box_sent[sel], self.box_valid[sel]
        if not (isinstance(receivers, slice) and receivers == slice(None)):
            rec = np.arange(self.P)[receivers]
            out, sent, valid = out[:, rec], sent[:, rec], valid[:, rec]  # copies
        elif ix is None:
            out = out.copy()  # a view of the mailboxes until here
        age = now[:, None, None] - sent
        out[..., -2] = np.where(valid, age * self.dt, 0.0)
        return out

    # ---- packets ----------------------------------------------------------------------------

    def send_packets(
        self, b: int, step: int, src: int, packets: list[tuple[int, bytes]], pos: np.ndarray
    ) -> None:
        """Send ``packets`` ``[(dst, payload)]`` (``dst`` = ``P``: broadcast) from party ``src``
        of world ``b`` at ``step``; ``pos`` ``(n, 3)`` are the drones when sent."""
        m, P, n, pw, st = self.model, self.P, self.n, self._pk[b], self._stats[b]
        rng = self.rngs[b]
        for dst, payload in packets:
            receivers = [r for r in range(P) if r != src] if dst == P else [dst]
            if payload:
                st.sent_by_kind[payload[0]] = st.sent_by_kind.get(payload[0], 0) + 1
            for r in receivers:
                st.packets_sent += 1
                u_loss, u_jit = rng.random(2)
                if (
                    m.range_m is not None
                    and src < n
                    and r < n
                    and src != r
                    and float(np.sum((pos[src] - pos[r]) ** 2)) > m.range_m**2
                ):
                    st.packets_out_of_range += 1
                    continue
                if u_loss < m.loss_prob:
                    st.packets_lost += 1
                    continue
                at = step + m.delay_steps(self.dt, m.jitter_s * u_jit)
                at = max(at, pw.last.get((src, r), -1))
                pw.last[(src, r)] = at
                pw.seq += 1
                heapq.heappush(pw.heap, (at, pw.seq, r, src, payload, step))

    def packet_slots(self, b: int, step: int, alive: np.ndarray) -> np.ndarray:
        """``(P, slots, 4 + packet_bytes)`` packets world ``b``'s parties read at ``step``
        (``alive`` ``(P,)``): the due ones join each receiver's queue, then each reads up to
        ``slots`` of its queue, oldest first."""
        m, pw, st = self.model, self._pk[b], self._stats[b]
        while pw.heap and pw.heap[0][0] <= step:
            _, _, r, src, payload, sent = heapq.heappop(pw.heap)
            if not alive[r]:
                st.packets_undeliverable += 1
            elif len(pw.queues[r]) >= m.queue_len:
                st.packets_overflow += 1
            else:
                pw.queues[r].append((src, payload, sent))
        k_max = max(m.slots, m.station_slots if m.station else 0)
        out = np.zeros((self.P, k_max, PACKET_IN_HEADER + m.packet_bytes), dtype=np.float32)
        for r, q in enumerate(pw.queues):
            if not alive[r]:
                st.packets_undeliverable += len(q)
                q.clear()
                continue
            for j in range(min(m.slots_of(r, self.n), len(q))):
                src, payload, sent = q.popleft()
                row = out[r, j]
                row[0], row[1] = 1.0, src
                row[2] = min((step - sent) * self.dt, self.horizon_s)
                row[3] = len(payload)
                row[4 : 4 + len(payload)] = np.frombuffer(payload, dtype=np.uint8)
                st.packets_delivered += 1
        return out


def decode_packet_slots(row: np.ndarray, packet_bytes: int) -> list[tuple[int, float, bytes]]:
    """The ``[(sender, age_s, payload)]`` of one party's packet inbox (``(slots * (4 + bytes),)``
    or ``(slots, 4 + bytes)``), in delivery order."""
    rows = np.asarray(row).reshape(-1, PACKET_IN_HEADER + packet_bytes)
    out = []
    for r in rows:
        if r[0] < 0.5:
            break
        k = int(r[3])
        out.append((int(r[1]), float(r[2]), r[4 : 4 + k].astype(np.uint8).tobytes()))
    return out


def encode_packet_slots(
    packets: list[tuple[int, bytes]], slots: int, packet_bytes: int
) -> np.ndarray:
    """The ``(slots * (2 + bytes),)`` float32 outbox part of an action for ``packets``
    ``[(dst, payload)]`` (at most ``slots``, each at most ``packet_bytes`` bytes)."""
    if len(packets) > slots:
        raise ValueError(f"outbox: {len(packets)} packets, at most {slots} per step")
    out = np.zeros((slots, PACKET_OUT_HEADER + packet_bytes), dtype=np.float32)
    for j, (dst, payload) in enumerate(packets):
        if len(payload) > packet_bytes:
            raise ValueError(f"outbox: packet of {len(payload)} bytes, at most {packet_bytes}")
        out[j, 0], out[j, 1] = dst, len(payload)
        out[j, 2 : 2 + len(payload)] = np.frombuffer(payload, dtype=np.uint8)
    return out.reshape(-1)
