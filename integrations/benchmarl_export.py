"""A trained BenchMARL experiment's actors as files plain torch reads, checked against BenchMARL,
and the learning curve of its run.

* `export_actors` writes one actor file per group (`swarmzoo.baselines.benchmarl_actor.FORMAT`:
  the MLP's layers, its activation, the action bounds and the distribution) from the
  experiment's own policy modules. Supported: BenchMARL's ``Mlp`` model with parameters shared
  in the group (``share_policy_params: true``, the default), decentralised, fed the group's
  ``observation`` only, and a continuous policy (``TanhNormal`` or ``IndependentNormal``
  after ``NormalParamExtractor``: MAPPO, IPPO). Anything else is refused by name.
* `export_error` is the largest gap between the exported actors' deterministic actions and
  BenchMARL's own (``set_exploration_type(ExplorationType.DETERMINISTIC)``) on the observations
  of a short rollout of the experiment's test env and on random observations.
* `ProgressLog` is a BenchMARL ``Callback`` that writes, per collected batch, the frames so far
  and the team metrics of the episodes that ended in it (success rate, mission time, coverage,
  ...), under the column names `swarmzoo.eval.learning_curve.read_curve` reads
  (``time/total_timesteps`` holds BenchMARL's frames: steps of one world, all its agents).
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path
from typing import Any

import torch
from benchmarl.experiment.callback import Callback
from benchmarl.models.mlp import Mlp
from swarmzoo.baselines.benchmarl_actor import FORMAT, BenchmarlActor
from tensordict import TensorDict
from tensordict.nn.distributions import NormalParamExtractor
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import IndependentNormal, TanhNormal

#: Activation modules an export may hold (``torch.nn.functional`` names, default arguments only).
_ACTIVATIONS = {
    nn.Tanh: "tanh",
    nn.ReLU: "relu",
    nn.ELU: "elu",
    nn.SiLU: "silu",
    nn.GELU: "gelu",
    nn.Sigmoid: "sigmoid",
    nn.LeakyReLU: "leaky_relu",
}
#: The actor file of a group in an export folder.
ACTOR_FILE = "actor_{group}.pt"


def _refuse(group: str, why: str) -> ValueError:
    return ValueError(f"BenchMARL export of group {group!r}: {why}")


def _mlp_layers(model: Mlp, group: str) -> tuple[list[dict[str, torch.Tensor]], str]:
    net = model.mlp
    if not getattr(net, "share_params", False):
        raise _refuse(group, "the policy must share its parameters (share_policy_params: true)")
    if getattr(net, "centralised", False):
        raise _refuse(group, "the policy must be decentralised (each agent its own observation)")
    layers, activation = [], None
    mods = list(net.get_stateful_net().children())
    for i, m in enumerate(mods):
        if isinstance(m, nn.Linear):
            if m.bias is None:
                raise _refuse(group, f"layer {i} has no bias")
            w = m.weight.detach().to(torch.float32).clone().contiguous()
            layers.append({"weight": w, "bias": m.bias.detach().to(torch.float32).clone()})
            continue
        name = _ACTIVATIONS.get(type(m))
        if name is None or m.extra_repr() != type(m)().extra_repr():
            raise _refuse(
                group,
                f"module {i} ({m!r}) is not a Linear layer nor one of the supported activations "
                f"with default arguments ({sorted(_ACTIVATIONS.values())})",
            )
        if activation not in (None, name):
            raise _refuse(group, f"mixed activations {activation} and {name}")
        activation = name
    kinds = ["linear" if isinstance(m, nn.Linear) else "act" for m in mods]
    if not layers or kinds != ["linear", "act"] * (len(layers) - 1) + ["linear"]:
        raise _refuse(group, f"not an MLP of Linear layers with activations between: {kinds}")
    return layers, activation or "tanh"


def _distribution(policy: nn.Module, group: str) -> tuple[str, dict]:
    found = [m for m in policy.modules() if hasattr(m, "distribution_class")]
    if len(found) != 1:
        raise _refuse(group, "expected one probabilistic module in the policy")
    cls, kwargs = found[0].distribution_class, dict(found[0].distribution_kwargs or {})
    if cls is TanhNormal:
        extra = set(kwargs) - {"low", "high"}
        if extra:
            raise _refuse(group, f"TanhNormal arguments {sorted(extra)} are not supported")
        return "tanh_normal", kwargs
    if cls is IndependentNormal:
        if kwargs:
            raise _refuse(group, f"IndependentNormal arguments {sorted(kwargs)} are not supported")
        return "normal", kwargs
    raise _refuse(group, f"distribution {getattr(cls, '__name__', cls)} is not supported")


def _bound(value: Any, default: torch.Tensor, act_dim: int, group: str, key: str) -> torch.Tensor:
    v = torch.as_tensor(default if value is None else value, dtype=torch.float32)
    rows = v.reshape(-1, act_dim)
    if not bool((rows == rows[0]).all()):
        raise _refuse(group, f"action {key} bounds differ between agents")
    return rows[0].clone()


def actor_payload(experiment: Any, group: str) -> dict[str, Any]:
    """The actor file's content for ``group`` of a built (trained or not) experiment."""
    policy = experiment.group_policies[group]
    models = [m for m in policy.modules() if isinstance(m, Mlp)]
    if len(models) != 1:
        raise _refuse(group, "the policy model must be BenchMARL's Mlp (MlpConfig)")
    model = models[0]
    if list(model.in_keys) != [(group, "observation")]:
        raise _refuse(group, f"the actor reads {model.in_keys}, expected its observation only")
    if not any(isinstance(m, NormalParamExtractor) for m in policy.modules()):
        raise _refuse(group, "no NormalParamExtractor (not a continuous Gaussian policy)")
    layers, activation = _mlp_layers(model, group)
    distribution, kwargs = _distribution(policy, group)
    obs_dim = int(experiment.observation_spec[group, "observation"].shape[-1])
    space = experiment.action_spec[group, "action"]
    act_dim = int(space.shape[-1])
    return {
        "format": FORMAT,
        "group": group,
        "n_agents": len(experiment.group_map[group]),
        "obs_dim": obs_dim,
        "act_dim": act_dim,
        "activation": activation,
        "distribution": distribution,
        "layers": layers,
        "low": _bound(kwargs.get("low"), space.space.low, act_dim, group, "low"),
        "high": _bound(kwargs.get("high"), space.space.high, act_dim, group, "high"),
        "algorithm": experiment.algorithm_name,
    }


