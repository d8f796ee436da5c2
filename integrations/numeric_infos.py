"""`FixedInfoKeys`: a parallel-env wrapper whose infos have the same numeric keys every step.

`swarmzoo.envs.uav_swarm_v2` infos hold this step's events (ints) and, on the step the episode
ends, a nested ``episode_metrics`` dict. Tensor-based stacks (TorchRL's ``PettingZooWrapper``,
BenchMARL) build their info spec from the reset infos and need one flat, numeric set of keys on
every step. This wrapper flattens ``episode_metrics`` into ``episode_<name>`` keys present on every
step (0 until the final step; ``episode_time_to_find_s`` stays 0 when the target was never found,
see ``episode_target_found``) and adds ``episode_end`` (1 on the step the episode ends). Names come
from the env's own ``episode_metrics()``, so new metrics follow. The keys are fixed per agent:
the ground station ``gcs`` has no events (its infos are ``{}``), so its infos hold the
``episode_<name>`` keys and ``episode_end`` only. Everything else is forwarded.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from swarmzoo.integrations.forwarding import Forwarding


def _scalar_keys(metrics: dict[str, Any]) -> list[str]:
    return [k for k, v in metrics.items() if isinstance(v, (bool, int, float, np.number))]


class FixedInfoKeys(Forwarding):
    """Wrap a swarmzoo parallel env so every info holds the same flat numeric keys."""

    def __init__(self, env: ParallelEnv) -> None:
        if not isinstance(env, ParallelEnv) or not hasattr(env.unwrapped, "episode_metrics"):
            raise TypeError(
                f"FixedInfoKeys wraps a swarmzoo parallel env "
                f"(uav_swarm_v2.parallel_env), got {type(env).__name__}"
            )
        self.env = env
        self.possible_agents = list(env.possible_agents)
        self.metadata = env.metadata
        self.render_mode = env.render_mode
        self._metric_keys: list[str] | None = None

    # forwarding
    @property
    def agents(self) -> list[str]:
        return self.env.agents

    # the infos
    def _flat(self, info: dict[str, Any], ended: bool) -> dict[str, float]:
        ep = info.get("episode_metrics", {})
        out = {k: v for k, v in info.items() if k != "episode_metrics"}
        for k in self._metric_keys:
            out[f"episode_{k}"] = float(ep.get(k, 0.0))
        out["episode_end"] = 1 if ended else 0
        return out

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        if self._metric_keys is None:
            self._metric_keys = _scalar_keys(self.env.unwrapped.episode_metrics())
        return obs, {a: self._flat(i, False) for a, i in infos.items()}

    def step(self, actions: dict[str, Any]):
        obs, rew, term, trunc, infos = self.env.step(actions)
        ended = not self.env.agents
        return obs, rew, term, trunc, {a: self._flat(i, ended) for a, i in infos.items()}
