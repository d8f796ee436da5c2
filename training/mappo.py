"""MAPPO on the batched core: the end-to-end policy ``mappo_e2e`` (``swarmzoo-train mappo_explore``
/ ``mappo_find_target``).

One shared actor flies every drone of a mission from its own observation
(`swarmzoo.baselines.e2e_features`: onboard sensors, the clock and its home point); no GMP, no
AMP, no messages. The learner flies drones only, so the worlds are made with ``station="none"``
(unless the section's ``overrides`` set ``station``) and without ``comm_dim`` or ``packets``: the
drones' observations are those of an evaluation episode of ``mappo_e2e``, whose station is
silent. A centralised critic sees, at training time only, the global state of the
drone's world (``state()``: every pose and flight state, coverage, target) plus the drone's
index, as in MAPPO (Yu et al., 2022, the "agent-specific global state" variant). The rewards
are the env's own (`swarmzoo.envs.rewards`), with the weights of the YAML section.

* `CriticInputVecEnv`: a `BatchedVecEnv` (rows = drones of ``B`` worlds of
  ``uav_swarm_v2.vector_env``, one batched step) whose row is ``[actor features | state /
  scale | one-hot drone index]``; the terminal observation of a row whose world ended carries
  that episode's final state. It keeps the team metrics of every finished episode (the
  vector env's ``final_metrics``) for the learning curve.
* `CentralCriticPolicy`: SB3's ``ActorCriticPolicy`` whose actor reads the first
  ``actor_dim`` features of a row and whose critic reads the whole row. State-dict names are
  SB3's ``MlpPolicy`` ones, so `swarmzoo.baselines.learned_actor.TorchActor` runs the actor
  from the checkpoint without SB3 or this module.
* Training is `swarmzoo.training.masked_ppo.MaskedPPO` (algo ``mappo``): drones that crashed
  or landed-and-were-judged stay out of the loss until their world resets.
* `make_callbacks`: per rollout, the finished episodes' success rate, mission time (successful
  episodes), coverage and collisions go to ``progress.csv`` / TensorBoard as ``mission/...``:
  the learning curve (`swarmzoo.eval.plots.plot_learning_curve`).

Seeding: ``seed`` gives world ``b`` the training seed ``10_000 + 1_000 * seed + b`` (training
range, `swarmzoo.envs.seeding`); automatic resets continue each world's generator.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from swarmzoo.baselines.e2e_features import e2e_features, n_e2e_features
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.seeding import TRAIN_SEEDS
from swarmzoo.training.batched_vec import BatchedVecEnv
from torch import nn

#: runs.py copies the run's progress.csv (the learning curve) beside a shipped checkpoint.
SHIP_PROGRESS = True
#: Team metrics of finished episodes logged per rollout (``mission/<name>``).
CURVE_METRICS = ("success", "time_s", "coverage", "target_found", "collisions", "drones_lost")


class CriticInputVecEnv(BatchedVecEnv):
    """Rows ``[actor features | state / scale | one-hot index]`` (see the module docstring)."""

    def __init__(self, venv: Any) -> None:
        super().__init__(venv)
        lay = venv.obs_layout
        self.layout = lay
        self.actor_dim = n_e2e_features(lay)
        sp = venv.state_space
        scale = np.maximum(np.abs(sp.low), np.abs(sp.high)).astype(np.float64)
        self._state_scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        self.row_dim = self.actor_dim + venv.state_dim + self.n
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.row_dim,), np.float32)
        self._onehot = np.tile(np.eye(self.n, dtype=np.float32), (self.B, 1))
        self._home = np.zeros((self.B * self.n, 2))
        self._brief = None
        self.finished: list[dict[str, float]] = []

    def _refresh(self, worlds: Any) -> None:
        for b in np.asarray(worlds, dtype=int).tolist():
            br = self.venv.brief(b)
            if self._brief is not None and tuple(br.zone_size) != tuple(self._brief.zone_size):
                raise ValueError(
                    "CriticInputVecEnv: every world of a batch must have the same zone size "
                    f"(world {b}: {br.zone_size}, world 0: {self._brief.zone_size})"
                )
            self._brief = self._brief or br
            self._home[b * self.n : (b + 1) * self.n] = br.takeoff_points

    def _rows(self, obs: np.ndarray, state: np.ndarray, rows: Any = slice(None)) -> np.ndarray:
        """Rows for ``obs`` ``(R, obs_dim)`` with per-row world ``state`` ``(R, state_dim)``."""
        act = e2e_features(obs, self._home[rows], self._brief, self.layout)
        return np.concatenate(
            (act, (state / self._state_scale).astype(np.float32), self._onehot[rows]), axis=1
        )

    def _world_state(self, state: np.ndarray) -> np.ndarray:
        return np.repeat(state, self.n, axis=0)

    def reset(self) -> np.ndarray:
        raw = super().reset()
        self._brief = None
        self._refresh(range(self.B))
        out = self._rows(raw, self._world_state(self.venv.state()))
        return np.where(self.active_mask[:, None], out, 0.0).astype(np.float32)

    def step_wait(self):
        raw, rew, done, infos = super().step_wait()
        info = self.last_info
        ended = np.asarray(info["ended"])
        state_now = self.venv.state()
        final_state = info.get("final_state")
        for r, inf in enumerate(infos):
            if "terminal_observation" not in inf:
                continue
            b = r // self.n
            st = final_state[b] if ended[b] else state_now[b]
            inf["terminal_observation"] = self._rows(
                inf["terminal_observation"][None], st[None], [r]
            )[0]
        if ended.any():
            metrics = info["final_metrics"]
            for b in np.flatnonzero(ended).tolist():
                self.finished.append({k: float(metrics[k][b]) for k in CURVE_METRICS})
            self._refresh(np.flatnonzero(ended))
        out = self._rows(raw, self._world_state(state_now))
        return np.where(self.active_mask[:, None], out, 0.0).astype(np.float32), rew, done, infos


class ActorSlice(BaseFeaturesExtractor):
    """The actor's features: the first ``actor_dim`` entries of a row."""

    def __init__(self, observation_space: spaces.Box, actor_dim: int) -> None:
        super().__init__(observation_space, int(actor_dim))
        self.actor_dim = int(actor_dim)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return observations[..., : self.actor_dim]


