"""`death_padded`: a fixed set of agents until the world's episode ends (SuperSuit, SB3).

SuperSuit's ``pettingzoo_env_to_vec_env_v1`` makes every possible agent a row of a vector env
and refuses agents that leave mid-episode; its ``black_death_v3`` pads dead agents but marks
them neither terminated nor truncated, so the vector env never sees the episode end (it ends
only when every row is done) and steps a finished env.

    import supersuit as ss
    from swarmzoo.envs import uav_swarm_v2
    from swarmzoo.integrations.death_padding import death_padded

    env = death_padded(uav_swarm_v2.parallel_env("find_target_9x10"))
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 4, base_class="stable_baselines3")   # 4 worlds x 2 drones

Semantics, per world: ``env.agents`` is every possible agent until the episode ends, then empty.
A drone that crashes or fails gets its real last observation and reward (e.g. the -5 crash
penalty) and its ``crashed``/``failed`` info event on the step it dies, with ``terminated=False``
(a done row would make SB3 count an episode and restart the row while the world runs on); from
then on it is padded:
zero observation, reward 0, ``terminated=False, truncated=False``, actions ignored. On the step
the world's episode ends every drone reports it: the env's ``terminated``/``truncated`` for the
drones alive then, ``terminated=True`` for the dead ones. Every info holds ``active`` (1 live,
0 padded); the final step's infos also hold the env's ``episode_metrics``. ``state()``, spaces,
``render()`` and ``unwrapped`` are forwarded.

**Drones only.** SuperSuit makes every agent a row of one vector env, so every agent needs the
same spaces (and SB3 trains one policy over the rows): the ground station ``gcs`` cannot be a
row. It is hidden (`swarmzoo.integrations.parties.DronesOnly`): a mute station (``comm_dim=0``,
no packets: the shipped scenarios) has nothing to do; one that talks sends the all-zero action
every step (a zero comm vector, no packet), as a team without a station policy does in
evaluation. With ``comm_dim=K`` each drone's row acts ``4 + K`` values and sees the comm vectors
of its teammates and of the station; ``station="none"`` removes the station from the env.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from swarmzoo.integrations.forwarding import Forwarding
from swarmzoo.integrations.parties import drones_only


class DeathPadded(Forwarding):
    """See the module docstring; build it with `death_padded`."""

    def __init__(self, env: ParallelEnv) -> None:
        if not isinstance(env, ParallelEnv):
            raise TypeError(
                f"death_padded wraps a PettingZoo ParallelEnv (e.g. "
                f"uav_swarm_v2.parallel_env(...)), got {type(env).__name__}"
            )
        self.env = env = drones_only(env, "death_padded")
        self.possible_agents = list(env.possible_agents)
        self.metadata = env.metadata
        self.render_mode = env.render_mode
        self.agents: list[str] = []
        self._dead: set[str] = set()
        self._zero: dict[str, np.ndarray] = {}

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        self._dead = set()
        infos = {a: dict(infos.get(a, {}), active=1) for a in self.possible_agents}
        return dict(obs), infos

    def _zero_obs(self, agent: str) -> np.ndarray:
        z = self._zero.get(agent)
        if z is None:
            sp = self.env.observation_space(agent)
            z = self._zero[agent] = np.zeros(sp.shape, dtype=sp.dtype)
        return z

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("death_padded: step() called after the episode ended; call reset()")
        if not isinstance(actions, dict):
            raise TypeError(
                f"actions: must be a dict {{agent: action}}, got {type(actions).__name__}"
            )
        live = self.env.agents
        obs, rew, term, trunc, infos = self.env.step({a: actions[a] for a in live if a in actions})
        ended = not self.env.agents
        O, R, T, U, I = {}, {}, {}, {}, {}
        for a in self.possible_agents:
            if a in obs and a not in self._dead:
                O[a], R[a] = obs[a], float(rew[a])
                I[a] = dict(infos.get(a, {}), active=1)
                died = (term[a] or trunc[a]) and not ended
                T[a] = bool(term[a]) if ended else False
                U[a] = bool(trunc[a]) if ended else False
                if died:
                    self._dead.add(a)
            else:
                O[a], R[a] = self._zero_obs(a), 0.0
                I[a] = {"active": 0}
                T[a], U[a] = ended, False
        if ended:
            self.agents = []
        return O, R, T, U, I


def death_padded(env: ParallelEnv) -> DeathPadded:
    """``env`` with dead drones padded until the world's episode ends (see the module doc)."""
    return DeathPadded(env)
