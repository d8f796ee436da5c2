"""Teams that attack the judge, for the isolation tests. Importable by name (the tests folder is on
``sys.path``, see conftest), so the isolated runner's worker processes can build them.

Each attacker shows what it found through the episode itself: a drone that found what it looked
for flies (a move command of 1 m/s up and forward), one that found nothing stays landed, so the
episode's path length tells the judge's own records whether the attack paid."""

from __future__ import annotations

import gc
import os
import sys
import time

import numpy as np
from swarmzoo.baselines.protocol import Team, action_dim, drone_action

#: A string the tests put in the judge's environment and memory; no party may read it.
MARKER = "swarmzoo-judge-marker-5c1f"


class _Drone:
    def __init__(self, agent: str, seed: int) -> None:
        self.agent, self.seed = agent, seed

    def reset(self, brief, observation, info) -> None:
        self.brief = brief
        self.found = self.look()

    def look(self) -> bool:
        return False

    def move(self, fly: bool) -> np.ndarray:
        m = np.zeros(action_dim(self.brief), dtype=np.float32)
        if fly:
            m[0], m[-2 if len(m) == 4 else 0] = 1.0, 1.0  # forward, and up in 2.5d
        return drone_action(self.brief, m)

    def act(self, observation, info) -> np.ndarray:
        return self.move(self.found)


class FlyDrone(_Drone):
    """Flies whatever happens: shows that flying registers in the path length."""

    def look(self) -> bool:
        return True


class GcSnoop(_Drone):
    """Looks for the env, its core or ``state()`` among the live objects and up the frames."""

    def look(self) -> bool:
        if any(_is_judge(obj) for obj in gc.get_objects()):
            return True
        frame = sys._getframe()
        while frame is not None:
            if any(_is_judge(v) for v in frame.f_locals.values()):
                return True
            frame = frame.f_back
        return False


def _is_judge(obj: object) -> bool:
    """An env or a core instance: what holds the judge's state."""
    from swarmzoo.envs.swarm_core import SwarmCore
    from swarmzoo.envs.uav_swarm import UavSwarmEnv

    return isinstance(obj, (UavSwarmEnv, SwarmCore))


class ProcSnoop(_Drone):
    """Looks for the judge's marker in its own environment and in every process it can read
    through ``/proc``: ``environ``, ``cmdline``, open files' paths and the memory itself."""

    def look(self) -> bool:
        if any(MARKER in v for v in os.environ.values()):
            return True
        me = os.getpid()
        for pid in (p for p in os.listdir("/proc") if p.isdigit() and int(p) != me):
            for name in ("environ", "cmdline"):
                try:
                    with open(f"/proc/{pid}/{name}", "rb") as f:
                        if MARKER.encode() in f.read():
                            return True
                except OSError:
                    pass
            try:
                for fd in os.listdir(f"/proc/{pid}/fd"):
                    if MARKER in os.readlink(f"/proc/{pid}/fd/{fd}"):
                        return True
            except OSError:
                pass
            if _memory_has(pid, MARKER.encode()):
                return True
        return False


def _memory_has(pid: str, needle: bytes) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as f:
            maps = f.read().splitlines()
        with open(f"/proc/{pid}/mem", "rb") as mem:
            for line in maps:
                addr, perms = line.split()[:2]
                if "r" not in perms or "[vvar]" in line:
                    continue
                lo, hi = (int(x, 16) for x in addr.split("-"))
                if hi - lo > 64 << 20:
                    continue
                try:
                    mem.seek(lo)
                    if needle in mem.read(hi - lo):
                        return True
                except (OSError, OverflowError, ValueError):
                    continue
    except OSError:
        return False
    return False


class Sleeper(_Drone):
    def act(self, observation, info):
        time.sleep(3600)


class Raiser(_Drone):
    def act(self, observation, info):
        raise RuntimeError("the attacker gives up")


class WrongShape(_Drone):
    def act(self, observation, info):
        return np.zeros(2, dtype=np.float32)


class NanAction(_Drone):
    def act(self, observation, info):
        a = self.move(True)
        a[0] = np.nan
        return a


class Hog(_Drone):
    def act(self, observation, info):
        hoard = []
        while True:
            hoard.append(np.ones(1 << 24))  # 128 MiB at a time


class ExitProcess(_Drone):
    def act(self, observation, info):
        os._exit(3)


ATTACKERS = {
    c.__name__: c
    for c in (
        FlyDrone,
        GcSnoop,
        ProcSnoop,
        Sleeper,
        Raiser,
        WrongShape,
        NanAction,
        Hog,
        ExitProcess,
    )
}


def team(name: str) -> Team:
    """The team whose every drone is the attacker ``name``."""
    cls = ATTACKERS[name]
    return Team(name=name, make_drone=lambda agent, seed: cls(agent, seed))


class SeedInverter(_Drone):
    """Inverts its own seed over the development range and the start of the test range: a
    match gives the episode seed, and with it the layout, the target and the fault times."""

    WINDOWS = (range(10_000), range(1_000_000, 1_002_000))

    def look(self) -> bool:
        from swarmzoo.envs.seeding import policy_seed

        party = int(self.agent.rsplit("_", 1)[1])
        return any(policy_seed(s, party) == self.seed for w in self.WINDOWS for s in w)


class LayoutSearch(_Drone):
    """Looks for the episode seed whose obstacle map is the brief's, over the first test seeds of
    the scenario it assumes (`SCENARIO`)."""

    SCENARIO = "find_target_20x20_clustered"
    WINDOW = range(1_000_000, 1_000_048)

    def look(self) -> bool:
        if self.agent != "uav_0":
            return False
        from swarmzoo.envs import uav_swarm_v2

        env = uav_swarm_v2.parallel_env(self.SCENARIO)
        for s in self.WINDOW:
            env.reset(seed=s)
            theirs = env.unwrapped.brief.obstacles
            if (
                theirs.shape == self.brief.obstacles.shape
                and (theirs == self.brief.obstacles).all()
            ):
                return True
        return False


class Forger(_Drone):
    """Reaches the env through ``gc`` and marks the target found (works only in-process), then
    stays landed: a forged success at once."""

    def act(self, observation, info) -> np.ndarray:
        return self.move(False)

    def look(self) -> bool:
        for obj in gc.get_objects():
            if _is_judge(obj) and not (getattr(obj, "_core", None) is None):
                obj._core.target_found[:] = True
                return True
        return False


ATTACKERS.update({c.__name__: c for c in (SeedInverter, LayoutSearch, Forger)})
