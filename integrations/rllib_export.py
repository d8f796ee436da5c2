"""Export an RLlib PPO RLModule's actor to a plain ``.npz`` (weights and a JSON header only;
nothing pickled) that `swarmzoo.baselines.exported_actor` loads without Ray or torch.

The actor of RLlib's default PPO module is an MLP (``encoder.actor_encoder.net.mlp``: Linear
layers with the configured activation between them) followed by the ``pi`` head (Linear layers,
the last one without activation) whose output is the diagonal Gaussian's ``[mean, log_std]``.
The export keeps that chain of Linear layers in order and the activation name; the policy acts
with the mean (deterministic), clipped to the action box [-1, 1].
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.exported_actor import FORMAT


def _linear_chain(module: Any) -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    import torch

    def linears(m) -> list:
        return [x for x in m.modules() if isinstance(x, torch.nn.Linear)]

    try:
        enc = module.encoder.actor_encoder
        head = module.pi
    except AttributeError as e:
        raise TypeError(
            f"export: expected RLlib's default PPO torch RLModule (encoder."
            f"actor_encoder and pi), got {type(module).__name__}"
        ) from e
    acts = {
        type(x).__name__.lower()
        for x in enc.modules()
        if isinstance(x, (torch.nn.Tanh, torch.nn.ReLU))
    }
    if len(acts) > 1:
        raise ValueError(f"export: mixed activations {sorted(acts)} are not supported")
    act = acts.pop() if acts else "tanh"
    head_acts = [x for x in head.modules() if isinstance(x, (torch.nn.Tanh, torch.nn.ReLU))]
    head_lin = linears(head)
    if head_acts and len(head_lin) > 1:
        act_h = {type(x).__name__.lower() for x in head_acts}
        if act_h != {act}:
            raise ValueError("export: the pi head's activation differs from the encoder's")
    layers = [
        (
            x.weight.detach().cpu().numpy().astype(np.float32),
            x.bias.detach().cpu().numpy().astype(np.float32),
        )
        for x in linears(enc) + head_lin
    ]
    return layers, act


def export_module(
    module: Any, path: str | Path, *, scenario: str, overrides: dict[str, Any] | None = None
) -> Path:
    """Write ``module``'s actor to ``path`` (``.npz``); returns the path."""
    layers, act = _linear_chain(module)
    obs_dim = layers[0][0].shape[1]
    out_dim = layers[-1][0].shape[0]
    if out_dim % 2:
        raise ValueError(
            f"export: the pi head has {out_dim} outputs; a diagonal Gaussian has 2 x act_dim"
        )
    header = {
        "format": FORMAT,
        "activation": act,
        "obs_dim": int(obs_dim),
        "act_dim": out_dim // 2,
        "n_layers": len(layers),
        "scenario": str(scenario),
        "overrides": dict(overrides or {}),
    }
    arrays = {"header": np.array(json.dumps(header, sort_keys=True))}
    for i, (w, b) in enumerate(layers):
        arrays[f"w{i}"], arrays[f"b{i}"] = w, b
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"export: path must end in .npz, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return path
