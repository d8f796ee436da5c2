"""Deterministic inference of a trained SB3 actor in plain torch, from the checkpoint's weights.

`TorchActor.load(path)` reads only two entries of the SB3 ``.zip``: ``data`` (JSON; the
readable description of the observation/action spaces and ``policy_kwargs``) and ``policy.pth``
(the state dict, read with ``torch.load(weights_only=True)``). Nothing is unpickled and SB3 is
not imported, so evaluation does not depend on the training stack (``baselines`` may not import
``training``). It rebuilds the actor of SB3's default ``MlpPolicy``: ``Flatten`` features, the
``mlp_extractor.policy_net`` layers with ``tanh`` (SB3's default activation), ``action_net``;
the value head is ignored.

* Box actions: the Gaussian mean, clipped to the space bounds (what SB3's ``predict(...,
  deterministic=True)`` returns).
* Discrete actions: the arg-max logit, over the allowed actions when a mask is given (what
  ``MaskablePPO.predict(..., action_masks=m, deterministic=True)`` returns).

Runs on CPU in ``torch.inference_mode``; a checkpoint whose spaces do not match the expected
sizes, or whose network is not this architecture, raises ``ValueError``.

**Validation**: the whole file is checked first
(`swarmzoo.baselines.sb3_checkpoint.read_checkpoint`: size limits, entries, a state dict of
finite float32 tensors, nothing unpickled); `TorchActor.load` then checks the keys, shapes and
chaining of the actor's layers and the space descriptions.

The forward pass, `mlp_forward`, is shared with the exported RLlib actor
(`swarmzoo.baselines.exported_actor`): linear layers with the activation between them, none
after the last.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.sb3_checkpoint import checkpoint_error, read_checkpoint

_LAYER = re.compile(r"mlp_extractor\.policy_net\.(\d+)\.(weight|bias)")
#: State-dict keys of SB3's MlpPolicy (actor and critic); anything else is refused.
_KNOWN_KEY = re.compile(
    r"(mlp_extractor\.(policy|value)_net\.\d+\.(weight|bias)"
    r"|(action|value)_net\.(weight|bias)|log_std)"
)


def mlp_forward(x: Any, layers: Sequence[tuple[Any, Any]], activation: Callable[[Any], Any]) -> Any:
    """An MLP's output for ``x``: ``x @ W.T + b`` for each ``(W, b)`` of ``layers`` in order, with
    ``activation`` after every layer but the last. Array-agnostic: numpy arrays with a numpy
    activation, or torch tensors with a torch one (the arithmetic is that of ``x`` and the
    layers)."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        x = x @ w.T + b
        if i < last:
            x = activation(x)
    return x


def _space_info(entry: object, name: str, path: Path | None = None) -> dict:
    if not isinstance(entry, dict) or not isinstance(entry.get(":type:"), str):
        raise ValueError(  # noqa: TRY004 - the documented error type of a bad checkpoint
            f"checkpoint {str(path)[:200]!r}: {name}: missing space description"
            if path is not None
            else f"checkpoint {name}: missing space description"
        )
    return entry


def _tensor(sd: dict, key: str, path: Path) -> np.ndarray:
    if key not in sd:
        raise checkpoint_error(path, f"'policy.pth' lacks {key!r}")
    return sd[key].detach().cpu().numpy()


def _actor_layers(sd: dict, obs_dim: int, act_dim: int, path: Path) -> tuple[list, tuple]:
    """The actor's ``(weight, bias)`` layers and head, their keys and shapes checked."""
    for k in sd:
        if not _KNOWN_KEY.fullmatch(k):
            raise checkpoint_error(
                path,
                f"'policy.pth' has unexpected entry {k[:80]!r} (not an SB3 MlpPolicy parameter)",
            )
    idx = sorted({int(m.group(1)) for k in sd if (m := _LAYER.fullmatch(k))})
    layers = []
    width = obs_dim
    for i in idx:
        w = _tensor(sd, f"mlp_extractor.policy_net.{i}.weight", path)
        b = _tensor(sd, f"mlp_extractor.policy_net.{i}.bias", path)
        if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
            raise checkpoint_error(
                path,
                f"layer mlp_extractor.policy_net.{i}: weight {tuple(w.shape)}, bias "
                f"{tuple(b.shape)}; expected weight (h, {width}) and bias (h,)",
            )
        layers.append((w, b))
        width = w.shape[0]
    w = _tensor(sd, "action_net.weight", path)
    b = _tensor(sd, "action_net.bias", path)
    if w.shape != (act_dim, width) or b.shape != (act_dim,):
        raise checkpoint_error(
            path,
            f"action_net: weight {tuple(w.shape)}, bias {tuple(b.shape)}; "
            f"expected ({act_dim}, {width}) and ({act_dim},): the network maps "
            f"{obs_dim} -> {act_dim}",
        )
    return layers, (w, b)


