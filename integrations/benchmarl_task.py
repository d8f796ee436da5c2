"""BenchMARL: `SwarmzooTask`, a task added the way BenchMARL documents (a `Task` enum whose
members build through a `TaskClass`).

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from swarmzoo.integrations.benchmarl_task import SwarmzooTask

    task = SwarmzooTask.FIND_TARGET_9X10.get_task(config={"max_steps": 300})  # env overrides
    mlp = MlpConfig.get_from_yaml()
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=mlp,
               critic_model_config=mlp, seed=0, config=ExperimentConfig.get_from_yaml()).run()

Members: one per registered scenario id (upper-case, e.g. ``EXPLORE_20X30``); ``config`` is the
env's keyword overrides (unknown keys raise the env's ValueError naming the field), plus
``scenario`` to point a member at a YAML path and ``batched``. ``batched: true`` (the default)
builds `swarmzoo.integrations.torchrl_native.SwarmzooVecEnv`, BenchMARL's ``n_envs_per_worker``
worlds in one batched env (as BenchMARL's VMAS tasks); ``batched: false`` builds
`swarmzoo.integrations.torchrl_env.pettingzoo_env` (TorchRL's ``PettingZooWrapper``), which
BenchMARL copies into a ``SerialEnv``/``ParallelEnv``. Both: a ``uav`` group of the drones,
``mask`` for dead drones, the episode ends when every drone is done, global ``state`` for
MAPPO's / MASAC's centralised critic. Actions are continuous only (MAPPO, IPPO, MASAC,
MADDPG, ISAC...; not QMIX/VDN/IQL, which need discrete actions); a drone's action is its move
command then its ``comm_dim`` comm floats.

**The ground station** (``gcs``): with ``comm_dim > 0`` (or ``packets``) it has an action to
learn and is its own group ``gcs`` of one agent beside ``uav`` (``group_map == {"uav": [...],
"gcs": ["gcs"]}``), so BenchMARL trains a policy (and critic) for it as for any group: it
observes its clock and the comm vectors delivered to it, broadcasts its own to every drone,
and earns the team reward term. A mute station (``comm_dim=0``, no packets: the shipped
scenarios) makes no decision and is left out (``group_map == {"uav": [...]}``). To train the
drones alone with ``comm_dim > 0``, hide the station with the scenario option
``config={"comm_dim": 8, "station": "none"}`` (the drones then talk among themselves only).
Logged extras (`log_info`): success rate, drones lost and coverage of the episodes that ended in
the batch, under ``collection/info/``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from swarmzoo.integrations._deps import require

require("benchmarl", "benchmarl")

import torch
from benchmarl.environments.common import Task
from benchmarl.environments.pettingzoo.common import PettingZooClass
from swarmzoo.envs import list_scenarios, uav_swarm_v2
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs import EnvBase


class SwarmzooClass(PettingZooClass):
    """The `TaskClass` of swarmzoo scenarios (specs as BenchMARL's PettingZoo tasks)."""

    def _scenario_and_overrides(self) -> tuple[str, bool, dict[str, Any]]:
        cfg = dict(copy.deepcopy(self.config))
        scenario = cfg.pop("scenario", None) or self.name.lower()
        batched = cfg.pop("batched", True)
        if not isinstance(batched, bool):
            raise ValueError(f"batched: must be true or false, got {batched!r}")  # noqa: TRY004
        return scenario, batched, cfg

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        if not continuous_actions:
            raise ValueError(
                "swarmzoo tasks have continuous actions only (velocity commands); "
                "use an algorithm with continuous actions (MAPPO, IPPO, MASAC, ...)"
            )
        scenario, batched, overrides = self._scenario_and_overrides()
        uav_swarm_v2.parallel_env(scenario, **overrides)  # bad config: ValueError here, not later
        if batched:
            from swarmzoo.integrations.torchrl_native import SwarmzooVecEnv

            return lambda: SwarmzooVecEnv(
                scenario, num_envs=num_envs, seed=seed, device=device, **overrides
            )
        from swarmzoo.integrations.torchrl_env import pettingzoo_env

        return lambda: pettingzoo_env(
            scenario, seed=seed, device=device, render_mode="rgb_array", **overrides
        )

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_state(self) -> bool:
        return True

    def has_render(self, env: EnvBase) -> bool:
        return not self._scenario_and_overrides()[1]

    def max_steps(self, env: EnvBase) -> int:
        base = getattr(env, "base_env", env)
        venv = getattr(base, "venv", None)
        if venv is not None:  # SwarmzooVecEnv
            return int(venv.config.max_steps)
        return int(base.unwrapped.config.max_steps)  # PettingZooWrapper -> UavSwarmEnv

    # Specs: BenchMARL wants them without the env's batch dimensions (a batched env has [B]).
    @staticmethod
    def _obs(env: EnvBase) -> Composite:
        return env.full_observation_spec_unbatched.clone()

    def _only(self, env: EnvBase, key: str) -> Composite:
        spec = self._obs(env)
        for group in self.group_map(env):
            for k in list(spec[group].keys()):
                if k != key:
                    del spec[group][k]
        if "state" in spec:
            del spec["state"]
        return spec

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._only(env, "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return self._only(env, "info")

    def state_spec(self, env: EnvBase) -> Composite | None:
        spec = self._obs(env)
        return Composite({"state": spec["state"]}) if "state" in spec else None

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None  # continuous actions: no action masks

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched.clone()

    @staticmethod
    def log_info(batch: TensorDictBase) -> dict[str, float]:
        done = batch.get(("next", "done")).squeeze(-1)
        if not bool(done.any()):
            return {}
        info = batch.get(("next", "uav", "info"), None)
        if info is None or "episode_success" not in info:
            return {}
        out = {}
        for key, name in (
            ("episode_success", "success_rate"),
            ("episode_drones_lost", "drones_lost"),
            ("episode_coverage", "coverage"),
        ):
            # Drones dead before the end carry zeros; the live ones carry the team metric.
            v = info.get(key).amax(dim=-1)[done]
            out[f"collection/info/{name}"] = float(v.to(torch.float32).mean())
        return out

    @staticmethod
    def env_name() -> str:
        return "swarmzoo"


def _members() -> dict[str, None]:
    return {sid.upper(): None for sid in list_scenarios() if sid.isidentifier()}


class _SwarmzooTaskBase(Task):
    @staticmethod
    def associated_class():
        return SwarmzooClass

    def get_from_yaml(self, path: str | None = None):
        """No BenchMARL yaml ships for swarmzoo: ``path`` loads one, else the scenario's own
        defaults (config ``{}``)."""
        if path is None:
            return self.get_task(config={})
        from benchmarl.utils import _read_yaml_config

        return self.get_task(config=_read_yaml_config(path))


SwarmzooTask = _SwarmzooTaskBase("SwarmzooTask", _members())
SwarmzooTask.__doc__ = "BenchMARL tasks: one member per registered swarmzoo scenario id."
