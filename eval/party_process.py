"""Each party's policy in its own OS process, apart from the judge.

The judge (the evaluation runner's process) holds the env, its core, the seeds and the metrics.
`ProcessTeamRun` plays a team with the interface of `swarmzoo.baselines.team_run.TeamRun`, but
every party's policy (the station and each drone) lives in a worker process forked from a clean
server process (`multiprocessing`'s ``forkserver``: an interpreter started fresh, which has
imported the policy code and nothing of the judge). A worker receives, by value over a pipe, only
what the env delivers to its party: the brief at reset, then its observation and infos each step,
and it answers with its action. It cannot reach the env by ``gc`` or frame inspection: the env is
in another address space.

A worker is confined before it builds its policies (`confine`):

* its address space is limited to ``memory_bytes`` (``RLIMIT_AS``; default 4 GiB, a torch
  actor needs under 1) and it writes no core file;
* its environment holds only the locale, the path and one-thread settings;
* the judge, the server and every worker are non-dumpable (``PR_SET_DUMPABLE``), which closes
  their ``/proc/<pid>/mem``, ``environ`` and ``fd`` to processes without ``CAP_SYS_PTRACE``, and
  a worker started as root drops every capability: no party reads the judge's memory, the
  server's or another party's. The server is started with the scrubbed environment too.

What it does not guarantee: a worker runs as the judge's user, so it can read and write the files
that user can (results written after the run can be checked against their published seeds), and
it shares the machine's CPU (a busy worker slows the others; the time budget is wall-clock).

A party that misbehaves costs its episode, never the run: a worker that raises, dies (memory
included) or does not answer within the time budget (`Limits`: ``step_s`` per step,
``reset_s`` for the reset, wall-clock, per party in the worker) raises `PartyFault` naming the
party and the reason; the runner records the episode as a failure with that reason.

Scenarios above `MAX_PROCESSES` - 1 drones put several drones in one worker (`worker_groups`):
the station always has its own, the drones are dealt round-robin over the rest.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import sys
import time
import types
from dataclasses import dataclass
from typing import Any

import numpy as np
from swarmzoo.envs.channel import STATION

#: Default wall-clock budgets (s): one step's action, and the reset (where planners plan).
DEFAULT_STEP_S = 10.0
DEFAULT_RESET_S = 120.0
#: Default address-space limit of a worker process (bytes).
DEFAULT_MEMORY_BYTES = 4 << 30
#: The most worker processes one episode uses: the station's, and up to 16 for the drones.
MAX_PROCESSES = 17
#: What a worker keeps of the judge's environment.
_KEPT_ENV = ("PATH", "LANG", "LC_ALL", "LC_CTYPE", "TZ")
_PR_SET_DUMPABLE, _PR_CAPBSET_DROP, _PR_SET_NO_NEW_PRIVS = 4, 24, 38
_CAPABILITY_V3 = 0x20080522


class PartyFault(Exception):
    """A party broke the protocol (raised, died, timed out, or sent a malformed action)."""

    def __init__(self, party: str, reason: str) -> None:
        super().__init__(f"{party}: {reason}")
        self.party, self.reason = party, reason


@dataclass(frozen=True)
class Limits:
    """What one party may spend: wall-clock seconds per step and for the reset, and the
    address space of its worker process."""

    step_s: float = DEFAULT_STEP_S
    reset_s: float = DEFAULT_RESET_S
    memory_bytes: int = DEFAULT_MEMORY_BYTES

    def __post_init__(self) -> None:
        for name in ("step_s", "reset_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"Limits.{name}: must be a positive number of seconds, got {v!r}")
        if not isinstance(self.memory_bytes, int) or self.memory_bytes < (256 << 20):
            raise ValueError(
                f"Limits.memory_bytes: must be an int of at least 256 MiB, got {self.memory_bytes!r}"
            )


def worker_groups(parties: list[str], max_processes: int = MAX_PROCESSES) -> list[list[str]]:
    """Parties per worker: one each while they fit, else the station alone and the drones
    dealt round-robin over ``max_processes - 1`` workers."""
    if max_processes < 2:
        raise ValueError(f"max_processes: must be >= 2, got {max_processes!r}")
    if len(parties) <= max_processes:
        return [[p] for p in parties]
    drones = [p for p in parties if p != STATION]
    groups = [drones[i :: max_processes - 1] for i in range(max_processes - 1)]
    return ([[STATION]] if STATION in parties else []) + groups


def confine(memory_bytes: int) -> None:
    """Confine this (worker) process: environment, memory, core files, privileges."""
    import resource

    kept = {k: os.environ[k] for k in _KEPT_ENV if k in os.environ}
    os.environ.clear()
    os.environ.update(kept, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", HOME="/nonexistent")
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    set_dumpable(False)  # parties cannot read each other's memory either
    if os.geteuid() == 0:
        _drop_capabilities()


def shield_judge() -> None:
    """Close the judge's ``/proc/<pid>/mem``, ``environ`` and ``fd`` to every process without
    ``CAP_SYS_PTRACE`` (the workers drop it)."""
    set_dumpable(False)


def set_dumpable(flag: bool) -> None:
    """``prctl(PR_SET_DUMPABLE)``: a non-dumpable process's ``/proc`` files are closed to
    processes of its user that lack ``CAP_SYS_PTRACE``."""
    try:
        _libc().prctl(_PR_SET_DUMPABLE, int(flag), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the workers' address spaces stay apart
        pass


def _libc() -> Any:
    import ctypes

    return ctypes.CDLL(None, use_errno=True)


def _drop_capabilities() -> None:
    """Drop every capability (a root worker keeps its uid, so it can still read the installed
    code, but it can no longer read other processes' memory nor bypass file permissions)."""
    import ctypes

    class Header(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]

    class Data(ctypes.Structure):
        _fields_ = [(n, ctypes.c_uint32) for n in ("effective", "permitted", "inheritable")]

    libc = _libc()
    for cap in range(64):
        libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0)  # past the last capability: EINVAL, ignored
    if libc.capset(ctypes.byref(Header(_CAPABILITY_V3, 0)), (Data * 2)()) != 0:
        raise OSError(ctypes.get_errno(), "capset: could not drop the worker's capabilities")
    libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0)


