"""A native TorchRL ``EnvBase`` over the batched core (``uav_swarm_v1.vector_env``), as
TorchRL's ``VmasEnv`` is over VMAS: ``B`` worlds step in one call, without a Python loop per env.

    from swarmzoo.integrations.torchrl_native import SwarmzooVecEnv
    env = SwarmzooVecEnv("find_target_9x10", num_envs=256, seed=0)
    td = env.rollout(100, break_when_any_done=False)    # resets ended worlds only

Keys (batch size ``[B]``; one group ``"uav"`` of ``n`` drones, group batch ``[B, n]``):
``("uav", "observation")`` ``(B, n, obs_dim)``, ``("uav", "action")`` ``(B, n, act_dim)`` in
[-1, 1], ``("uav", "reward")``, ``("uav", "done"/"terminated"/"truncated")`` ``(B, n, 1)``,
``("uav", "mask")`` ``(B, n)`` (drone live now), ``("uav", "info", <key>)`` ``(B, n)``
(`INFO_KEYS`: this step's events, `swarmzoo.envs.events`; on the step a world's episode ends,
its team metrics ``episode_<name>`` and ``episode_end``), top-level ``"state"``
``(B, state_dim)`` (global state for a centralised critic) and ``"done"/"terminated"/
"truncated"`` ``(B, 1)``.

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
from swarmzoo.envs import uav_swarm_v1
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.vector_env import METRIC_NAMES
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

GROUP = "uav"
#: ``("uav", "info", key)`` entries: this step's events, then the ended episode's team metrics
#: (0 except on the step a world's episode ends; ``time_to_find_s`` 0 if never found), as
#: `swarmzoo.integrations.numeric_infos.FixedInfoKeys` gives the PettingZoo wrapper.
INFO_KEYS = (*EVENT_NAMES, *(f"episode_{k}" for k in METRIC_NAMES), "episode_end")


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
        self.venv = uav_swarm_v1.vector_env(
            scenario=scenario, num_envs=num_envs, autoreset_mode="disabled", **overrides
        )
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.n_agents = self.venv.n_agents
        self.group_map = {GROUP: list(self.venv.possible_agents)}
        self._next_seed = seed
        self._started = False
        self._make_specs()

    # ---- specs ------------------------------------------------------------------------------

    def _make_specs(self) -> None:
        B, n, v, dev = self.batch_size[0], self.n_agents, self.venv, self.device
        so, ss = v.single_observation_space, v.state_space

        def box(space, shape):
            lo = torch.as_tensor(np.broadcast_to(space.low, shape).copy(), device=dev)
            hi = torch.as_tensor(np.broadcast_to(space.high, shape).copy(), device=dev)
            return Bounded(low=lo, high=hi, shape=shape, dtype=torch.float32, device=dev)

        def flags(shape):
            return Categorical(n=2, shape=shape, dtype=torch.bool, device=dev)

        info = Composite(
            {k: Unbounded(shape=(B, n), device=dev) for k in INFO_KEYS}, shape=(B, n), device=dev
        )
        self.observation_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "observation": box(so, (B, n, v.obs_dim)),
                        "mask": flags((B, n)),
                        "info": info,
                    },
                    shape=(B, n),
                    device=dev,
                ),
                "state": box(ss, (B, v.state_dim)),
            },
            shape=(B,),
            device=dev,
        )
        self.action_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "action": Bounded(
                            low=-1.0,
                            high=1.0,
                            shape=(B, n, v.act_dim),
                            dtype=torch.float32,
                            device=dev,
                        )
                    },
                    shape=(B, n),
                    device=dev,
                )
            },
            shape=(B,),
            device=dev,
        )
        self.reward_spec = Composite(
            {
                GROUP: Composite(
                    {"reward": Unbounded(shape=(B, n, 1), device=dev)}, shape=(B, n), device=dev
                )
            },
            shape=(B,),
            device=dev,
        )
        self.done_spec = Composite(
            {
                "done": flags((B, 1)),
                "terminated": flags((B, 1)),
                "truncated": flags((B, 1)),
                GROUP: Composite(
                    {
                        "done": flags((B, n, 1)),
                        "terminated": flags((B, n, 1)),
                        "truncated": flags((B, n, 1)),
                    },
                    shape=(B, n),
                    device=dev,
                ),
            },
            shape=(B,),
            device=dev,
        )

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

    def _out(
        self,
        obs: np.ndarray,
        infos: np.ndarray,
        term: np.ndarray,
        trunc: np.ndarray,
        world_term: np.ndarray,
        world_trunc: np.ndarray,
        rew: np.ndarray | None,
    ) -> TensorDict:
        B, n = self.batch_size[0], self.n_agents
        done = term | trunc
        ev = self._t(infos)
        group = {
            "observation": self._t(obs),
            "mask": self._t(self.venv.active, torch.bool),
            "info": TensorDict(
                {k: ev[..., j] for j, k in enumerate(INFO_KEYS)},
                batch_size=(B, n),
                device=self.device,
            ),
            "done": self._t(done[..., None], torch.bool),
            "terminated": self._t(term[..., None], torch.bool),
            "truncated": self._t(trunc[..., None], torch.bool),
        }
        if rew is not None:
            group["reward"] = self._t(rew[..., None])
        wd = world_term | world_trunc
        return TensorDict(
            {
                GROUP: TensorDict(group, batch_size=(B, n), device=self.device),
                "state": self._t(self.venv.state()),
                "done": self._t(wd[:, None], torch.bool),
                "terminated": self._t(world_term[:, None], torch.bool),
                "truncated": self._t(world_trunc[:, None], torch.bool),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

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
            obs, _ = self.venv.reset(seed=self._next_seed)
            self._next_seed = None
            self._started = True
        else:
            obs = self.venv.reset_worlds(mask)
        zb, zbn = np.zeros(B, bool), np.zeros((B, n), bool)
        return self._out(obs, np.zeros((B, n, len(INFO_KEYS))), zbn, zbn, zb, zb, None)

    def _step(self, tensordict: TensorDictBase) -> TensorDict:
        act = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        was_out = ~self.venv.active
        obs, rew, term, trunc, infos = self.venv.step(act)
        ended = infos["ended"]
        term = term | was_out  # a drone out since an earlier step stays terminated
        world_trunc = ended & trunc.any(axis=1)
        world_term = ended & ~world_trunc
        return self._out(
            obs, self._infos(infos["events"], ended), term, trunc, world_term, world_trunc, rew
        )