def export_actors(experiment: Any, out: str | Path) -> dict[str, Path]:
    """Write ``actor_<group>.pt`` for every group of ``experiment`` into ``out``; their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for group in experiment.group_map:
        payload = actor_payload(experiment, group)
        path = out / ACTOR_FILE.format(group=group)
        torch.save(payload, path)
        BenchmarlActor(path)  # what the evaluation side reads back
        paths[group] = path
    return paths


def benchmarl_actions(experiment: Any, td: TensorDict) -> TensorDict:
    """BenchMARL's deterministic actions of the observations in ``td`` (every group's
    ``(group, "observation")``)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return experiment.policy(td.clone())


def check_observations(experiment: Any, steps: int = 16, n_random: int = 64, seed: int = 0):
    """Observations to compare on: a deterministic rollout of the test env (``steps`` steps)
    and ``n_random`` random ones (normal, scale 3: saturated and unsaturated actions alike)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        roll = experiment.test_env.rollout(
            steps, policy=experiment.policy, break_when_any_done=False, auto_cast_to_device=True
        )
    gen = torch.Generator().manual_seed(seed)
    rand = {}
    for group, agents in experiment.group_map.items():
        dim = experiment.observation_spec[group, "observation"].shape[-1]
        obs = 3.0 * torch.randn(n_random, len(agents), dim, generator=gen)
        rand[group] = TensorDict({"observation": obs}, batch_size=[n_random, len(agents)])
    return roll, TensorDict(rand, batch_size=[n_random])


def export_error(experiment: Any, paths: dict[str, Path]) -> dict[str, float]:
    """Per group, the largest |exported - BenchMARL| deterministic action component over
    `check_observations` (the rollout's actions are BenchMARL's own)."""
    roll, rand = check_observations(experiment)
    theirs = benchmarl_actions(experiment, rand)
    out = {}
    for group, path in paths.items():
        actor = BenchmarlActor(path)
        err = 0.0
        for td in (roll, theirs):
            obs = td.get((group, "observation")).to(torch.float32)
            with torch.inference_mode():
                ours = actor.forward(obs)
            diff = (ours - td.get((group, "action"))).abs()
            err = max(err, float(diff.max()) if torch.isfinite(diff).all() else math.inf)
        out[group] = err
    return out


#: `ProgressLog`'s columns (those of `swarmzoo.eval.learning_curve.read_curve`, and more).
PROGRESS_COLUMNS = (
    "time/total_timesteps",
    "time/time_elapsed",
    "time/iterations",
    "mission/episodes",
    "mission/success",
    "mission/time_s",
    "mission/success_time_s",
    "mission/coverage",
    "mission/target_found",
    "mission/drones_lost",
    "mission/collisions",
    "rollout/ep_rew_mean",
)
_METRICS = ("success", "time_s", "coverage", "target_found", "drones_lost", "collisions")


def batch_metrics(batch: TensorDict) -> dict[str, float]:
    """The ``mission/...`` means over the episodes that ended in ``batch`` (empty if none)."""
    done = batch.get(("next", "done")).squeeze(-1)
    n = int(done.sum())
    if not n:
        return {}
    info = batch.get(("next", "uav", "info"), None)
    if info is None or any(f"episode_{m}" not in info for m in _METRICS):
        return {}
    # Every drone row of an ended world carries the team metrics (dead ones too).
    vals = {m: info.get(f"episode_{m}").amax(dim=-1)[done].to(torch.float64) for m in _METRICS}
    won = vals["success"] > 0.5
    row = {"mission/episodes": float(n)}
    row.update({f"mission/{m}": float(v.mean()) for m, v in vals.items()})
    row["mission/success_time_s"] = float(vals["time_s"][won].mean()) if won.any() else math.nan
    reward = batch.get(("next", "uav", "episode_reward"), None)
    if reward is not None:
        row["rollout/ep_rew_mean"] = float(reward.mean(dim=(-2, -1))[done].mean())
    return row


def _cell(v: float) -> str:
    if math.isnan(v):
        return ""
    return str(int(v)) if float(v).is_integer() else f"{v:.6g}"


class ProgressLog(Callback):
    """Appends one `PROGRESS_COLUMNS` row per collected batch to ``path`` (see the module
    docstring); metrics of batches in which no episode ended are left empty."""

    def __init__(self, path: str | Path) -> None:
        super().__init__()
        self.path = Path(path)
        self._t0 = time.perf_counter()
        self._rows = 0

    def on_setup(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("w", encoding="utf-8", newline="") as f:
            csv.writer(f).writerow(PROGRESS_COLUMNS)
        self._t0 = time.perf_counter()

    def on_batch_collected(self, batch: TensorDict) -> None:
        row = {
            "time/total_timesteps": float(self.experiment.total_frames),
            "time/time_elapsed": time.perf_counter() - self._t0,
            "time/iterations": float(self.experiment.n_iters_performed + 1),
            **batch_metrics(batch),
        }
        cells = [row.get(c, math.nan) for c in PROGRESS_COLUMNS]
        with self.path.open("a", encoding="utf-8", newline="") as f:
            csv.writer(f).writerow([_cell(v) for v in cells])
        self._rows += 1

    def __getstate__(self) -> dict[str, Any]:  # BenchMARL pickles callbacks with its config
        return {"path": self.path, "_t0": 0.0, "_rows": 0, "experiment": None}