def _serve(conn: Any, policy_name: str, factory: Any, seeds: dict[str, int], memory: int) -> None:
    """A worker's loop: build its parties' policies, then answer reset / act / debug."""
    try:
        confine(memory)
        try:
            import torch

            torch.set_num_threads(1)
        except ImportError:
            pass
        if factory is None:
            from swarmzoo.baselines.registry import make_team as factory
        team = factory(policy_name)
        policies = {p: team.party(p, s) for p, s in seeds.items()}
    except BaseException as e:  # noqa: BLE001 - any failure is the party's, reported by name
        conn.send(("error", f"building its policy raised {type(e).__name__}: {e}", None))
        return
    conn.send(("ok", None, None))
    while True:
        try:
            kind, payload = conn.recv()
        except (EOFError, OSError):
            return
        if kind == "close":
            return
        cpu: dict[str, float] = {}
        try:
            if kind == "reset":
                brief, per_party = payload
                out: Any = None
                for p, (obs, info) in per_party.items():
                    t0 = time.process_time()
                    policies[p].reset(brief, obs, info)
                    cpu[p] = time.process_time() - t0
            elif kind == "act":
                out = {}
                for p, (obs, info) in payload.items():
                    t0 = time.process_time()
                    out[p] = np.asarray(policies[p].act(obs, info))
                    cpu[p] = time.process_time() - t0
            else:  # "debug"
                out = {p: getattr(pol, "debug_state", dict)() for p, pol in policies.items()}
        except MemoryError:
            conn.send(("error", f"ran out of memory (limit {memory >> 20} MiB)", None))
            return
        except BaseException as e:  # noqa: BLE001
            conn.send(("error", f"{kind} raised {type(e).__name__}: {e}", None))
            return
        conn.send(("ok", out, cpu))


_CONTEXT: Any = None


def _context() -> Any:
    """The forkserver context, its server started with a scrubbed environment."""
    global _CONTEXT
    if _CONTEXT is None:
        shield_judge()
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["swarmzoo.eval.party_preload"])
        saved = dict(os.environ)
        os.environ.clear()
        os.environ.update({k: saved[k] for k in _KEPT_ENV if k in saved})
        try:
            from multiprocessing import forkserver

            forkserver.ensure_running()
        finally:
            os.environ.clear()
            os.environ.update(saved)
        _CONTEXT = ctx
    return _CONTEXT


