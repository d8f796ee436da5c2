"""RLlib: the swarmzoo env as RLlib's ``ParallelPettingZooEnv`` (a ``MultiAgentEnv``).

`SwarmzooRllibEnv` is RLlib's own PettingZoo wrapper with one fix: RLlib's wrapper ends the
episode (``__all__``) only when every agent of the step is terminated, or every one truncated;
a drone crashing on the step the others hit the step limit would leave neither set and RLlib
would step a finished env. Here ``__all__`` follows the env: the episode is over when
``env.agents`` is empty (truncated if any agent was truncated, else terminated). ``env_config``
is ``{"scenario": id_or_yaml, **overrides}`` (the env's keyword arguments).
"""

from __future__ import annotations

from typing import Any

from swarmzoo.integrations._deps import require

ENV_NAME = "swarmzoo_uav_swarm_v1"


def make_env(env_config: dict[str, Any] | None = None):
    """An RLlib ``MultiAgentEnv`` of ``uav_swarm_v1.parallel_env(**env_config)``."""
    require("ray.rllib", "rllib")
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from swarmzoo.envs import uav_swarm_v1

    class SwarmzooRllibEnv(ParallelPettingZooEnv):
        def step(self, action_dict):
            obs, rew, term, trunc, infos = self.par_env.step(action_dict)
            ended = not self.par_env.agents
            any_trunc = any(trunc.values())
            term["__all__"] = ended and not any_trunc
            trunc["__all__"] = ended and any_trunc
            return obs, rew, term, trunc, infos

    cfg = dict(env_config or {})
    scenario = cfg.pop("scenario", "find_target_9x10")
    return SwarmzooRllibEnv(uav_swarm_v1.parallel_env(scenario, **cfg))


def register() -> str:
    """Register `make_env` with Ray's tune registry under `ENV_NAME`; returns the name."""
    require("ray.rllib", "rllib")
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return ENV_NAME
