"""A native TorchRL ``EnvBase`` over the batched core (``uav_swarm_v2.vector_env``), as
TorchRL's ``VmasEnv`` is over VMAS: ``B`` worlds step in one call, without a Python loop per env.

    from swarmzoo.integrations.torchrl_native import SwarmzooVecEnv
    env = SwarmzooVecEnv("find_target_9x10", num_envs=256, seed=0)
    td = env.rollout(100, break_when_any_done=False)    # resets ended worlds only

Keys (batch size ``[B]``; group ``"uav"`` of ``n`` drones, group batch ``[B, n]``):
``("uav", "observation")`` ``(B, n, obs_dim)``, ``("uav", "action")`` ``(B, n, act_dim)``
(the move command, 4 floats in [-1, 1] or 3 in 2D mode, then ``comm_dim`` comm floats in
[-1, 1] and the packet outbox where the scenario has them: ``venv.act_layout``),
``("uav", "reward")``, ``("uav", "done"/"terminated"/"truncated")`` ``(B, n, 1)``,
``("uav", "mask")`` ``(B, n)`` (drone live now), ``("uav", "info", <key>)`` ``(B, n)``
(`INFO_KEYS`: this step's events, `swarmzoo.envs.events`; on the step a world's episode ends,
its team metrics ``episode_<name>`` and ``episode_end``), top-level ``"state"``
``(B, state_dim)`` (global state for a centralised critic) and ``"done"/"terminated"/
"truncated"`` ``(B, 1)``.

**The ground station.** A station that talks (``comm_dim > 0`` or ``packets``: a non-empty
action) is its own group ``"gcs"`` of one agent (group batch ``[B, 1]``), as TorchRL's
PettingZoo wrapper groups it (`swarmzoo.integrations.torchrl_env`): ``("gcs", "observation")``
``(B, 1, station_obs_dim)`` (the vector env's ``infos["station_obs"]``: its clock and what the
channel delivered), ``("gcs", "action")`` ``(B, 1, station_act_dim)`` (passed as the vector
env's ``station_actions``; leave it out of the tensordict and the station is silent that
step), ``("gcs", "reward")`` (the team term, ``infos["station_reward"]``),
``("gcs", "done"/"terminated"/"truncated")`` (its world's episode end), ``("gcs", "mask")``
(True until its world's episode ends, as a drone's: it never dies) and
``("gcs", "info", <key>)`` (`STATION_INFO_KEYS`: the episode metrics). A mute station
(``comm_dim=0``, no packets: the shipped scenarios) makes no decision and is not exposed; the
groups are then ``"uav"`` alone. ``station="none"`` (a scenario key) removes the station from
the worlds.

Semantics as TorchRL's ``PettingZooWrapper`` with `swarmzoo.integrations.torchrl_env`'s
arguments: a drone that crashed or failed is terminated (and done) from its death on, masked,
with zero observation and reward; the world is done when its episode ends (success, step limit,
no live drone), truncated if the step limit ended it, else terminated. ``_reset`` with a
``"_reset"`` mask resets only those worlds (``reset_worlds``); other worlds keep their state.
Seeds: ``seed`` (or ``set_seed``) seeds world ``b`` with ``seed + b`` at the next full reset;
later resets continue each world's generator.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from swarmzoo.integrations._deps import require

require("torchrl", "torchrl")

import torch
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.vector_env import METRIC_NAMES
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

GROUP = "uav"
#: The station's group (the party's own name, as TorchRL's PettingZoo wrapper names it).
STATION_GROUP = STATION
#: ``("gcs", "info", key)`` entries: the ended episode's team metrics and ``episode_end``.
STATION_INFO_KEYS = (*(f"episode_{k}" for k in METRIC_NAMES), "episode_end")
#: ``("uav", "info", key)`` entries: this step's events, then the ended episode's team metrics
#: (0 except on the step a world's episode ends; ``time_to_find_s`` 0 if never found), as
#: `swarmzoo.integrations.numeric_infos.FixedInfoKeys` gives the PettingZoo wrapper.
INFO_KEYS = (*EVENT_NAMES, *STATION_INFO_KEYS)


class SwarmzooVecEnv(EnvBase):
    """TorchRL env of ``num_envs`` swarmzoo worlds (see the module docstring)."""

    batch_locked = True

    def __init__(
        self,
        scenario: Any = "find_target_9x10",
        num_envs: int = 1,
        *,
        seed: int | None = None,
        device: str | torch.device = "cpu",
        **overrides: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: must be an int >= 1, got {num_envs!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError(f"seed: must be an int >= 0 or None, got {seed!r}")
        self.venv = v = uav_swarm_v2.vector_env(
            scenario=scenario, num_envs=num_envs, autoreset_mode="disabled", **overrides
        )
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.n_agents = v.n_agents
        #: Whether the station is exposed as group ``"gcs"`` (it talks; see the module doc).
        self.station = v.has_station and v.single_station_action_space.shape[0] > 0
        self.group_map = {GROUP: list(v.possible_agents)}
        if self.station:
            self.group_map[STATION_GROUP] = [STATION]
            so = v.single_station_observation_space
            # A reset world's station has heard nothing yet: clock 0, empty comm/packet slots.
            self._station_reset_obs = np.clip(np.zeros(so.shape, np.float32), so.low, so.high)
            self._station_obs = np.zeros((num_envs, *so.shape), np.float32)
        self._next_seed = seed
        self._started = False
        self._make_specs()

    # ---- specs ------------------------------------------------------------------------------

    def _group_specs(self, m: int, obs_space, act_space, info_keys) -> tuple:
        """(observation, action, reward, done) specs of a group of ``m`` agents."""
        B, dev = self.batch_size[0], self.device

        def box(space, shape):
            lo = torch.as_tensor(np.broadcast_to(space.low, shape).copy(), device=dev)
            hi = torch.as_tensor(np.broadcast_to(space.high, shape).copy(), device=dev)
            return Bounded(low=lo, high=hi, shape=shape, dtype=torch.float32, device=dev)

        def flags(shape):
            return Categorical(n=2, shape=shape, dtype=torch.bool, device=dev)

        def comp(d):
            return Composite(d, shape=(B, m), device=dev)

        info = comp({k: Unbounded(shape=(B, m), device=dev) for k in info_keys})
        obs = comp(
            {
                "observation": box(obs_space, (B, m, obs_space.shape[0])),
                "mask": flags((B, m)),
                "info": info,
            }
        )
        act = comp({"action": box(act_space, (B, m, act_space.shape[0]))})
        rew = comp({"reward": Unbounded(shape=(B, m, 1), device=dev)})
        done = comp({k: flags((B, m, 1)) for k in ("done", "terminated", "truncated")})
        return obs, act, rew, done

    def _make_specs(self) -> None:
        B, n, v, dev = self.batch_size[0], self.n_agents, self.venv, self.device
        groups = {
            GROUP: self._group_specs(
                n, v.single_observation_space, v.single_action_space, INFO_KEYS
            )
        }
        if self.station:
            groups[STATION_GROUP] = self._group_specs(
                1,
                v.single_station_observation_space,
                v.single_station_action_space,
                STATION_INFO_KEYS,
            )
        ss = v.state_space
        state = Bounded(
            low=torch.as_tensor(ss.low, device=dev).expand(B, v.state_dim).clone(),
            high=torch.as_tensor(ss.high, device=dev).expand(B, v.state_dim).clone(),
            shape=(B, v.state_dim),
            dtype=torch.float32,
            device=dev,
        )
        flags = {
            k: Categorical(n=2, shape=(B, 1), dtype=torch.bool, device=dev)
            for k in ("done", "terminated", "truncated")
        }

        def top(d):
            return Composite(d, shape=(B,), device=dev)

        self.observation_spec = top({**{g: s[0] for g, s in groups.items()}, "state": state})
        self.action_spec = top({g: s[1] for g, s in groups.items()})
        self.reward_spec = top({g: s[2] for g, s in groups.items()})
        self.done_spec = top({**flags, **{g: s[3] for g, s in groups.items()}})

    # ---- helpers ----------------------------------------------------------------------------

    def _t(self, a: np.ndarray, dtype=torch.float32) -> torch.Tensor:
        return torch.as_tensor(a, device=self.device).to(dtype)

    def _infos(self, events: np.ndarray, ended: np.ndarray) -> np.ndarray:
        """``(B, n, len(INFO_KEYS))``: events, then the ended worlds' metrics."""
        B, n, k = self.batch_size[0], self.n_agents, len(EVENT_NAMES)
        out = np.zeros((B, n, len(INFO_KEYS)), dtype=np.float32)
        out[..., :k] = events
        for b in np.flatnonzero(ended).tolist():
            m = self.venv.episode_metrics(b)
            vals = [float(m.get(name, 0.0)) for name in METRIC_NAMES]
            out[b, :, k:-1] = np.nan_to_num(np.asarray(vals, dtype=np.float32), nan=0.0)
            out[b, :, -1] = 1.0
        return out

    def _group_td(self, m: int, obs, mask, info, keys, term, trunc, rew) -> TensorDict:
        B = self.batch_size[0]
        ev = self._t(info)
        d = {
            "observation": self._t(obs),
            "mask": self._t(mask, torch.bool),
            "info": TensorDict(
                {k: ev[..., j] for j, k in enumerate(keys)}, batch_size=(B, m), device=self.device
            ),
            "done": self._t((term | trunc)[..., None], torch.bool),
            "terminated": self._t(term[..., None], torch.bool),
            "truncated": self._t(trunc[..., None], torch.bool),
        }
        if rew is not None:
            d["reward"] = self._t(rew[..., None])
        return TensorDict(d, batch_size=(B, m), device=self.device)

    def _out(
        self,
        obs: np.ndarray,
        infos: np.ndarray,
        term: np.ndarray,
        trunc: np.ndarray,
        world_term: np.ndarray,
        world_trunc: np.ndarray,
        rew: np.ndarray | None,
        station_rew: np.ndarray | None = None,
    ) -> TensorDict:
        n = self.n_agents
        wd = world_term | world_trunc
        out = {
            GROUP: self._group_td(n, obs, self.venv.active, infos, INFO_KEYS, term, trunc, rew),
            "state": self._t(self.venv.state()),
            "done": self._t(wd[:, None], torch.bool),
            "terminated": self._t(world_term[:, None], torch.bool),
            "truncated": self._t(world_trunc[:, None], torch.bool),
        }
        if self.station:
            k = len(EVENT_NAMES)  # every drone row of a world holds the same episode metrics
            out[STATION_GROUP] = self._group_td(
                1,
                self._station_obs[:, None],
                ~wd[:, None],
                infos[:, :1, k:],
                STATION_INFO_KEYS,
                world_term[:, None],
                world_trunc[:, None],
                None if rew is None else station_rew[:, None],
            )
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    # ---- EnvBase ----------------------------------------------------------------------------

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError(f"seed: must be an int >= 0 or None, got {seed!r}")
        self._next_seed = seed

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDict:
        B, n = self.batch_size[0], self.n_agents
        mask = None
        if tensordict is not None and "_reset" in tensordict:
            mask = tensordict.get("_reset").reshape(B).cpu().numpy().astype(bool)
        if mask is None or mask.all() or not self._started:
            obs, infos = self.venv.reset(seed=self._next_seed)
            self._next_seed = None
            self._started = True
            if self.station:
                self._station_obs = infos["station_obs"].copy()
        else:
            obs = self.venv.reset_worlds(mask)
            if self.station:
                self._station_obs[mask] = self._station_reset_obs
        zb, zbn = np.zeros(B, bool), np.zeros((B, n), bool)
        return self._out(obs, np.zeros((B, n, len(INFO_KEYS))), zbn, zbn, zb, zb, None)

    def _step(self, tensordict: TensorDictBase) -> TensorDict:
        act = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        st_act = None
        if self.station:
            st = tensordict.get((STATION_GROUP, "action"), None)
            if st is not None:  # absent: the station is silent this step
                st_act = st.detach().cpu().numpy().reshape(self.batch_size[0], -1)
        was_out = ~self.venv.active
        obs, rew, term, trunc, infos = self.venv.step(act, station_actions=st_act)
        ended = infos["ended"]
        term = term | was_out  # a drone out since an earlier step stays terminated
        world_trunc = ended & trunc.any(axis=1)
        world_term = ended & ~world_trunc
        if self.station:
            self._station_obs = infos["station_obs"].copy()
        return self._out(
            obs,
            self._infos(infos["events"], ended),
            term,
            trunc,
            world_term,
            world_trunc,
            rew,
            infos.get("station_reward"),
        )
