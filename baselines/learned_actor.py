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
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from pathlib import Path

import numpy as np

_LAYER = re.compile(r"mlp_extractor\.policy_net\.(\d+)\.(weight|bias)")


def _space_info(entry: object, name: str) -> dict:
    if not isinstance(entry, dict) or ":type:" not in entry:
        raise ValueError(f"checkpoint {name}: missing space description")
    return entry


def check_checkpoint_file(path: str | Path) -> Path:
    """``path`` as a Path if it is an existing zip file, else a `ValueError` saying which."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"checkpoint {str(path)!r} does not exist")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"checkpoint {str(path)!r} is not a zip file")
    return path


class TorchActor:
    """The deterministic actor of an SB3 ``MlpPolicy`` checkpoint."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], head: tuple, kind: str,
                 low: np.ndarray | None = None, high: np.ndarray | None = None,
                 activation: str = "tanh") -> None:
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
    def load(cls, path: str | Path, obs_dim: int, act_kind: str, act_dim: int) -> TorchActor:
        """Load and check: ``obs_dim`` observation size, ``act_kind`` ``"box"``/``"discrete"``."""
        import torch

        path = check_checkpoint_file(path)
        try:
            with zipfile.ZipFile(path) as zf:
                data = json.loads(zf.read("data"))
                raw = zf.read("policy.pth")
        except (KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            raise ValueError(f"checkpoint {str(path)!r} is corrupt or incomplete: {exc}") from None
        try:
            sd = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
        except Exception as exc:  # noqa: BLE001 - any unreadable state dict
            raise ValueError(f"checkpoint {str(path)!r}: policy.pth unreadable ({exc})") from None
        obs = _space_info(data.get("observation_space"), "observation_space")
        act = _space_info(data.get("action_space"), "action_space")
        if list(obs.get("_shape", [])) != [obs_dim]:
            raise ValueError(f"checkpoint {str(path)!r}: observation shape {obs.get('_shape')}, "
                             f"expected [{obs_dim}]")
        kind = "box" if "Box" in act[":type:"] else "discrete" if "Discrete" in act[":type:"] \
            else act[":type:"]
        if kind != act_kind:
            raise ValueError(f"checkpoint {str(path)!r}: action space {act[':type:']}, "
                             f"expected {act_kind}")
        idx = sorted({int(m.group(1)) for k in sd if (m := _LAYER.fullmatch(k))})
        layers = [(sd[f"mlp_extractor.policy_net.{i}.weight"].numpy(),
                   sd[f"mlp_extractor.policy_net.{i}.bias"].numpy()) for i in idx]
        if "action_net.weight" not in sd:
            raise ValueError(f"checkpoint {str(path)!r}: no action_net in policy.pth")
        head = (sd["action_net.weight"].numpy(), sd["action_net.bias"].numpy())
        low = high = None
        if kind == "box":
            low = np.array(json.loads(_np_list(act.get("low", "[]"))), dtype=np.float32)
            high = np.array(json.loads(_np_list(act.get("high", "[]"))), dtype=np.float32)
        actor = cls(layers, head, kind, low, high)
        if actor.obs_dim != obs_dim or actor.act_dim != act_dim:
            raise ValueError(f"checkpoint {str(path)!r}: network maps {actor.obs_dim} -> "
                             f"{actor.act_dim}, expected {obs_dim} -> {act_dim}")
        return actor

    def _forward(self, obs: np.ndarray):
        torch = self._torch
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        for w, b in self.layers:
            x = torch.tanh(x @ w.T + b)
        return x @ self.head[0].T + self.head[1]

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
    """numpy's ``str(array)`` ``'[-1. -1.  1.]'`` -> JSON ``'[-1.0, -1.0, 1.0]'``."""
    vals = text.strip().strip("[]").split()
    return "[" + ", ".join(str(float(v)) for v in vals) + "]"
