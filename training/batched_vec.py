"""An SB3 ``VecEnv`` whose rows are the drones of a batched `uav_swarm_v2.vector_env`.

``num_envs = B * n``: row ``b * n + i`` is drone ``uav_i`` of world ``b``; one shared policy
acts for all rows and the whole batch steps in one call of the batched core (no Python loop
over worlds). The row conventions are those of `swarmzoo.training.vec_adapter.ParallelVecEnv`
(documented there), so the same PPO code trains on either:

* a row whose drone terminates or is truncated reports ``done=True`` with
  ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` and ``info["episode"]``
  (its return, length and wall time, for SB3's ``ep_info_buffer``);
* from then on the row is **inactive** until its world resets: zero observation, actions
  ignored, reward 0, ``done=True`` every step, no ``episode`` entry;
* a world resets as soon as its episode ends (success, step limit, no live drone: the vector
  env's same-step autoreset), and every row of it starts a new episode.

**The ground station** is no row: the learner flies drones only. A vector env made with the
station (``station="party"``) is stepped without ``station_actions``, so its station sends
nothing; trainers that own their env (`swarmzoo.training.mappo`) make it with
``station="none"``.

``active_mask`` (rows whose current observation is real) and ``acted_mask`` (rows that were
live when the last actions were taken) let a masked algorithm (`swarmzoo.training.masked_ppo`)
keep inactive rows out of its loss.

Seeding: ``seed(s)`` makes the next ``reset()`` seed world ``b`` with ``s + b``; the worlds'
automatic resets continue their own generators, so a seeded run is reproducible.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

_NO_INFO: dict[str, Any] = {}


class BatchedVecEnv(VecEnv):
    """SB3 ``VecEnv`` over one `UavSwarmVectorEnv` (``autoreset_mode="same_step"``)."""

    def __init__(self, venv: Any) -> None:
        if getattr(venv, "autoreset_mode", None) != "same_step":
            raise ValueError("BatchedVecEnv: the vector env must use autoreset_mode='same_step'")
        self.venv = venv
        self.B, self.n = venv.num_envs, venv.n_agents
        super().__init__(self.B * self.n, venv.single_observation_space, venv.single_action_space)
        rows = self.num_envs
        self.active_mask = np.zeros(rows, dtype=bool)
        self.acted_mask = np.zeros(rows, dtype=bool)
        self._returns = np.zeros(rows)
        self._lengths = np.zeros(rows, dtype=np.int64)
        self._starts = np.zeros(rows)
        self._seed: int | None = None
        self._actions: np.ndarray | None = None
        self.last_info: dict[str, Any] = {}  # the vector env's infos of the last step

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = None if seed is None else int(seed)
        return [None if seed is None else int(seed) + r // self.n for r in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        seed, self._seed = self._seed, None
        obs, _ = self.venv.reset(seed=seed)
        self.active_mask[:] = self.venv.active.reshape(-1)
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._starts[:] = time.perf_counter()
        self._reset_options()
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        if actions.shape[0] != self.num_envs:
            raise ValueError(
                f"BatchedVecEnv.step: got {actions.shape[0]} action rows, expected {self.num_envs}"
            )
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("BatchedVecEnv.step_wait called before step_async")
        actions, self._actions = self._actions, None
        was = self.active_mask.copy()
        self.acted_mask = was
        obs, rew, term, trunc, info = self.venv.step(
            actions.reshape(self.B, self.n, -1).astype(np.float64)
        )
        self.last_info = info
        obs = obs.reshape(self.num_envs, -1)
        rew = rew.reshape(-1)
        term, trunc = term.reshape(-1), trunc.reshape(-1)
        ended_rows = term | trunc
        rewards = np.where(was, rew, 0.0).astype(np.float32)
        self._returns += rewards
        self._lengths += was
        dones = ended_rows | ~was
        now = time.perf_counter()
        infos: list[dict[str, Any]] = [_NO_INFO] * self.num_envs
        world_ended = np.repeat(info["ended"], self.n)
        final = info.get("final_obs")
        for r in np.flatnonzero(ended_rows).tolist():
            last = final[r // self.n, r % self.n] if world_ended[r] else obs[r]
            infos[r] = {
                "terminal_observation": np.array(last),
                "TimeLimit.truncated": bool(trunc[r] and not term[r]),
                "episode": {
                    "r": float(self._returns[r]),
                    "l": int(self._lengths[r]),
                    "t": round(now - self._starts[r], 6),
                },
            }
        # Rows that start a new episode: the ones of reset worlds; the rest stay as they are.
        new = world_ended
        self._returns[ended_rows | new] = 0.0
        self._lengths[ended_rows | new] = 0
        self._starts[new] = now
        self.active_mask[:] = self.venv.active.reshape(-1)
        obs = np.where(self.active_mask[:, None], obs, 0.0).astype(obs.dtype)
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        out = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [out] * len(list(self._get_indices(indices)))

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
