"""The GMP <-> AMP network: a seeded, lossy, delayed, FIFO-per-link message channel.

The paper's GMP and AMPs communicate asynchronously (ROS topics over Wi-Fi). `Channel` models
that: each message sent at time ``t`` is dropped with probability ``loss_prob`` (independently)
or delivered at ``t + latency_s`` (plus optional uniform jitter, never reordering a link: a
message is never delivered before an earlier one on the same (src, dst) link). Receivers poll
with `Channel.receive`, so nobody blocks on a message that may never come.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np
from swarmzoo.planners.messages import Message


@dataclass
class ChannelStats:
    sent: int = 0
    dropped: int = 0
    delivered: int = 0


@dataclass(order=True)
class _Pending:
    deliver_at: float
    seq: int
    msg: Message = field(compare=False)


class Channel:
    """A message channel with latency and independent loss.

    Args:
        latency_s: one-way delay (s), >= 0.
        loss_prob: probability in [0, 1) that a message is dropped.
        rng: the channel's own generator (loss and jitter draws).
        jitter_s: extra uniform delay in [0, jitter_s] (FIFO per link is kept).
    """

    def __init__(
        self,
        latency_s: float = 0.0,
        loss_prob: float = 0.0,
        rng: np.random.Generator | None = None,
        jitter_s: float = 0.0,
    ) -> None:
        if not (math.isfinite(latency_s) and latency_s >= 0):
            raise ValueError(f"Channel.latency_s must be finite and >= 0, got {latency_s}")
        if not (0.0 <= loss_prob < 1.0):
            raise ValueError(f"Channel.loss_prob must be in [0, 1), got {loss_prob}")
        if not (math.isfinite(jitter_s) and jitter_s >= 0):
            raise ValueError(f"Channel.jitter_s must be finite and >= 0, got {jitter_s}")
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise TypeError(f"Channel.rng must be a numpy Generator, got {type(rng).__name__}")
        self.latency_s = float(latency_s)
        self.loss_prob = float(loss_prob)
        self.jitter_s = float(jitter_s)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._queues: dict[str, list[_Pending]] = {}
        self._last_on_link: dict[tuple[str, str], float] = {}
        self._seq = 0
        self.stats = ChannelStats()

    def send(self, msg: Message, now: float) -> bool:
        """Queue ``msg`` sent at ``now``. Returns False when the network dropped it."""
        if not isinstance(msg, Message):
            raise TypeError(f"Channel.send: expected a Message, got {type(msg).__name__}")
        self.stats.sent += 1
        # Always draw both numbers so the random stream does not depend on the outcome.
        u_loss, u_jit = self._rng.random(2)
        if u_loss < self.loss_prob:
            self.stats.dropped += 1
            return False
        link = (msg.src, msg.dst)
        at = now + self.latency_s + self.jitter_s * u_jit
        at = max(at, self._last_on_link.get(link, -math.inf))  # FIFO per link
        self._last_on_link[link] = at
        self._seq += 1
        heapq.heappush(self._queues.setdefault(msg.dst, []), _Pending(at, self._seq, msg))
        return True

    def receive(self, dest: str, now: float) -> list[Message]:
        """All messages for ``dest`` due by ``now``, oldest delivery first."""
        queue = self._queues.get(dest)
        out: list[Message] = []
        # A tiny tolerance so a message due "exactly now" in float arithmetic is delivered.
        while queue and queue[0].deliver_at <= now + 1e-9:
            out.append(heapq.heappop(queue).msg)
        self.stats.delivered += len(out)
        return out

    def pending(self, dest: str | None = None) -> int:
        """Messages in flight (for ``dest``, or all)."""
        if dest is not None:
            return len(self._queues.get(dest, []))
        return sum(len(q) for q in self._queues.values())
