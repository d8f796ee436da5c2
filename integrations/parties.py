"""Which parties an integration drives: the drones, and the ground station ``gcs`` where the
library can train it.

``uav_swarm_v2`` envs hold the ground station ``gcs`` (`swarmzoo.envs.channel.STATION`) as an
agent after the drones unless the scenario says ``station="none"``. Its action is its ``comm``
vector and ``packets`` outbox only: with ``comm_dim=0`` and ``packets=False`` (every shipped
scenario) it is ``Box(shape=(0,))`` and the station is *mute*: it makes no decision, its
observation is its clock, its reward the team term every drone's reward already holds, and the
env lets its action be left out. A *talking* station (``comm_dim > 0`` or ``packets``) is a
party that a multi-group library (TorchRL, BenchMARL) trains as its own group.

- `station_talks` says which kind an env has.
- `DronesOnly` is a PettingZoo parallel wrapper without the station, for libraries that train
  one policy over agents with equal spaces (SuperSuit/SB3, RLlib's shared policy): its agents,
  observations, rewards, dones and infos are the drones' only. The hidden station acts the
  all-zero action every step: nothing when mute; with ``comm_dim`` a zero vector, and no
  packet (length 0). That is what a team without a station policy plays in evaluation
  (`swarmzoo.baselines.protocol.SilentStation`), so policies trained behind `DronesOnly` meet
  the same station there. ``station="none"`` instead removes the station from the env.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from swarmzoo.envs.channel import STATION
from swarmzoo.integrations.forwarding import Forwarding


def has_station(env: Any) -> bool:
    """Whether the parallel env ``env`` (or a wrapper of it) has the station as an agent."""
    return STATION in env.possible_agents


def station_talks(env: Any) -> bool:
    """Whether ``env`` has a station whose action space is not empty (``comm_dim`` / packets)."""
    return has_station(env) and int(env.action_space(STATION).shape[0]) > 0


def _drop(d: dict) -> dict:
    return {a: v for a, v in d.items() if a != STATION}


class DronesOnly(Forwarding):
    """``env`` without its ground station, which sends zeros; see the module docstring."""

    def __init__(self, env: ParallelEnv, who: str = "DronesOnly") -> None:
        if not isinstance(env, ParallelEnv):
            raise TypeError(
                f"{who} wraps a PettingZoo ParallelEnv (e.g. uav_swarm_v2.parallel_env(...)), "
                f"got {type(env).__name__}"
            )
        self.env = env
        self.possible_agents = [a for a in env.possible_agents if a != STATION]
        self.metadata = env.metadata
        self.render_mode = env.render_mode
        self._station_action = None
        if station_talks(env):
            sp = env.action_space(STATION)
            self._station_action = np.zeros(sp.shape, dtype=sp.dtype)

    @property
    def agents(self) -> list[str]:
        return [a for a in self.env.agents if a != STATION]

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return _drop(obs), _drop(infos)

    def step(self, actions: dict[str, Any]):
        if isinstance(actions, dict):
            actions = _drop(actions)  # a mute station's empty action may be left out
            if self._station_action is not None and STATION in self.env.agents:
                actions[STATION] = self._station_action
        return tuple(_drop(d) for d in self.env.step(actions))


def drones_only(env: ParallelEnv, who: str = "DronesOnly") -> ParallelEnv:
    """``env`` itself without a station, else `DronesOnly` of it."""
    return DronesOnly(env, who) if has_station(env) else env
