"""The policy protocol every baseline follows: a team is one policy per party.

A party is a drone (``uav_i``) or the ground station (``gcs``). Each party's policy sees what that
party alone would see: the `MissionBrief` at reset, then its own observation and info every step
(for the station, what it received), and returns its own action (`swarmzoo.envs.observation_
layout.ActionLayout`: a drone's move command, then its ``comm`` vector and ``packets`` outbox
where the env has them). Parties share nothing but what the env's channel carries.

A `Team` is what a registry name makes: how to build the station's policy (None: a silent
station) and each drone's, from the party's own seed, plus the env options its parties need to
talk (``packets=True`` for the scripted planners' byte packets, ``comm_dim`` for learned teams).
Env options choose the payload format only: the link itself (latency, loss, range, bandwidth) is
the scenario's, and a team cannot set it.

``debug_state`` is optional on a party's policy: plots and rerun recordings use it when present
(the station's plan and event log, each drone's AMP state).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from swarmzoo.envs.brief import MissionBrief

#: Env option keys a team may ask for (the payload format of its messages).
TEAM_ENV_OPTIONS = ("comm_dim", "packets")


@runtime_checkable
class PartyPolicy(Protocol):
    """The policy of one party (a drone or the station)."""

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict[str, Any]) -> None:
        """Start an episode."""
        ...

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """This party's action."""
        ...


@dataclass(frozen=True)
class Team:
    """A registry entry made concrete: how to build each party's policy.

    Attributes:
        name: the registry name.
        make_drone: ``(agent, seed) -> PartyPolicy`` for drone ``agent``.
        make_station: ``seed -> PartyPolicy`` for the ground station, or None (silent station).
        env_options: env keys the parties need (a subset of `TEAM_ENV_OPTIONS`).
    """

    name: str
    make_drone: Callable[[str, int], PartyPolicy]
    make_station: Callable[[int], PartyPolicy] | None = None
    env_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        bad = sorted(set(self.env_options) - set(TEAM_ENV_OPTIONS))
        if bad:
            raise ValueError(
                f"{self.name}: env_options {bad} are not the team's to choose; a team may ask "
                f"for {list(TEAM_ENV_OPTIONS)} (the link itself is the scenario's)"
            )

    def party(self, party: str, seed: int) -> PartyPolicy:
        """The policy of ``party`` (``uav_i`` or ``gcs``) seeded with ``seed``."""
        if party == "gcs":
            return self.make_station(seed) if self.make_station is not None else SilentStation()
        return self.make_drone(party, seed)


def action_dim(brief: MissionBrief) -> int:
    """Move-command size: 4 (vx, vy, vz, yaw_rate) in 2.5d mode, 3 (vx, vy, yaw_rate) in 2d."""
    return 3 if brief.mode == "2d" else 4


def channel_action_size(brief: MissionBrief) -> int:
    """Size of the ``comm`` and ``packets`` fields of a party's action."""
    ch = brief.comms
    return ch.comm_dim + (ch.slots * (2 + ch.packet_bytes) if ch.packets else 0)


def drone_action(
    brief: MissionBrief, move: np.ndarray, tail: np.ndarray | None = None
) -> np.ndarray:
    """A drone's full action: ``move`` then the channel fields (``tail``, zeros when None)."""
    k = channel_action_size(brief)
    if not k:
        return np.asarray(move, dtype=np.float32)
    out = np.zeros(len(move) + k, dtype=np.float32)
    out[: len(move)] = move
    if tail is not None:
        out[len(move) :] = tail
    return out


class SilentStation:
    """A ground station that sends nothing (the station of teams whose drones need none)."""

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict[str, Any]) -> None:
        self._zeros = np.zeros(channel_action_size(brief), dtype=np.float32)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self._zeros.copy()
