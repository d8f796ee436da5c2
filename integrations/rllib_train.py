"""RLlib: multi-agent PPO (the new API stack: RLModule, Learner, EnvRunner) with one policy
shared by every drone, on a local Ray or any Ray cluster by address.

    from swarmzoo.integrations.rllib_train import RllibRun, train
    run = train(RllibRun(scenario="find_target_9x10", iterations=5, env_runners=2), ray="local")
    run.export("rllib_ppo.npz")        # a registry policy (swarmzoo.baselines.exported_actor)

Scaling out: ``env_runners`` sampling actors spread over the Ray cluster (each steps its own env
copies); ``ray="auto"`` joins a running cluster (``ray start --head`` on one node, ``ray start
--address=HEAD:6379`` on the others), an address ``"HOST:6379"`` or ``"ray://HOST:10001"``
joins that one, ``"local"`` starts a light local Ray (no dashboard, ``num_cpus`` CPUs). The
learner runs in the driver by default (``num_learners=0``); more learners need
``.learners(num_learners=K)`` on the config from `build_config`. Env seeds come from the
training seed range (`swarmzoo.envs.seeding.TRAIN_SEEDS`): RLlib seeds runner ``i`` with
``seed + i``. The agents are the drones only (the ground station is hidden and sends zeros;
see `swarmzoo.integrations.rllib_env`); with ``comm_dim=K`` the shared policy's action is the
move command and the ``K`` comm floats, and the export's team asks for ``comm_dim=K``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

from swarmzoo.envs.seeding import TRAIN_SEEDS
from swarmzoo.integrations._deps import require

POLICY_ID = "shared"


@dataclasses.dataclass(frozen=True)
class RllibRun:
    """What to train (validated at construction; bad values raise ValueError naming the field)."""

    scenario: str = "find_target_9x10"
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    iterations: int = 10
    env_runners: int = 1
    envs_per_runner: int = 1
    train_batch_size: int = 4000  # env steps per iteration
    minibatch_size: int = 500
    num_epochs: int = 4
    lr: float = 3e-4
    hidden: tuple[int, ...] = (64, 64)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in (
            "iterations",
            "envs_per_runner",
            "train_batch_size",
            "minibatch_size",
            "num_epochs",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name}: must be an int >= 1, got {v!r}")
        if (
            isinstance(self.env_runners, bool)
            or not isinstance(self.env_runners, int)
            or self.env_runners < 0
        ):
            raise ValueError(f"env_runners: must be an int >= 0, got {self.env_runners!r}")
        if self.minibatch_size > self.train_batch_size:
            raise ValueError(
                f"minibatch_size: {self.minibatch_size} exceeds train_batch_size "
                f"{self.train_batch_size}"
            )
        if not (isinstance(self.lr, float) and 0 < self.lr < 1):
            raise ValueError(f"lr: must be a float in (0, 1), got {self.lr!r}")
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden
        ):
            raise ValueError(
                f"hidden: must be a non-empty tuple of positive ints, got {self.hidden!r}"
            )
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not 0 <= self.seed < len(TRAIN_SEEDS) - 1000
        ):
            raise ValueError(
                f"seed: must be an int in [0, {len(TRAIN_SEEDS) - 1000}), got {self.seed!r}"
            )
        from swarmzoo.envs import uav_swarm_v2

        uav_swarm_v2.parallel_env(self.scenario, **self.overrides)  # the env's own ValueErrors

    @property
    def env_config(self) -> dict[str, Any]:
        return {"scenario": self.scenario, **self.overrides}


def init_ray(ray: str = "local", num_cpus: int = 2) -> None:
    """Connect to Ray: ``"local"`` (a light local instance), ``"auto"`` or an address."""
    if not isinstance(ray, str) or not ray:
        raise ValueError(f"ray: must be 'local', 'auto' or an address, got {ray!r}")
    rl = require("ray", "rllib")
    if rl.is_initialized():
        return
    if ray == "local":
        rl.init(
            num_cpus=num_cpus, include_dashboard=False, log_to_driver=False, configure_logging=False
        )
    else:
        rl.init(address=ray, log_to_driver=False)


def build_config(run: RllibRun):
    """The ``PPOConfig`` of ``run`` (new API stack, one shared policy)."""
    require("ray.rllib", "rllib")
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from swarmzoo.integrations.rllib_env import register

    return (
        PPOConfig()
        .api_stack(enable_rl_module_and_learner=True, enable_env_runner_and_connector_v2=True)
        .environment(register(), env_config=run.env_config)
        .framework("torch")
        .env_runners(
            num_env_runners=run.env_runners,
            num_envs_per_env_runner=run.envs_per_runner,
            num_cpus_per_env_runner=1,
            rollout_fragment_length="auto",
        )
        .multi_agent(
            policies={POLICY_ID}, policy_mapping_fn=lambda agent_id, episode, **kw: POLICY_ID
        )
        .rl_module(
            model_config=DefaultModelConfig(
                fcnet_hiddens=list(run.hidden), fcnet_activation="tanh", vf_share_layers=False
            )
        )
        .training(
            train_batch_size_per_learner=run.train_batch_size,
            minibatch_size=run.minibatch_size,
            num_epochs=run.num_epochs,
            lr=run.lr,
        )
        .debugging(seed=TRAIN_SEEDS.start + run.seed, log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=10)
    )


@dataclasses.dataclass
class RllibResult:
    """A trained algorithm and what it did."""

    algo: Any
    run: RllibRun
    history: list[dict[str, float]]  # per iteration: env_steps, agent_steps, time_s, return

    @property
    def env_steps_per_s(self) -> float:
        """Sampled env steps per second of wall time over all iterations but the first
        (which includes the runners' start-up); all of them if there is only one."""
        h = self.history[1:] or self.history
        return sum(x["env_steps"] for x in h) / max(sum(x["time_s"] for x in h), 1e-9)

    def module(self):
        """The shared policy's RLModule: the learner's (the trained weights) when it runs in
        this process, else the local env runner's copy."""
        learner = getattr(getattr(self.algo, "learner_group", None), "_learner", None)
        if learner is not None:
            return learner.module[POLICY_ID]
        return self.algo.get_module(POLICY_ID)

    def export(self, path: str | Path) -> Path:
        """Write the shared policy for the registry (`swarmzoo.baselines.exported_actor`)."""
        from swarmzoo.integrations.rllib_export import export_module

        return export_module(
            self.module(), path, scenario=self.run.scenario, overrides=self.run.overrides
        )

    def stop(self) -> None:
        self.algo.stop()


def _get(d: dict, *keys: str, default: float = float("nan")) -> float:
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    try:
        return float(d)
    except (TypeError, ValueError):
        return default


def train(run: RllibRun, ray: str = "local", num_cpus: int = 2, log: Any = None) -> RllibResult:
    """Build the algorithm on Ray and train ``run.iterations`` iterations."""
    init_ray(ray, num_cpus)
    algo = build_config(run).build_algo()
    history = []
    prev_env = prev_agent = 0.0
    for it in range(run.iterations):
        t0 = time.perf_counter()
        res = algo.train()
        dt = time.perf_counter() - t0
        env_total = _get(res, "env_runners", "num_env_steps_sampled_lifetime")
        agent_total = _get(
            res, "env_runners", "num_agent_steps_sampled_lifetime", POLICY_ID, default=float("nan")
        )
        if math.isnan(agent_total):  # a dict per agent id in this Ray version
            a = res.get("env_runners", {}).get("num_agent_steps_sampled_lifetime", {})
            agent_total = float(sum(a.values())) if isinstance(a, dict) else float("nan")
        row = {
            "iteration": it + 1,
            "env_steps": env_total - prev_env,
            "agent_steps": agent_total - prev_agent,
            "time_s": dt,
            "episode_return_mean": _get(res, "env_runners", "episode_return_mean"),
            "episodes": _get(res, "env_runners", "num_episodes_lifetime", default=0.0),
        }
        prev_env, prev_agent = env_total, agent_total
        history.append(row)
        if log is not None:
            log(row)
    return RllibResult(algo, run, history)