def _mlp(width: int, layers: list[int], activation: type[nn.Module]) -> tuple[nn.Sequential, int]:
    mods: list[nn.Module] = []
    for w in layers:
        mods += [nn.Linear(width, w), activation()]
        width = w
    return nn.Sequential(*mods), width


class SplitMlpExtractor(nn.Module):
    """SB3's ``MlpExtractor`` with different input widths for the actor and the critic (the
    same ``policy_net`` / ``value_net`` names and layer indices)."""

    def __init__(
        self, actor_dim: int, critic_dim: int, net_arch: dict, activation: type[nn.Module]
    ) -> None:
        super().__init__()
        self.policy_net, self.latent_dim_pi = _mlp(actor_dim, list(net_arch["pi"]), activation)
        self.value_net, self.latent_dim_vf = _mlp(critic_dim, list(net_arch["vf"]), activation)

    def forward(self, features: Any) -> tuple[th.Tensor, th.Tensor]:
        pi, vf = features
        return self.policy_net(pi), self.value_net(vf)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return self.policy_net(features)

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        return self.value_net(features)


class CentralCriticPolicy(ActorCriticPolicy):
    """Actor on the first ``actor_dim`` features of a row, critic on the whole row."""

    def __init__(self, *args: Any, actor_dim: int = 0, **kwargs: Any) -> None:
        if not isinstance(actor_dim, int) or actor_dim < 1:
            raise ValueError(
                f"CentralCriticPolicy: actor_dim must be an int >= 1, got {actor_dim!r}"
            )
        self.actor_dim = actor_dim
        kwargs["share_features_extractor"] = False
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        total = int(np.prod(self.observation_space.shape))
        if self.actor_dim > total:
            raise ValueError(
                f"CentralCriticPolicy: actor_dim {self.actor_dim} > observation size {total}"
            )
        self.features_extractor = self.pi_features_extractor = ActorSlice(
            self.observation_space, self.actor_dim
        )
        self.vf_features_extractor = FlattenExtractor(self.observation_space)
        super()._build(lr_schedule)

    def _build_mlp_extractor(self) -> None:
        arch = (
            self.net_arch
            if isinstance(self.net_arch, dict)
            else {"pi": self.net_arch, "vf": self.net_arch}
        )
        self.mlp_extractor = SplitMlpExtractor(
            self.actor_dim,
            int(np.prod(self.observation_space.shape)),
            arch,
            self.activation_fn,
        ).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return super()._get_constructor_parameters() | {"actor_dim": self.actor_dim}


# ---------------------------------------------------------------------- trainer hooks (runs.py)
def make_vec_env(env_cfg: dict[str, Any], n_envs: int, seed: int) -> CriticInputVecEnv:
    """``n_envs`` worlds of ``env_cfg['scenario']`` (with ``env_cfg['overrides']`` and the
    reward weights ``env_cfg['rewards']``) in one `CriticInputVecEnv`."""
    unknown = sorted(set(env_cfg) - {"scenario", "overrides", "rewards"})
    if unknown or "scenario" not in env_cfg:
        raise ValueError(
            f"mappo env section: needs 'scenario' (and optional 'overrides', 'rewards'); "
            f"unknown keys {unknown}"
        )
    overrides = dict(env_cfg.get("overrides") or {})
    overrides.setdefault("station", "none")  # drones only (module docstring)
    if env_cfg.get("rewards"):
        overrides["rewards"] = dict(env_cfg["rewards"])
    venv = uav_swarm_v2.vector_env(env_cfg["scenario"], num_envs=int(n_envs), **overrides)
    base = TRAIN_SEEDS.start + 1_000 * int(seed)
    if base < TRAIN_SEEDS.start or base + int(n_envs) > TRAIN_SEEDS.stop:
        raise ValueError(f"mappo: seed {seed} with {n_envs} worlds leaves the training seed range")
    vec = CriticInputVecEnv(venv)
    vec.seed(base)
    return vec


def policy_spec(venv: CriticInputVecEnv, policy_kwargs: dict[str, Any]) -> tuple[type, dict]:
    """The policy class and its kwargs for ``venv`` (runs.py builds the model with them)."""
    return CentralCriticPolicy, {**policy_kwargs, "actor_dim": venv.actor_dim}


def make_callbacks(run_dir: Any = None) -> list:
    """Logs ``mission/<metric>`` (means over the episodes finished in each rollout) and
    ``mission/episodes``: the learning curve in ``progress.csv``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class MissionCurve(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            env = self.training_env
            while not isinstance(env, CriticInputVecEnv) and hasattr(env, "venv"):
                env = env.venv
            done, env.finished = env.finished, []
            self.logger.record("mission/episodes", len(done))
            if not done:
                return
            for k in CURVE_METRICS:
                self.logger.record(f"mission/{k}", float(np.mean([d[k] for d in done])))
            ok = [d["time_s"] for d in done if d["success"] > 0.5]
            self.logger.record("mission/success_time_s", float(np.mean(ok)) if ok else float("nan"))

    return [MissionCurve()]
