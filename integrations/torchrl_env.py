"""TorchRL: `pettingzoo_env`, the documented way to get a TorchRL env of a swarmzoo scenario.

    from swarmzoo.integrations.torchrl_env import pettingzoo_env
    env = pettingzoo_env("find_target_9x10", seed=0)          # a torchrl PettingZooWrapper
    td = env.rollout(500, break_when_any_done=False)          # resets worlds whose episode ended
    td["uav", "mask"]                                         # False for drones that crashed

It is TorchRL's own ``PettingZooWrapper`` over ``uav_swarm_v2.parallel_env(scenario,
**overrides)`` with the arguments this env needs:

- ``use_mask=True``: drones die (crash, fault) and leave ``env.agents``; TorchRL refuses that
  without a mask. ``("uav", "mask")`` is False for a drone from the step it died on.
- ``done_on_any=False``: the top-level ``done`` is the world's episode end (every drone done),
  not the first death (TorchRL's default for parallel envs would reset the swarm there).
- ``return_state=True``: the global ``state`` for a centralised critic (MAPPO).
- infos through `FixedInfoKeys`: TorchRL builds its info spec from the reset infos, so the final
  step's nested ``episode_metrics`` becomes flat ``episode_<name>`` keys present every step
  (``("uav", "info", "episode_success")`` etc.) plus ``episode_end``.

Groups (TorchRL's default grouping of ``<name>_<i>`` names): every drone in ``"uav"``; the
ground station, when it talks (``comm_dim > 0`` or ``packets``: a non-empty action), in its own
group ``"gcs"`` of one agent: ``("gcs", "observation")`` (its clock and what the channel
delivered, `swarmzoo.envs.observation_layout.StationLayout`), ``("gcs", "action")`` (its
``comm`` vector / outbox, which the policy must fill like the drones' actions), its reward (the
team term), ``mask`` (True until the episode ends: it never dies) and ``info`` (the
``episode_<name>`` keys). A mute station (the default scenarios: ``comm_dim=0``, no packets)
makes no decision and is hidden (`swarmzoo.integrations.parties.DronesOnly`): the groups are
``"uav"`` alone. ``station="none"`` removes the station from the env itself. A
drone's action is its move command then its ``comm`` vector (``comm_dim`` floats in [-1, 1]:
``(4 + comm_dim,)``). Actions are continuous, so ``categorical_actions`` does not apply.
"""

from __future__ import annotations

from typing import Any

from swarmzoo.integrations._deps import require
from swarmzoo.integrations.numeric_infos import FixedInfoKeys
from swarmzoo.integrations.parties import DronesOnly, has_station, station_talks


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
    """A TorchRL ``PettingZooWrapper`` over ``uav_swarm_v2.parallel_env(scenario, **overrides)``.

    ``seed`` seeds the first reset (TorchRL seeds later resets from the env's generator);
    ``overrides`` are the env's keyword arguments (``max_steps=200, collision_mode="penalty"``...;
    unknown keys raise the env's ValueError).
    """
    require("torchrl", "torchrl")
    from swarmzoo.envs import uav_swarm_v2
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ValueError(f"pettingzoo_env: seed must be an int >= 0 or None, got {seed!r}")
    par = uav_swarm_v2.parallel_env(scenario, render_mode=render_mode, **overrides)
    if has_station(par) and not station_talks(par):
        par = DronesOnly(par, "pettingzoo_env")
    par = FixedInfoKeys(par)
    kw = wrapper_kwargs()
    kw["return_state"] = bool(return_state)
    return PettingZooWrapper(par, seed=seed, device=device, **kw)
