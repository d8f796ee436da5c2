"""The exported RLlib PPO actor as a registry policy: a ``.npz`` MLP evaluated in numpy.

    from swarmzoo.baselines.exported_actor import register_rllib_policy
    register_rllib_policy("rllib_ppo", "rllib_ppo.npz")   # POLICIES["rllib_ppo"] for eval

after which ``swarmzoo.eval.runner.run_episode("rllib_ppo", "find_target_9x10", seed=0)``
evaluates it like any registered policy.

The file (`FORMAT`, written by `swarmzoo.integrations.rllib_export`) is validated before use
(format, layer shapes chaining, finite weights, activation) and read with ``allow_pickle=False``;
its forward pass is `swarmzoo.baselines.learned_actor.mlp_forward`. The registry entry is a
`swarmzoo.baselines.protocol.Team`: every drone runs `RllibDrone`, acting on its own observation
only (the mean of the Gaussian, clipped to [-1, 1]: its move command, then its ``comm`` vector
when the export was trained with ``comm_dim``); no torch or Ray at evaluation time. The team has
no station policy (the station is silent: it sends the all-zero action), as the station was in
training, hidden behind `swarmzoo.integrations.parties.DronesOnly`. The team's env options are
the export's ``comm_dim`` / ``packets`` training overrides, so evaluation builds the env the
actor knows; other training overrides (``station="none"``...) are the scenario's and must be
passed again.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.learned_actor import mlp_forward
from swarmzoo.envs.channel import packet_out_size

#: The export's format tag (its JSON header's ``format``) and the activations it may name.
FORMAT = "swarmzoo-rllib-mlp-v1"
ACTIVATIONS = ("tanh", "relu")

_MAX_BYTES = 64 * 2**20


class MlpActor:
    """The exported actor: ``mean = chain(obs)[:act_dim]``."""

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"rllib policy file not found: {path}")
        if path.stat().st_size > _MAX_BYTES:
            raise ValueError(f"{path}: larger than {_MAX_BYTES} bytes; not an exported actor")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
            header = json.loads(str(data["header"]))
        except (ValueError, KeyError, OSError) as e:
            raise ValueError(f"{path}: not a swarmzoo RLlib export ({e})") from e
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise ValueError(f"{path}: format is not {FORMAT!r}")
        if header.get("activation") not in ACTIVATIONS:
            raise ValueError(f"{path}: activation must be one of {ACTIVATIONS}")
        n = header.get("n_layers")
        if not isinstance(n, int) or not 1 <= n <= 64:
            raise ValueError(f"{path}: n_layers must be an int in [1, 64]")
        self.layers = []
        width = header.get("obs_dim")
        for i in range(n):
            w, b = data.get(f"w{i}"), data.get(f"b{i}")
            if (
                w is None
                or b is None
                or w.ndim != 2
                or b.shape != (w.shape[0],)
                or w.shape[1] != width
                or w.dtype.kind != "f"
                or b.dtype.kind != "f"
            ):
                raise ValueError(f"{path}: layer {i} has bad shapes or dtype")
            if not (np.isfinite(w).all() and np.isfinite(b).all()):
                raise ValueError(f"{path}: layer {i} holds NaN or inf")
            self.layers.append((w.astype(np.float64), b.astype(np.float64)))
            width = w.shape[0]
        self.act_dim = header.get("act_dim")
        if width != 2 * self.act_dim:
            raise ValueError(f"{path}: the last layer has {width} outputs, expected 2 x act_dim")
        self.obs_dim = header["obs_dim"]
        self.header = header
        self._act = np.tanh if header["activation"] == "tanh" else (lambda x: np.maximum(x, 0))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = mlp_forward(np.asarray(obs, dtype=np.float64), self.layers, self._act)
        return np.clip(x[..., : self.act_dim], -1.0, 1.0)


class RllibDrone:
    """One drone flown by the exported actor (a `swarmzoo.baselines.protocol.PartyPolicy`)."""

    def __init__(self, actor: MlpActor) -> None:
        self.actor = actor

    def reset(self, brief: Any, observation: np.ndarray, info: dict[str, Any]) -> None:
        dim = brief.obs_layout.size
        if dim != self.actor.obs_dim:
            raise ValueError(
                f"rllib policy: trained on observations of size "
                f"{self.actor.obs_dim}, this env has {dim} (train and evaluate with the same "
                f"overrides: {self.actor.header.get('overrides', {})})"
            )
        ch = brief.comms
        act = (3 if brief.mode == "2d" else 4) + ch.comm_dim + packet_out_size(ch)
        if act != self.actor.act_dim:
            raise ValueError(
                f"rllib policy: trained with {self.actor.act_dim} action "
                f"components, this env takes {act}"
            )

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self.actor(observation).astype(np.float32)


def rllib_team(name: str, path: str | Path):
    """The `Team` of the export at ``path`` (validated now), registered as ``name``."""
    from swarmzoo.baselines.protocol import TEAM_ENV_OPTIONS, Team

    actor = MlpActor(path)
    overrides = actor.header.get("overrides", {})
    options = {k: overrides[k] for k in TEAM_ENV_OPTIONS if k in overrides}
    return Team(name, lambda agent, seed: RllibDrone(actor), None, options)


def make_rllib_policy(path: str | Path | None = None, name: str = "rllib_policy", **kwargs: Any):
    """Registry factory: ``path`` is an exported ``.npz``; returns its `rllib_team`."""
    if path is None:
        raise ValueError("make_rllib_policy: path (an exported .npz) is required")
    if kwargs:
        raise ValueError(f"make_rllib_policy: unknown arguments {sorted(kwargs)}")
    return rllib_team(name, path)


def register_rllib_policy(name: str, path: str | Path) -> str:
    """Add ``name`` -> this export's team to `swarmzoo.baselines.registry.POLICIES` (this
    process)."""
    from swarmzoo.baselines.registry import POLICIES

    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"register_rllib_policy: name must be an identifier, got {name!r}")
    MlpActor(path)  # validate now
    p = str(Path(path).resolve())

    def factory(**kwargs: Any):
        return make_rllib_policy(path=kwargs.pop("path", p), name=name, **kwargs)

    factory.__name__ = f"rllib_policy_{name}"
    POLICIES[name] = factory
    return name