def _bounds(act: dict, key: str, act_dim: int, path: Path) -> np.ndarray:
    text = act.get(key)
    try:
        if not isinstance(text, str) or len(text) > 100_000:
            raise ValueError("not a string")
        vals = np.array(json.loads(_np_list(text)), dtype=np.float32)
    except (ValueError, TypeError, OverflowError, RecursionError):
        raise checkpoint_error(
            path, f"action_space {key!r}: {str(text)[:80]!r} is not a list of numbers"
        ) from None
    if vals.shape != (act_dim,) or not np.isfinite(vals).all():
        raise checkpoint_error(
            path,
            f"action_space {key!r}: {vals.shape[0] if vals.ndim else 0} values, "
            f"expected {act_dim} finite ones",
        )
    return vals


class TorchActor:
    """The deterministic actor of an SB3 ``MlpPolicy`` checkpoint."""

    def __init__(
        self,
        layers: list[tuple[np.ndarray, np.ndarray]],
        head: tuple,
        kind: str,
        low: np.ndarray | None = None,
        high: np.ndarray | None = None,
        activation: str = "tanh",
    ) -> None:
        import torch

        self._torch = torch
        self.kind = kind
        self.layers = [(torch.as_tensor(w), torch.as_tensor(b)) for w, b in layers]
        self.head = (torch.as_tensor(head[0]), torch.as_tensor(head[1]))
        self.low, self.high = low, high
        self.obs_dim = int(self.layers[0][0].shape[1]) if self.layers else int(head[0].shape[1])
        self.act_dim = int(self.head[0].shape[0])
        if activation != "tanh":
            raise ValueError(f"TorchActor: activation {activation!r} unsupported (only tanh)")

    @classmethod
    def load(
        cls,
        path: str | Path,
        obs_dim: int,
        act_kind: str,
        act_dim: int,
        actor_prefix: bool = False,
    ) -> TorchActor:
        """Load and check: ``obs_dim`` observation size, ``act_kind`` ``"box"``/``"discrete"``.

        With ``actor_prefix`` the checkpoint is a centralised-critic one
        (`swarmzoo.training.mappo`): its rows are longer (the critic's inputs follow), its
        ``policy_kwargs`` say ``actor_dim``, and the actor reads the first ``obs_dim`` = ``actor_dim``
        entries; ``act`` then takes ``obs_dim`` features.

        The whole file is validated first (`read_checkpoint`); every failure is a ValueError
        naming the file and the entry.
        """
        ck = read_checkpoint(path)
        path, data, sd = ck.path, ck.data, ck.state_dict
        obs = _space_info(data.get("observation_space"), "observation_space", path)
        act = _space_info(data.get("action_space"), "action_space", path)
        shape = obs.get("_shape")
        pk = data.get("policy_kwargs")
        if actor_prefix:
            declared = pk.get("actor_dim") if isinstance(pk, dict) else None
            if declared != obs_dim:
                raise checkpoint_error(
                    path,
                    f"policy_kwargs actor_dim {str(declared)[:40]}, expected {obs_dim} "
                    "(not a centralised-critic checkpoint for these features)",
                )
            ok = isinstance(shape, list) and len(shape) == 1 and isinstance(shape[0], int)
            if not ok or shape[0] < obs_dim:
                raise checkpoint_error(
                    path, f"observation shape {str(shape)[:80]}, expected [>= {obs_dim}]"
                )
        elif not isinstance(shape, list) or shape != [obs_dim]:
            raise checkpoint_error(
                path, f"observation shape {str(shape)[:80]}, expected [{obs_dim}]"
            )
        t = act[":type:"]
        kind = "box" if "Box" in t else "discrete" if "Discrete" in t else t[:80]
        if kind != act_kind:
            raise checkpoint_error(path, f"action space {t[:80]}, expected {act_kind}")
        if isinstance(pk, dict) and "activation_fn" in pk and "Tanh" not in str(pk)[:10000]:
            raise checkpoint_error(
                path, "policy_kwargs sets an activation_fn; only SB3's default tanh is supported"
            )
        layers, head = _actor_layers(sd, obs_dim, act_dim, path)
        low = high = None
        if kind == "box":
            low = _bounds(act, "low", act_dim, path)
            high = _bounds(act, "high", act_dim, path)
            if not (low <= high).all():
                raise checkpoint_error(path, "action_space low > high")
        return cls(layers, head, kind, low, high)

    def _forward(self, obs: np.ndarray):
        torch = self._torch
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        return mlp_forward(x, [*self.layers, self.head], torch.tanh)

    def act(self, obs: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Deterministic action(s) for one observation ``(D,)`` or a batch ``(B, D)``."""
        with self._torch.inference_mode():
            out = self._forward(obs).numpy()
        if self.kind == "box":
            return np.clip(out, self.low, self.high).astype(np.float32)
        if mask is not None:
            out = np.where(np.asarray(mask, dtype=bool), out, -np.inf)
        return np.argmax(out, axis=-1)


def _np_list(text: str) -> str:
    """numpy's ``str(array)`` ``'[-1. -1.  1.]'`` -> JSON ``'[-1.0, -1.0, 1.0]'`` (ValueError
    on anything else)."""
    vals = text.strip().strip("[]").split()
    return "[" + ", ".join(str(float(v)) for v in vals) + "]"
