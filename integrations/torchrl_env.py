"""TorchRL: `pettingzoo_env`, the documented way to get a TorchRL env of a swarmzoo scenario.

    from swarmzoo.integrations.torchrl_env import pettingzoo_env
    env = pettingzoo_env("find_target_9x10", seed=0)          # a torchrl PettingZooWrapper
    td = env.rollout(500, break_when_any_done=False)          # resets worlds whose episode ended
    td["uav", "mask"]                                         # False for drones that crashed

It is TorchRL's own ``PettingZooWrapper`` over ``uav_swarm_v1.parallel_env(scenario,
**overrides)`` with the arguments this env needs:

- ``use_mask=True``: drones die (crash, fault) and leave ``env.agents``; TorchRL refuses that
  without a mask. ``("uav", "mask")`` is False for a drone from the step it died on.
- ``done_on_any=False``: the top-level ``done`` is the world's episode end (every drone done),
  not the first death (TorchRL's default for parallel envs would reset the swarm there).
- ``return_state=True``: the global ``state`` for a centralised critic (MAPPO).
- infos through `FixedInfoKeys`: TorchRL builds its info spec from the reset infos, so the final
  step's nested ``episode_metrics`` becomes flat ``episode_<name>`` keys present every step
  (``("uav", "info", "episode_success")`` etc.) plus ``episode_end``.

All drones form one group, ``"uav"`` (TorchRL's default grouping of ``uav_<i>`` names).
Actions are continuous (``Box(-1, 1)``), so ``categorical_actions`` does not apply.
"""

from __future__ import annotations

from typing import Any

from swarmzoo.integrations._deps import require
from swarmzoo.integrations.numeric_infos import FixedInfoKeys


def wrapper_kwargs() -> dict[str, Any]:
    """The ``PettingZooWrapper`` arguments swarmzoo needs (see the module docstring)."""
    return {
        "use_mask": True,
        "done_on_any": False,
        "return_state": True,
        "categorical_actions": True,
    }


def pettingzoo_env(
    scenario: Any = "find_target_9x10",
    *,
    seed: int | None = None,
    device: str = "cpu",
    render_mode: str | None = None,
    return_state: bool = True,
    **overrides: Any,
):
    """A TorchRL ``PettingZooWrapper`` over ``uav_swarm_v1.parallel_env(scenario, **overrides)``.

    ``seed`` seeds the first reset (TorchRL seeds later resets from the env's generator);
    ``overrides`` are the env's keyword arguments (``max_steps=200, collision_mode="penalty"``...;
    unknown keys raise the env's ValueError).
    """
    require("torchrl", "torchrl")
    from swarmzoo.envs import uav_swarm_v1
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ValueError(f"pettingzoo_env: seed must be an int >= 0 or None, got {seed!r}")
    par = FixedInfoKeys(uav_swarm_v1.parallel_env(scenario, render_mode=render_mode, **overrides))
    kw = wrapper_kwargs()
    kw["return_state"] = bool(return_state)
    return PettingZooWrapper(par, seed=seed, device=device, **kw)
