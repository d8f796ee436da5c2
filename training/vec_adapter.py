"""An SB3 ``VecEnv`` over copies of a PettingZoo parallel env, for parameter-shared training.

Every agent of every copy is one *row* of the vectorised env, and one shared policy acts for all
rows: ``num_envs = n_copies * max_agents``. Row ``r`` is agent ``r % max_agents`` (in
``possible_agents`` order) of copy ``r // max_agents``.

Why not SuperSuit's ``pettingzoo_env_to_vec_env_v1`` (`swarmzoo.integrations.death_padding`
makes the env fit it, for SuperSuit users): it expects every agent on every step, which for envs
whose agents die needs its ``black_death`` wrapper (dead agents kept in with zero observations until the
copy ends); the per-row episode end at death and the inactive-row conventions below, which
SB3's rollout buffer needs, are spelled out and tested here instead.

Agent death, padding and masking (the contract):

* A row whose agent terminates or is truncated reports ``done=True`` at that step, with
  ``info["terminal_observation"]`` (its last real observation), ``info["TimeLimit.truncated"]``
  (truncated and not terminated, so PPO bootstraps only real time-outs) and
  ``info["episode"] = {"r", "l", "t"}`` (the agent's return, length, wall time), which is what
  SB3's ``ep_info_buffer`` reads. ``info["is_success"]`` is copied if the env gives one.
* From then on the row is **inactive** until its copy resets: its observation is all zeros, its
  actions are ignored (not sent to the env), its reward is 0 and it reports ``done=True`` on
  every step with ``info = {"inactive": True, "terminal_observation": zeros}`` and **no**
  ``episode`` entry. ``active_mask`` (bool, one per row) says which rows are live.
  Why ``done=True`` on every inactive step rather than ``done=False`` until the copy resets:
  each inactive step is then a one-step, zero-reward "episode" whose GAE value target is exactly
  0, even when the rollout buffer ends inside the inactive stretch (with ``done=False`` SB3 would
  bootstrap that stretch from ``V(zeros)``), and the fresh observation after the copy's reset is
  an episode start (SB3 sets ``episode_starts`` from the previous ``dones``). Episode counts must
  therefore come from ``info["episode"]`` (as SB3's ``ep_info_buffer`` does), not from ``dones``.
* A copy auto-resets as soon as it has no live agent left (``env.agents`` is empty); rows that end
  on that step get the copy's reset observation, as in every SB3 ``VecEnv``.
* Padding: if copies have fewer than ``max_agents`` possible agents, the missing rows are
  permanently inactive (same convention).

The inactive rows still enter PPO's rollout buffer (SB3 has no per-sample mask); with the
convention above they carry zero observations and value targets of exactly 0, and their share of
a batch is ``1 - active_mask.mean()``. Keep that share small (e.g. train in a mode where agents
do not die, or with one agent per copy) and read ``active_mask`` if you write a masked algorithm.

Seeding: ``seed(s)`` makes copy ``c`` reset with seed ``s + c`` on the next ``reset()``; later
auto-resets draw their seeds from a per-copy ``np.random.Generator`` seeded the same way, so a
seeded run is reproducible whatever the env does with ``seed=None``.

``get_attr``/``set_attr``/``env_method``/``env_is_wrapped`` take *row* indices, act on each
distinct copy once and report one value per requested row (rows of one copy share a value).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.seeding import draw_train_seed

_STATION_HINT = {STATION: " (the ground station: make the env with station='none')"}


class ParallelVecEnv(VecEnv):
    """Parameter-shared ``VecEnv`` over ``len(env_fns)`` copies of a PettingZoo ``ParallelEnv``.

    Args:
        env_fns: one factory per copy, each returning a fresh parallel env.
        max_agents: rows per copy; defaults to the largest ``len(possible_agents)``.

    All agents of all copies must share one observation space and one action space: over
    ``uav_swarm_v2`` itself, make the env with ``station="none"`` (the ground station ``gcs``
    is an agent with its own spaces), as `swarmzoo.training.controller_env` does.
    """

    def __init__(self, env_fns: Sequence[Callable[[], Any]], max_agents: int | None = None) -> None:
        if len(env_fns) == 0:
            raise ValueError("ParallelVecEnv.env_fns: need at least one env factory")
        self.envs = [fn() for fn in env_fns]
        self.n_copies = len(self.envs)
        agent_lists = [list(e.possible_agents) for e in self.envs]
        widest = max(len(a) for a in agent_lists)
        if max_agents is None:
            max_agents = widest
        if max_agents < widest:
            raise ValueError(
                f"ParallelVecEnv.max_agents: {max_agents} is below the largest number of "
                f"possible agents ({widest})"
            )
        self.max_agents = int(max_agents)
        self._agents = agent_lists
        obs_space = self.envs[0].observation_space(agent_lists[0][0])
        act_space = self.envs[0].action_space(agent_lists[0][0])
        for c, env in enumerate(self.envs):
            for agent in agent_lists[c]:
                if env.observation_space(agent) != obs_space:
                    raise ValueError(
                        f"ParallelVecEnv: observation space of {agent!r} in copy {c} differs from "
                        f"the first agent's ({obs_space}); parameter sharing needs one space"
                        + _STATION_HINT.get(agent, "")
                    )
                if env.action_space(agent) != act_space:
                    raise ValueError(
                        f"ParallelVecEnv: action space of {agent!r} in copy {c} differs from "
                        f"the first agent's ({act_space}); parameter sharing needs one space"
                        + _STATION_HINT.get(agent, "")
                    )
        if not isinstance(obs_space, spaces.Box):
            raise TypeError(f"ParallelVecEnv: observation space must be a Box, got {obs_space}")
        self._obs_shape = obs_space.shape
        self._obs_dtype = obs_space.dtype
        super().__init__(self.n_copies * self.max_agents, obs_space, act_space)

        n = self.num_envs
        self.active_mask = np.zeros(n, dtype=bool)
        self.acted_mask = np.zeros(n, dtype=bool)
        self._returns = np.zeros(n, dtype=np.float64)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._starts = np.zeros(n, dtype=np.float64)
        self._copy_seeds: list[int | None] = [None] * self.n_copies
        self._rngs: list[np.random.Generator | None] = [None] * self.n_copies
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ layout helpers
    def row(self, copy: int, agent_index: int) -> int:
        """Row index of agent ``agent_index`` of copy ``copy``."""
        return copy * self.max_agents + agent_index

    def _zero_obs(self) -> np.ndarray:
        return np.zeros(self._obs_shape, dtype=self._obs_dtype)

    def _copies_of(self, indices: VecEnvIndices) -> list[int]:
        rows = list(self._get_indices(indices))
        for r in rows:
            if not 0 <= int(r) < self.num_envs:
                raise IndexError(f"ParallelVecEnv: row {r} out of range [0, {self.num_envs})")
        return [int(r) // self.max_agents for r in rows]

    # ------------------------------------------------------------------ seeding and reset
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed copy ``c`` with ``seed + c`` at the next ``reset()``; one entry per row."""
        if seed is None:
            self._copy_seeds = [None] * self.n_copies
            self._rngs = [None] * self.n_copies
        else:
            self._copy_seeds = [int(seed) + c for c in range(self.n_copies)]
            self._rngs = [np.random.default_rng(s) for s in self._copy_seeds]
        return [self._copy_seeds[r // self.max_agents] for r in range(self.num_envs)]

    def _next_seed(self, copy: int) -> int | None:
        rng = self._rngs[copy]
        return None if rng is None else draw_train_seed(rng)

    def _reset_copy(self, copy: int, seed: int | None, obs_buf: np.ndarray) -> None:
        options = self._options[self.row(copy, 0)] or None
        obs, infos = self.envs[copy].reset(seed=seed, options=options)
        now = time.perf_counter()
        for i, agent in enumerate(self._agents[copy]):
            r = self.row(copy, i)
            live = agent in obs
            self.active_mask[r] = live
            obs_buf[r] = obs[agent] if live else self._zero_obs()
            self.reset_infos[r] = dict(infos.get(agent, {}))
            self._returns[r] = 0.0
            self._lengths[r] = 0
            self._starts[r] = now
        for i in range(len(self._agents[copy]), self.max_agents):
            self.active_mask[self.row(copy, i)] = False

    def reset(self) -> np.ndarray:
        obs_buf = np.zeros((self.num_envs, *self._obs_shape), dtype=self._obs_dtype)
        for c in range(self.n_copies):
            self._reset_copy(c, self._copy_seeds[c], obs_buf)
        self._copy_seeds = [None] * self.n_copies  # seeds are used once, like SB3's VecEnvs
        self._reset_options()
        return obs_buf

    # ------------------------------------------------------------------ stepping
    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        if actions.shape[0] != self.num_envs:
            raise ValueError(
                f"ParallelVecEnv.step: got {actions.shape[0]} action rows, expected {self.num_envs}"
            )
        self._actions = actions
        self.acted_mask = self.active_mask.copy()  # rows live when these actions are taken

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("ParallelVecEnv.step_wait called before step_async")
        actions, self._actions = self._actions, None
        n = self.num_envs
        obs_buf = np.zeros((n, *self._obs_shape), dtype=self._obs_dtype)
        rewards = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        for c in range(self.n_copies):
            for i in range(len(self._agents[c]), self.max_agents):  # padding rows
                self._mark_inactive(self.row(c, i), dones, infos)
            self._step_copy(c, actions, obs_buf, rewards, dones, infos)
        return obs_buf, rewards, dones, infos

    def _step_copy(
        self,
        c: int,
        actions: np.ndarray,
        obs_buf: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        env = self.envs[c]
        names = self._agents[c]
        rows = [self.row(c, i) for i in range(len(names))]
        was_active = self.active_mask[rows].copy()
        act = {names[i]: actions[r] for i, r in enumerate(rows) if was_active[i]}
        if act:
            obs, rew, term, trunc, info = env.step(act)
        else:
            obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        now = time.perf_counter()
        for i, r in enumerate(rows):
            agent = names[i]
            if not was_active[i]:
                self._mark_inactive(r, dones, infos)
                continue
            if agent not in obs:
                raise ValueError(
                    f"ParallelVecEnv: live agent {agent!r} of copy {c} got no observation from "
                    "step(); an agent must be reported on the step it terminates"
                )
            rewards[r] = float(rew.get(agent, 0.0))
            self._returns[r] += rewards[r]
            self._lengths[r] += 1
            row_info = dict(info.get(agent, {}))
            terminated = bool(term.get(agent, False))
            truncated = bool(trunc.get(agent, False))
            if terminated or truncated:
                dones[r] = True
                self.active_mask[r] = False
                row_info["terminal_observation"] = np.asarray(obs[agent], dtype=self._obs_dtype)
                row_info["TimeLimit.truncated"] = truncated and not terminated
                row_info["episode"] = {
                    "r": float(self._returns[r]),
                    "l": int(self._lengths[r]),
                    "t": round(now - self._starts[r], 6),
                }
            else:
                obs_buf[r] = obs[agent]
            infos[r] = row_info
        if not env.agents:  # nobody left: reset the copy
            self._reset_copy(c, self._next_seed(c), obs_buf)

    def _mark_inactive(self, r: int, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
        dones[r] = True
        infos[r] = {"inactive": True, "terminal_observation": self._zero_obs()}

    # ------------------------------------------------------------------ VecEnv plumbing
    def close(self) -> None:
        for env in self.envs:
            env.close()

    def _distinct(self, copies: Iterable[int]) -> list[int]:
        return list(dict.fromkeys(copies))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        copies = self._copies_of(indices)
        values = {c: getattr(self.envs[c], attr_name) for c in self._distinct(copies)}
        return [values[c] for c in copies]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for c in self._distinct(self._copies_of(indices)):
            setattr(self.envs[c], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        copies = self._copies_of(indices)
        values = {
            c: getattr(self.envs[c], method_name)(*method_args, **method_kwargs)
            for c in self._distinct(copies)
        }
        return [values[c] for c in copies]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        def wrapped(env: Any) -> bool:
            while env is not None:
                if isinstance(env, wrapper_class):
                    return True
                env = getattr(env, "env", None)
            return False

        copies = self._copies_of(indices)
        values = {c: wrapped(self.envs[c]) for c in self._distinct(copies)}
        return [values[c] for c in copies]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]
