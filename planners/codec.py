"""The byte codec of the GMP <-> AMP messages, and their fragmentation into the env's packets.

Every message of `swarmzoo.planners.messages` travels through the env's channel as one or more
byte packets of at most ``brief.comms.packet_bytes`` bytes (`swarmzoo.envs.channel`). A message
encodes as ``kind (u8) | time_s (f64) | fields``, little-endian; sender and receiver are not in
the bytes (the channel knows who sent a packet and to whom). Positions and durations travel as
float32, ids as int32, lists with a u16 count, names as a u8 length and UTF-8 bytes.

Fragments: ``kind (u8) | message id (u16) | index (u8) | count (u8) | chunk``; the receiver
rebuilds a message once every fragment of it arrived (the protocol re-sends what matters, so a
lost fragment costs the message, as a lost packet would). The kind byte leads every fragment, so
the env's channel statistics count packets per message kind (`KIND_CODES`).

A packet that does not decode (an unknown kind, a short or inconsistent body) raises
`CodecError` naming the sender and what was wrong.
"""

from __future__ import annotations

import math
import struct
from typing import Any

from swarmzoo.planners import messages as m
from swarmzoo.planners import tasks as t

#: Message kind -> first byte of each of its packets.
KIND_CODES: dict[type, int] = {
    m.MissionAssigned: 1,
    m.ObjectFound: 2,
    m.MissionRequest: 3,
    m.TaskCompleted: 4,
    m.Heartbeat: 5,
    m.AgentAvailable: 6,
    m.MissionAck: 7,
    m.AgentLost: 8,
}
KIND_NAMES: dict[int, str] = {v: k.__name__ for k, v in KIND_CODES.items()}
_KINDS = {v: k for k, v in KIND_CODES.items()}
_TASK_CODES = {cls: i + 1 for i, cls in enumerate(t.TASK_TYPES)}
_TASKS = {v: k for k, v in _TASK_CODES.items()}
FRAGMENT_HEADER = struct.Struct("<BHBB")


class CodecError(ValueError):
    """A packet or message that does not decode."""


class _Writer:
    def __init__(self) -> None:
        self.parts: list[bytes] = []

    def put(self, fmt: str, *v: Any) -> None:
        self.parts.append(struct.pack("<" + fmt, *v))

    def floats(self, v: tuple[float, ...]) -> None:
        self.put(f"{len(v)}f", *v)

    def ints(self, v: tuple[int, ...]) -> None:
        self.put("H", len(v))
        self.put(f"{len(v)}i", *v)

    def text(self, s: str) -> None:
        b = s.encode("utf-8")[:255]
        self.put("B", len(b))
        self.parts.append(b)


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data, self.at = data, 0

    def get(self, fmt: str) -> tuple:
        s = struct.Struct("<" + fmt)
        if self.at + s.size > len(self.data):
            raise CodecError(f"message body too short: needs {self.at + s.size} bytes")
        v = s.unpack_from(self.data, self.at)
        self.at += s.size
        return v

    def one(self, fmt: str) -> Any:
        return self.get(fmt)[0]

    def floats(self, k: int) -> tuple[float, ...]:
        return tuple(float(x) for x in self.get(f"{k}f"))

    def ints(self) -> tuple[int, ...]:
        k = self.one("H")
        return tuple(int(x) for x in self.get(f"{k}i"))

    def text(self) -> str:
        k = self.one("B")
        if self.at + k > len(self.data):
            raise CodecError("message body too short for a name")
        s = self.data[self.at : self.at + k].decode("utf-8", errors="replace")
        self.at += k
        return s


def _put_task(w: _Writer, task: Any) -> None:
    w.put("B", _TASK_CODES[type(task)])
    if isinstance(task, t.Takeoff):
        w.put("f", task.altitude_m)
    elif isinstance(task, t.Hover):
        w.put("f", task.duration_s)
    elif isinstance(task, t.MoveToPoint):
        w.floats(task.point)
        w.put("i", task.point_id)
    elif isinstance(task, t.TurnInYaw):
        start = task.start_yaw_rad
        w.put("fHfBf", task.angle_rad, task.steps, task.dwell_s, start is not None, start or 0.0)
    elif isinstance(task, t.Show):
        w.put("fH", task.height_m, task.bobs)
    elif isinstance(task, t.Inspect):
        w.floats(task.target)
        w.put("f", task.duration_s)
    elif isinstance(task, t.ReturnHome):
        w.floats(task.home)
        w.put("f", task.altitude_m)


def _get_task(r: _Reader) -> Any:
    code = r.one("B")
    cls = _TASKS.get(code)
    if cls is None:
        raise CodecError(f"unknown task code {code}")
    if cls is t.Takeoff:
        return t.Takeoff(r.one("f"))
    if cls is t.Hover:
        return t.Hover(r.one("f"))
    if cls is t.MoveToPoint:
        return t.MoveToPoint(r.floats(3), r.one("i"))
    if cls is t.TurnInYaw:
        angle, steps, dwell, has, start = r.get("fHfBf")
        return t.TurnInYaw(angle, steps, dwell, start if has else None)
    if cls is t.Land:
        return t.Land()
    if cls is t.Show:
        h, bobs = r.get("fH")
        return t.Show(h, bobs)
    if cls is t.Inspect:
        return t.Inspect(r.floats(3), r.one("f"))
    return t.ReturnHome(r.floats(2), r.one("f"))


