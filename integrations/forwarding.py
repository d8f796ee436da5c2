"""`Forwarding`: a PettingZoo ``ParallelEnv`` wrapper base that passes the env's spaces, global
state, rendering and closing through to ``self.env`` (the integrations' wrappers change only
what they are for: agents, observations, infos)."""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv


class Forwarding(ParallelEnv):
    """Forwards ``unwrapped``, ``state_space``, ``state``, the spaces, ``render`` and ``close``."""

    env: ParallelEnv

    @property
    def unwrapped(self) -> ParallelEnv:
        return self.env.unwrapped

    @property
    def state_space(self):
        return self.env.state_space

    def state(self) -> np.ndarray:
        return self.env.state()

    def observation_space(self, agent: str):
        return self.env.observation_space(agent)

    def action_space(self, agent: str):
        return self.env.action_space(agent)

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()
