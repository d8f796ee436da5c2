"""Checking the parallel env's action dict: every live party's action, split into what the core
takes (drone commands, comm vectors, packets).

A party's action is one flat vector (`swarmzoo.envs.observation_layout.ActionLayout`): a drone's
``move`` command, then its ``comm`` vector and its ``packets`` outbox where the scenario has
them; the station's is ``comm`` and ``packets`` only. Accepted per party: what
`swarmzoo.envs.validation.action_vector` accepts. Refused with ValueError naming the party and
the field: NaN or inf anywhere, a wrong shape, a missing live party (except the station when
its action space is empty: with neither ``comm_dim`` nor ``packets`` it has nothing to say),
an unknown name, a malformed packet (`swarmzoo.envs.spaces.parse_outbox`). ``actions`` not a
dict: TypeError. Finite ``move`` and ``comm`` values outside [-1, 1] are clipped.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.spaces import PartySpaces, parse_outbox
from swarmzoo.envs.validation import action_vector, short


class PartyActions:
    """What `UavSwarmEnv.step` does with its ``actions`` argument (see the module docstring)."""

    def __init__(self, sp: PartySpaces, possible_agents: list[str]) -> None:
        self.sp, self.ch = sp, sp.channel
        self.n = sp.n_agents
        self.possible = possible_agents
        self.index = {a: i for i, a in enumerate(possible_agents)}
        A = sp.act_layout
        self.move_dim = A.slices["move"].stop
        self.size = A.size
        self.names = "[" + ", ".join(A.names) + f"] ({A.size} values)"
        self._cmd = np.zeros((1, self.n, 4))
        self.station = sp.station_act_layout
        self._st_shape = (self.station.size,) if self.station is not None else None

    def parse(
        self, actions: Any, live: list[str], live_mask: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, list | None]:
        """``(cmd (1, n, 4), comm (1, P, K) or None, packets or None)`` of ``actions``."""
        if not isinstance(actions, dict):
            raise TypeError(
                f"actions: must be a dict {{agent: action}}, got {type(actions).__name__}"
            )
        drones = [a for a in live if a != STATION]
        try:
            vals = [actions[a] for a in drones]
        except KeyError:
            vals = None
        arr = None
        if vals is not None and all(type(v) is np.ndarray and v.dtype.kind in "iuf" for v in vals):
            try:
                arr = np.array(vals, dtype=np.float64)
            except ValueError:  # ragged shapes
                arr = None
        if arr is None or arr.shape != (len(drones), self.size):
            arr = self._slow(actions, drones)
        omitted = STATION in live and STATION not in actions
        if len(actions) != len(live) - omitted:
            for a in actions:
                if a not in self.index:
                    raise ValueError(
                        f"actions: unknown agent {short(a, 60)}; agents are {self.possible[:16]}"
                    )
        self._finite(arr, drones, actions)
        mv = arr[:, : self.move_dim]
        np.clip(mv, -1.0, 1.0, out=mv)
        cmd = self._cmd
        if len(drones) == self.n and self.move_dim == 4 and self.size == 4:
            cmd = arr[None]
        else:
            cmd.fill(0.0)
            lv = live_mask
            if self.move_dim == 4:
                cmd[0, lv] = mv
            else:
                cmd[0, lv, 0:2] = mv[:, 0:2]
                cmd[0, lv, 3] = mv[:, 2]
        station = None
        if self.station is not None and STATION in live:
            if STATION not in actions and self.station.size == 0:
                station = np.zeros(0)  # nothing to give: an empty action may be left out
            elif STATION not in actions:
                raise ValueError(
                    f"actions: missing action for live agent {STATION!r}; every agent in "
                    "env.agents needs one"
                )
            else:
                v = actions[STATION]
                if type(v) is np.ndarray and v.dtype.kind in "iuf" and v.shape == self._st_shape:
                    station = v.astype(np.float64)  # the fast path of a well-formed action
                else:
                    station = action_vector(v, STATION, self.station.size, self._st_names())
                if station.size:
                    self._finite(station[None], [STATION], actions)
        return cmd, self._comm(arr, live_mask, station), self._packets(arr, drones, station)

    def _st_names(self) -> str:
        return "[" + ", ".join(self.station.names) + f"] ({self.station.size} values)"

    def _slow(self, actions: dict, drones: list[str]) -> np.ndarray:
        rows = []
        for a in drones:
            if a not in actions:
                raise ValueError(
                    f"actions: missing action for live agent {a!r}; every agent in "
                    f"env.agents needs one"
                )
            rows.append(action_vector(actions[a], a, self.size, self.names))
        return np.stack(rows) if rows else np.zeros((0, self.size))

    def _finite(self, arr: np.ndarray, names: list[str], actions: dict) -> None:
        if np.count_nonzero(np.isfinite(arr)) == arr.size:
            return
        r = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        c = int(np.flatnonzero(~np.isfinite(arr[r]))[0])
        lay = self.station if names[r] == STATION else self.sp.act_layout
        field = next(k for k, s in lay.slices.items() if s.start <= c < s.stop)
        raise ValueError(
            f"actions[{names[r]!r}]: NaN or inf in field {field!r} of "
            f"{short(actions[names[r]])}; actions must be finite (move and comm values outside "
            f"[-1, 1] are clipped)"
        )

    def _comm(
        self, arr: np.ndarray, live_mask: np.ndarray, station: np.ndarray | None
    ) -> np.ndarray | None:
        K = self.ch.comm_dim
        if not K:
            return None
        comm = np.zeros((1, self.sp.n_parties, K))
        s = self.sp.act_layout.slices["comm"]
        comm[0, : self.n][live_mask] = np.clip(arr[:, s], -1.0, 1.0)
        if station is not None:
            comm[0, self.n] = np.clip(station[self.station.slices["comm"]], -1.0, 1.0)
        return comm

    def _packets(
        self, arr: np.ndarray, drones: list[str], station: np.ndarray | None
    ) -> list | None:
        if not self.ch.packets:
            return None
        P, s = self.sp.n_parties, self.sp.act_layout.slices["packets"]
        sends = []
        for a, row in zip(drones, arr):
            pk = parse_outbox(row[s], a, self.ch, P)
            if pk:
                sends.append((self.index[a], pk))
        if station is not None:
            pk = parse_outbox(
                station[self.station.slices["packets"]], STATION, self.ch, P, station=True
            )
            if pk:
                sends.append((self.n, pk))
        return [sends]
