"""`Radio`: one party's end of the env's channel, for the GMP and the AMPs.

The GMP (at the ground station ``gcs``) and each AMP (on its drone) talk only through the env:
`Radio.send` encodes a message (`swarmzoo.planners.codec`) into packets that wait in the party's
outbox; `Radio.outbox` hands at most ``brief.comms.slots`` of them per step (the station:
``station_slots``) to the party's action
(the bandwidth: the rest wait, in order); `Radio.ingest` reads the ``packets`` field of the
party's observation and `Radio.receive` returns the messages rebuilt from it. Latency, loss,
jitter and range are the env's: nothing here delays or drops anything.
"""

from __future__ import annotations

from collections import Counter, deque

import numpy as np
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.channel import STATION, decode_packet_slots, encode_packet_slots
from swarmzoo.planners import codec
from swarmzoo.planners.messages import Message


class Radio:
    """Party ``name``'s messages over the env's packets (see the module docstring)."""

    def __init__(self, name: str, brief: MissionBrief) -> None:
        ch = brief.comms
        if not ch.packets:
            raise ValueError(
                f"{name}: the GMP/AMP planners talk in byte packets; make the env with "
                "packets=True (the registry's teams ask for it through their env options)"
            )
        if not ch.station:
            raise ValueError(
                f"{name}: the GMP runs at the ground station; make the env with station='party'"
            )
        self.name = name
        self.parties = [*brief.agents, STATION]
        self.index = {p: i for i, p in enumerate(self.parties)}
        self.slots = ch.station_slots if name == STATION else ch.slots
        self.packet_bytes = ch.packet_bytes
        self._queue: deque[tuple[int, bytes]] = deque()
        self._inbox: list[Message] = []
        self._assembler = codec.Reassembler()
        self._next_id = 0
        self.sent = Counter()  # messages sent, by kind name
        self.received = Counter()

    def send(self, msg: Message, now: float) -> bool:
        """Queue ``msg`` for the next steps' outboxes (always True: the loss is the env's)."""
        if msg.dst not in self.index:
            raise ValueError(f"{self.name}: message to unknown party {msg.dst!r}")
        dst = self.index[msg.dst]
        for pk in codec.fragments(msg, self._next_id, self.packet_bytes):
            self._queue.append((dst, pk))
        self._next_id += 1
        self.sent[type(msg).__name__] += 1
        return True

    def ingest(self, packets_field: np.ndarray) -> None:
        """Read the ``packets`` field of this party's observation."""
        for sender, _age, payload in decode_packet_slots(packets_field, self.packet_bytes):
            src = self.parties[sender] if 0 <= sender < len(self.parties) else str(sender)
            whole = self._assembler.add(sender, payload)
            if whole is not None:
                msg = codec.decode(whole, src, self.name)
                self._inbox.append(msg)
                self.received[type(msg).__name__] += 1

    def receive(self, dest: str, now: float) -> list[Message]:
        """The messages rebuilt since the last call (``dest`` must be this party)."""
        if dest != self.name:
            raise ValueError(f"{self.name}: cannot receive {dest!r}'s messages")
        out, self._inbox = self._inbox, []
        return out

    def outbox(self) -> np.ndarray:
        """The ``packets`` field of this step's action: the oldest queued packets."""
        k = min(self.slots, len(self._queue))
        return encode_packet_slots(
            [self._queue.popleft() for _ in range(k)], self.slots, self.packet_bytes
        )

    def pending(self) -> int:
        return len(self._queue)


class Loopback:
    """Lossless delivery after ``latency_s`` between planners in one process, without an env.

    For exercising a GMP and its AMPs directly (unit tests, notebooks). Teams never use it:
    their parties talk through the env (`Radio`), which applies the scenario's link.
    """

    def __init__(self, latency_s: float = 0.0) -> None:
        self.latency_s = float(latency_s)
        self._queues: dict[str, list[tuple[float, Message]]] = {}
        self.log: list[Message] = []

    def send(self, msg: Message, now: float) -> bool:
        self._queues.setdefault(msg.dst, []).append((now + self.latency_s, msg))
        self.log.append(msg)
        return True

    def pending(self, dest: str | None = None) -> int:
        """Messages not yet received (for ``dest``, or all)."""
        if dest is not None:
            return len(self._queues.get(dest, []))
        return sum(len(q) for q in self._queues.values())

    def receive(self, dest: str, now: float) -> list[Message]:
        q = self._queues.get(dest, [])
        due = [m for at, m in q if at <= now + 1e-9]
        self._queues[dest] = [(at, m) for at, m in q if at > now + 1e-9]
        return due
