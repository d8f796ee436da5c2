"""RLlib: the swarmzoo env as RLlib's ``ParallelPettingZooEnv`` (a ``MultiAgentEnv``).

`SwarmzooRllibEnv` is RLlib's own PettingZoo wrapper with one fix: RLlib's wrapper ends the
episode (``__all__``) only when every agent of the step is terminated, or every one truncated;
a drone crashing on the step the others hit the step limit would leave neither set and RLlib
would step a finished env. Here ``__all__`` follows the env: the episode is over when
``env.agents`` is empty (truncated if any agent was truncated, else terminated). ``env_config``
is ``{"scenario": id_or_yaml, **overrides}`` (the env's keyword arguments).

**Drones only.** The agents are the drones, all mapped to one shared policy
(`swarmzoo.integrations.rllib_train`) whose actor is exported as a team of per-drone policies
(`swarmzoo.baselines.exported_actor`). The ground station ``gcs`` is not an RLlib agent (its
spaces differ from the drones'): it is hidden (`swarmzoo.integrations.parties.DronesOnly`); a
mute one (``comm_dim=0``, no packets: the shipped scenarios) has nothing to do, one that talks
sends the all-zero action every step, exactly what the exported team's station does in
evaluation (it has no station policy). With ``comm_dim=K`` each drone acts ``4 + K`` values
and hears its teammates and the station; ``station="none"`` removes the station from the env.
"""

from __future__ import annotations

from typing import Any

from swarmzoo.integrations._deps import require

ENV_NAME = "swarmzoo_uav_swarm_v2"


def make_env(env_config: dict[str, Any] | None = None):
    """An RLlib ``MultiAgentEnv`` of ``uav_swarm_v2.parallel_env(**env_config)``."""
    require("ray.rllib", "rllib")
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from swarmzoo.envs import uav_swarm_v2
    from swarmzoo.integrations.parties import drones_only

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
    par = uav_swarm_v2.parallel_env(scenario, **cfg)
    return SwarmzooRllibEnv(drones_only(par, "the RLlib adapter"))


def register() -> str:
    """Register `make_env` with Ray's tune registry under `ENV_NAME`; returns the name."""
    require("ray.rllib", "rllib")
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return ENV_NAME