@contextlib.contextmanager
def _blank_main():
    """Start workers without the judge's ``__main__``: `multiprocessing` would otherwise have
    each worker run the judge's main script again (its module-level code, and its imports)."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


class _Worker:
    def __init__(self, parties: list[str], policy_name: str, factory: Any, seeds: dict, limits):
        ctx = _context()
        self.parties = parties
        self.conn, child = ctx.Pipe()
        own = {p: seeds[p] for p in parties}
        self.proc = ctx.Process(
            target=_serve, args=(child, policy_name, factory, own, limits.memory_bytes), daemon=True
        )
        with _blank_main():
            self.proc.start()
        child.close()

    def send(self, kind: str, payload: Any) -> None:
        try:
            self.conn.send((kind, payload))
        except (BrokenPipeError, OSError):
            pass  # it died; `receive` says why

    def receive(self, deadline: float, what: str) -> tuple[Any, dict]:
        party = self.parties[0] if len(self.parties) == 1 else "+".join(self.parties)
        if not self.conn.poll(max(0.0, deadline - time.monotonic())):
            alive = self.proc.is_alive()
            self.kill()
            raise PartyFault(
                party, f"no answer to {what} within its time budget" if alive else self._death()
            )
        try:
            status, out, cpu = self.conn.recv()
        except (EOFError, OSError):
            raise PartyFault(party, self._death()) from None
        if status != "ok":
            self.kill()
            raise PartyFault(party, out)
        return out, cpu or {}

    def _death(self) -> str:
        self.proc.join(1.0)
        code = self.proc.exitcode
        if code is not None and code < 0:
            return f"its process was killed by signal {-code}"
        return f"its process exited (code {code})"

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(1.0)
        self.conn.close()

    def close(self) -> None:
        if self.proc.is_alive():
            self.send("close", None)
            self.proc.join(2.0)
        self.kill()


class ProcessTeamRun:
    """A team's parties, each in its own worker process (see the module docstring).

    Args:
        policy_name: the registry name the workers build (``factory(policy_name)``).
        seeds: each party's seed.
        factory: ``name -> Team`` (a picklable module-level callable; default the registry's).
        limits: the time and memory budgets.
        max_processes: the most workers (`worker_groups`).
    """

    def __init__(
        self,
        policy_name: str,
        seeds: dict[str, int],
        *,
        factory: Any = None,
        limits: Limits | None = None,
        max_processes: int = MAX_PROCESSES,
    ) -> None:
        self.name, self.seeds, self.factory = policy_name, dict(seeds), factory
        self.limits = limits or Limits()
        self.max_processes = max_processes
        self.workers: list[_Worker] = []
        self.left: set[str] = set()
        self.cpu_s: dict[str, float] = {}

    def reset(self, brief: Any, observations: dict, infos: dict) -> None:
        self.close()
        parties = list(observations)
        self.cpu_s = dict.fromkeys(parties, 0.0)
        self.left = set()
        groups = worker_groups(parties, self.max_processes)
        self.workers = [
            _Worker(g, self.name, self.factory, self.seeds, self.limits) for g in groups
        ]
        start = time.monotonic()
        for w in self.workers:
            w.receive(start + self.limits.reset_s, "its start")
        for w in self.workers:
            w.send(
                "reset",
                (brief, {p: (observations[p], dict(infos.get(p) or {})) for p in w.parties}),
            )
        for w in self.workers:
            _, cpu = w.receive(start + self.limits.reset_s * len(w.parties), "the reset")
            self._count(cpu)

    def act(self, observations: dict, infos: dict) -> dict[str, np.ndarray]:
        """One action per party in ``observations``, each computed in its party's worker."""
        unknown = [p for p in observations if p not in self.cpu_s]
        if unknown:
            raise ValueError(f"{self.name}: observation for unknown party {unknown[0]!r}")
        self.left |= {p for p in self.cpu_s if p not in observations}
        start = time.monotonic()
        busy = []
        for w in self.workers:
            mine = {
                p: (observations[p], dict(infos.get(p) or {}))
                for p in w.parties
                if p in observations
            }
            if mine:
                w.send("act", mine)
                busy.append((w, len(mine)))
        out: dict[str, np.ndarray] = {}
        for w, k in busy:
            actions, cpu = w.receive(start + self.limits.step_s * k, "a step")
            self._count(cpu)
            out.update(actions)
        return out

    def _count(self, cpu: dict[str, float]) -> None:
        for p, s in cpu.items():
            self.cpu_s[p] += float(s)

    @property
    def cpu_total_s(self) -> float:
        return float(sum(self.cpu_s.values()))

    @property
    def processes(self) -> int:
        """Worker processes this episode used."""
        return len(self.workers)

    def debug_state(self) -> dict[str, Any]:
        """The station's debug state with every party's events merged (as `TeamRun`'s)."""
        from swarmzoo.baselines.team_run import merge_debug_states

        states: dict[str, dict] = {}
        start = time.monotonic()
        for w in self.workers:
            w.send("debug", None)
        for w in self.workers:
            d, _ = w.receive(start + self.limits.step_s, "a debug query")
            states.update(d)
        return merge_debug_states(states, self.left)

    def close(self) -> None:
        for w in self.workers:
            w.close()
        self.workers = []