def encode(msg: m.Message) -> bytes:
    """The bytes of ``msg`` (without sender and receiver)."""
    w = _Writer()
    w.put("Bd", KIND_CODES[type(msg)], msg.time_s)
    if isinstance(msg, m.MissionAssigned):
        mi = msg.mission
        w.put("iBH", mi.mission_id, "target_detected" in mi.monitor_events, len(mi.tasks))
        for task in mi.tasks:
            _put_task(w, task)
    elif isinstance(msg, m.ObjectFound):
        w.floats(msg.position)
        w.put("i", msg.mission_id)
    elif isinstance(msg, m.MissionRequest):
        w.put("i", msg.mission_id)
        w.text(msg.reason)
    elif isinstance(msg, m.TaskCompleted):
        w.put("iiiB", msg.mission_id, msg.task_index, msg.point_id, msg.failed)
        w.ints(msg.given_up)
    elif isinstance(msg, m.Heartbeat):
        w.floats(msg.position)
        w.put("iiB", msg.mission_id, msg.tasks_done, msg.finished)
        w.ints(msg.given_up)
    elif isinstance(msg, m.AgentAvailable):
        w.floats(msg.position)
    elif isinstance(msg, m.MissionAck):
        w.put("i", msg.mission_id)
    elif isinstance(msg, m.AgentLost):
        w.text(msg.agent)
    return b"".join(w.parts)


def decode(data: bytes, src: str, dst: str) -> m.Message:
    """The message ``src`` sent to ``dst`` as ``data``; `CodecError` names what is wrong."""
    try:
        return _decode(data, src, dst)
    except CodecError as exc:
        raise CodecError(f"packet from {src!r}: {exc}") from None
    except (struct.error, ValueError, TypeError) as exc:
        raise CodecError(f"packet from {src!r}: malformed message ({exc})") from None


def _decode(data: bytes, src: str, dst: str) -> m.Message:
    r = _Reader(data)
    code, time_s = r.get("Bd")
    cls = _KINDS.get(code)
    if cls is None:
        raise CodecError(f"unknown message kind {code}")
    if not math.isfinite(time_s):
        raise CodecError("non-finite send time")
    head = (src, dst, float(time_s))
    if cls is m.MissionAssigned:
        mid, monitor, k = r.get("iBH")
        tasks = tuple(_get_task(r) for _ in range(k))
        events = frozenset({"target_detected"} if monitor else ())
        out: m.Message = m.MissionAssigned(*head, t.Mission(mid, tasks, events))
    elif cls is m.ObjectFound:
        out = m.ObjectFound(*head, r.floats(3), r.one("i"))
    elif cls is m.MissionRequest:
        mid = r.one("i")
        out = m.MissionRequest(*head, mid, r.text())
    elif cls is m.TaskCompleted:
        mid, ti, pid, failed = r.get("iiiB")
        out = m.TaskCompleted(*head, mid, ti, pid, bool(failed), r.ints())
    elif cls is m.Heartbeat:
        pos = r.floats(3)
        mid, done, fin = r.get("iiB")
        out = m.Heartbeat(*head, pos, mid, done, bool(fin), r.ints())
    elif cls is m.AgentAvailable:
        out = m.AgentAvailable(*head, r.floats(3))
    elif cls is m.MissionAck:
        out = m.MissionAck(*head, r.one("i"))
    else:
        out = m.AgentLost(*head, r.text())
    if r.at != len(data):
        raise CodecError(f"{len(data) - r.at} trailing bytes after a {cls.__name__}")
    return out


def fragments(msg: m.Message, msg_id: int, packet_bytes: int) -> list[bytes]:
    """``msg`` as packets of at most ``packet_bytes`` bytes (see the module docstring)."""
    body = encode(msg)
    chunk = packet_bytes - FRAGMENT_HEADER.size
    count = max(1, math.ceil(len(body) / chunk))
    if count > 255:
        raise CodecError(
            f"{type(msg).__name__} of {len(body)} bytes needs {count} packets of "
            f"{packet_bytes} bytes; at most 255"
        )
    kind = body[0]
    return [
        FRAGMENT_HEADER.pack(kind, msg_id & 0xFFFF, i, count) + body[i * chunk : (i + 1) * chunk]
        for i in range(count)
    ]


class Reassembler:
    """Rebuilds messages from fragments, per sender (partial messages older than ``keep`` ids
    of the same sender are dropped: they lost a fragment)."""

    def __init__(self, keep: int = 64) -> None:
        self.keep = keep
        self._parts: dict[tuple[int, int], dict[int, bytes]] = {}
        self._count: dict[tuple[int, int], int] = {}
        self._order: list[tuple[int, int]] = []

    def add(self, sender: int, packet: bytes) -> bytes | None:
        """The whole message once ``packet`` completes it, else None."""
        if len(packet) < FRAGMENT_HEADER.size:
            raise CodecError(f"packet of {len(packet)} bytes is shorter than a fragment header")
        _kind, mid, i, count = FRAGMENT_HEADER.unpack_from(packet)
        if count == 0 or i >= count:
            raise CodecError(f"fragment {i} of {count} is inconsistent")
        chunk = packet[FRAGMENT_HEADER.size :]
        if count == 1:
            return chunk
        key = (sender, mid)
        if key not in self._parts:
            self._parts[key], self._count[key] = {}, count
            self._order.append(key)
            if len(self._order) > self.keep:
                old = self._order.pop(0)
                self._parts.pop(old, None)
                self._count.pop(old, None)
        self._parts[key][i] = chunk
        if len(self._parts[key]) < self._count[key]:
            return None
        parts = self._parts.pop(key)
        self._count.pop(key)
        self._order.remove(key)
        return b"".join(parts[j] for j in range(count))
