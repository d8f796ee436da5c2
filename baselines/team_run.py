"""`TeamRun`: a team's parties in one process, each fed only its own observation and info.

What the evaluation runner and the training loops use to drive a `Team` against the env: one
policy object per party (``uav_i`` and, when the env has it, ``gcs``), each seeded with its own
seed (`swarmzoo.envs.seeding.policy_seed` of the episode seed and the party's index), reset with
the brief and its own first observation, then asked for its own action with its own observation
and info every step. Parties never see each other's objects; what they know of each other is
what the env's channel delivered.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from swarmzoo.baselines.protocol import TEAM_ENV_OPTIONS, PartyPolicy, Team
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.seeding import policy_seed


def env_overrides(team: Team, overrides: dict[str, Any] | None) -> dict[str, Any]:
    """``overrides`` plus the team's env options; a contradiction is a ValueError."""
    out = dict(overrides or {})
    for k, v in team.env_options.items():
        if k in out and out[k] != v:
            raise ValueError(
                f"{team.name} needs {k}={v!r} (its parties' message format), but the run sets "
                f"{k}={out[k]!r}"
            )
        out[k] = v
    for k in TEAM_ENV_OPTIONS:
        out.setdefault(k, {"comm_dim": 0, "packets": False}[k])
    return out


def party_seeds(episode_seed: int, parties: list[str], n_drones: int) -> dict[str, int]:
    """Each party's seed: drone ``i`` gets key ``i``, the station key ``n_drones``."""
    index = {p: (n_drones if p == STATION else int(p.rsplit("_", 1)[1])) for p in parties}
    return {p: policy_seed(int(episode_seed), index[p]) for p in parties}


class TeamRun:
    """The parties of ``team`` for one episode (see the module docstring).

    Args:
        team: the team.
        seeds: each party's seed (`party_seeds`).
    """

    def __init__(self, team: Team, seeds: dict[str, int]) -> None:
        self.team, self.seeds = team, dict(seeds)
        self.parties: dict[str, PartyPolicy] = {}
        self.left: set[str] = set()
        self.cpu_s: dict[str, float] = {}

    def reset(self, brief: MissionBrief, observations: dict, infos: dict) -> None:
        self.brief = brief
        self.parties = {p: self.team.party(p, self.seeds[p]) for p in observations}
        self.left: set[str] = set()
        self.cpu_s = dict.fromkeys(self.parties, 0.0)
        for p, pol in self.parties.items():
            t0 = time.process_time()
            pol.reset(brief, observations[p], dict(infos.get(p) or {}))
            self.cpu_s[p] += time.process_time() - t0

    def act(self, observations: dict, infos: dict) -> dict[str, np.ndarray]:
        """One action per party in ``observations`` (each from its own observation and info)."""
        out = {}
        for p in self.parties:
            if p not in observations:
                self.left.add(p)  # it left the episode (crashed or failed): never called again
        for p, obs in observations.items():
            pol = self.parties.get(p)
            if pol is None:
                raise ValueError(f"{self.team.name}: observation for unknown party {p!r}")
            t0 = time.process_time()
            out[p] = pol.act(obs, dict(infos.get(p) or {}))
            self.cpu_s[p] += time.process_time() - t0
        return out

    @property
    def cpu_total_s(self) -> float:
        return float(sum(self.cpu_s.values()))

    def debug_state(self) -> dict[str, Any]:
        """The station's debug state, with every party's events merged in time order and each
        drone's AMP state (plots and recordings)."""
        states = {}
        for p, pol in self.parties.items():
            fn = getattr(pol, "debug_state", None)
            states[p] = fn() if fn is not None else {}
        return merge_debug_states(states, self.left)


def merge_debug_states(states: dict[str, dict[str, Any]], left: set[str]) -> dict[str, Any]:
    """One team's debug state from each party's (``states``; ``left``: the parties that left):
    the station's fields, every party's events in time order, each drone's AMP state."""
    out: dict[str, Any] = {}
    events: list = []
    amp_states = {}
    for p, d in states.items():
        events += d.get("events", [])
        if p == STATION:
            out.update({k: v for k, v in d.items() if k != "events"})
        elif "amp_state" in d:
            amp_states[p] = "stopped" if p in left else d["amp_state"]
    if out or events:
        out["events"] = sorted(events, key=lambda e: e[0])
    if amp_states:
        out["amp_states"] = amp_states
    return out
