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

**Validation** (`read_checkpoint`, shared with `swarmzoo.training.checkpoints`): the whole file is
checked before anything is built from it, and every failure is a ``ValueError`` naming the file
and the entry. Limits: the file at most `MAX_FILE_BYTES`, at most `MAX_ENTRIES` entries, each
entry's *declared* uncompressed size at most `MAX_ENTRY_BYTES` and their sum at most
`MAX_TOTAL_BYTES` (checked before inflating: a zip bomb is refused unread; an entry that inflates
past its declared size fails its CRC), only stored or deflated, unencrypted entries, known SB3
entry names, no name twice. ``data`` is UTF-8 JSON (an object, at most `MAX_DATA_BYTES`). Each
``.pth`` entry is a torch zip archive of stored entries, read with ``torch.load(weights_only=True)``
(a pickle payload is refused, nothing executes); ``policy.pth`` must be a flat mapping of string
keys to finite float32 tensors. `TorchActor.load` then checks the keys, shapes and chaining of the
actor's layers and the space descriptions.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

_LAYER = re.compile(r"mlp_extractor\.policy_net\.(\d+)\.(weight|bias)")
#: State-dict keys of SB3's MlpPolicy (actor and critic); anything else is refused.
_KNOWN_KEY = re.compile(
    r"(mlp_extractor\.(policy|value)_net\.\d+\.(weight|bias)"
    r"|(action|value)_net\.(weight|bias)|log_std)"
)

MAX_FILE_BYTES = 64 * 1024 * 1024
MAX_ENTRIES = 16
MAX_ENTRY_BYTES = 64 * 1024 * 1024
MAX_TOTAL_BYTES = 96 * 1024 * 1024
MAX_DATA_BYTES = 4 * 1024 * 1024
MAX_TENSOR_ENTRIES = 4096
#: Entries SB3 writes; ``.pth`` ones are torch archives.
SB3_ENTRIES = (
    "data",
    "policy.pth",
    "policy.optimizer.pth",
    "pytorch_variables.pth",
    "_stable_baselines3_version",
    "system_info.txt",
)
REQUIRED_ENTRIES = ("data", "policy.pth")


@dataclass(frozen=True)
class CheckpointContents:
    """A validated checkpoint: ``data`` (parsed JSON), ``state_dict`` (``policy.pth``: name ->
    float32 tensor) and the raw ``entries`` (name -> bytes) exactly as validated."""

    path: Path
    data: dict
    state_dict: dict
    entries: dict

    def as_zip(self) -> io.BytesIO:
        """The validated entries as a fresh in-memory zip (what SB3's loader is given)."""
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as zf:
            for name, raw in self.entries.items():
                zf.writestr(name, raw)
        buf.seek(0)
        return buf


def _fail(path: Path, msg: str) -> ValueError:
    text = f"checkpoint {str(path)[:200]!r}: {msg}"
    return ValueError(text if len(text) <= 1000 else text[:980] + "...")


def check_checkpoint_file(path: str | Path) -> Path:
    """``path`` as a Path if it is an existing zip file, else a `ValueError` saying which."""
    try:
        path = Path(path)
        ok = path.is_file()
    except (TypeError, ValueError, OSError) as exc:
        raise ValueError(f"checkpoint {str(path)[:200]!r} does not exist ({exc})") from None
    if not ok:
        if path.exists():
            raise ValueError(f"checkpoint {str(path)[:200]!r} is not a file")
        raise ValueError(f"checkpoint {str(path)[:200]!r} does not exist")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise _fail(
            path, f"file of {path.stat().st_size} bytes exceeds the {MAX_FILE_BYTES} byte limit"
        )
    if not zipfile.is_zipfile(path):
        raise ValueError(
            f"checkpoint {str(path)[:200]!r} is not a zip file (corrupt or wrong format)"
        )
    return path


def _read_entry(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> bytes:
    out = bytearray()
    try:
        with zf.open(info) as f:
            while True:
                chunk = f.read(1 << 20)
                if not chunk:
                    break
                out += chunk
                if len(out) > info.file_size:
                    raise _fail(path, f"entry {info.filename!r} inflates past its declared size")
    except (
        zipfile.BadZipFile,
        zlib.error,
        EOFError,
        OSError,
        NotImplementedError,
        RuntimeError,
    ) as exc:
        raise _fail(
            path, f"entry {info.filename!r} is corrupt ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    if len(out) != info.file_size:
        raise _fail(
            path, f"entry {info.filename!r} holds {len(out)} bytes, declared {info.file_size}"
        )
    return bytes(out)


def _read_entries(path: Path) -> dict[str, bytes]:
    try:
        zf = zipfile.ZipFile(path)
    except (
        zipfile.BadZipFile,
        zipfile.LargeZipFile,
        OSError,
        ValueError,
        EOFError,
        NotImplementedError,
    ) as exc:
        raise _fail(path, f"is a corrupt zip ({type(exc).__name__}: {str(exc)[:200]})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_ENTRIES:
            raise _fail(path, f"{len(infos)} entries; at most {MAX_ENTRIES} allowed")
        names = [i.filename for i in infos]
        for entry in REQUIRED_ENTRIES:
            if entry not in names:
                raise _fail(path, f"lacks SB3's {entry!r} entry (has {sorted(names)[:16]})")
        if len(set(names)) != len(names):
            raise _fail(path, "an entry name appears twice")
        total = 0
        for i in infos:
            if i.filename not in SB3_ENTRIES:
                raise _fail(
                    path,
                    f"unexpected entry {i.filename[:100]!r}; allowed entries: {list(SB3_ENTRIES)}",
                )
            if i.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise _fail(
                    path,
                    f"entry {i.filename!r} uses compression method "
                    f"{i.compress_type}; allowed: stored or deflated",
                )
            if i.flag_bits & 0x1:
                raise _fail(path, f"entry {i.filename!r} is encrypted")
            limit = MAX_DATA_BYTES if i.filename == "data" else MAX_ENTRY_BYTES
            if i.file_size > limit:
                raise _fail(
                    path,
                    f"entry {i.filename!r} declares {i.file_size} bytes "
                    f"uncompressed; the limit is {limit}",
                )
            total += i.file_size
        if total > MAX_TOTAL_BYTES:
            raise _fail(
                path,
                f"entries declare {total} bytes uncompressed in all; the limit is "
                f"{MAX_TOTAL_BYTES} (a zip bomb?)",
            )
        return {i.filename: _read_entry(zf, i, path) for i in infos}


def _parse_data(raw: bytes, path: Path) -> dict:
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise _fail(
            path, f"'data' is not valid JSON ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    if not isinstance(data, dict):
        raise _fail(path, f"'data' is not a JSON object (got {type(data).__name__})")
    return data


def _torch_load(raw: bytes, name: str, path: Path) -> Any:
    """``torch.load(weights_only=True)`` of a torch zip archive of stored entries."""
    import torch

    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:
            infos = inner.infolist()
            if len(infos) > MAX_TENSOR_ENTRIES + 16:
                raise _fail(path, f"entry {name!r}: {len(infos)} records, too many")
            for i in infos:
                if i.compress_type != zipfile.ZIP_STORED or i.file_size > len(raw):
                    raise _fail(
                        path,
                        f"entry {name!r}: record {i.filename[:80]!r} is compressed "
                        "or larger than the entry; a torch archive stores records",
                    )
    except zipfile.BadZipFile:
        raise _fail(
            path, f"entry {name!r} is not a torch zip archive (torch.save format)"
        ) from None
    try:
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - UnpicklingError (a pickle payload), corrupt data
        raise _fail(
            path,
            f"entry {name!r} is not a plain tensor file ({type(exc).__name__}: "
            f"{str(exc)[:200]}); only tensors and plain containers are read, "
            "nothing is unpickled",
        ) from None


def _check_state_dict(sd: Any, path: Path) -> dict:
    import torch

    if not isinstance(sd, dict):
        raise _fail(
            path, f"'policy.pth' must hold a mapping of names to tensors, got {type(sd).__name__}"
        )
    if len(sd) > MAX_TENSOR_ENTRIES:
        raise _fail(path, f"'policy.pth' holds {len(sd)} tensors; at most {MAX_TENSOR_ENTRIES}")
    for k, v in sd.items():
        if not isinstance(k, str):
            raise _fail(path, f"'policy.pth' key {str(k)[:60]!r} is not a string")
        if not isinstance(v, torch.Tensor):
            raise _fail(
                path, f"'policy.pth' entry {k[:80]!r} is a {type(v).__name__}, not a tensor"
            )
        if v.dtype != torch.float32:
            raise _fail(
                path, f"'policy.pth' entry {k[:80]!r} has dtype {v.dtype}; float32 expected"
            )
        if v.layout != torch.strided or v.is_sparse or v.is_quantized:
            raise _fail(path, f"'policy.pth' entry {k[:80]!r} is not a dense tensor")
        if not bool(torch.isfinite(v).all()):
            raise _fail(path, f"'policy.pth' entry {k[:80]!r} holds NaN or inf")
    return sd


def read_checkpoint(path: str | Path) -> CheckpointContents:
    """Validate a whole SB3 checkpoint (see the module docstring) without unpickling anything;
    every failure is a ``ValueError`` naming the file and the entry."""
    path = check_checkpoint_file(path)
    entries = _read_entries(path)
    data = _parse_data(entries["data"], path)
    sd = None
    for name in entries:
        if name.endswith(".pth"):
            obj = _torch_load(entries[name], name, path)
            if name == "policy.pth":
                sd = _check_state_dict(obj, path)
            elif not isinstance(obj, dict):
                raise _fail(path, f"entry {name!r} must hold a mapping, got {type(obj).__name__}")
    return CheckpointContents(path, data, sd, entries)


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
        raise _fail(path, f"'policy.pth' lacks {key!r}")
    return sd[key].detach().cpu().numpy()


def _actor_layers(sd: dict, obs_dim: int, act_dim: int, path: Path) -> tuple[list, tuple]:
    """The actor's ``(weight, bias)`` layers and head, their keys and shapes checked."""
    for k in sd:
        if not _KNOWN_KEY.fullmatch(k):
            raise _fail(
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
            raise _fail(
                path,
                f"layer mlp_extractor.policy_net.{i}: weight {tuple(w.shape)}, bias "
                f"{tuple(b.shape)}; expected weight (h, {width}) and bias (h,)",
            )
        layers.append((w, b))
        width = w.shape[0]
    w = _tensor(sd, "action_net.weight", path)
    b = _tensor(sd, "action_net.bias", path)
    if w.shape != (act_dim, width) or b.shape != (act_dim,):
        raise _fail(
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
        raise _fail(
            path, f"action_space {key!r}: {str(text)[:80]!r} is not a list of numbers"
        ) from None
    if vals.shape != (act_dim,) or not np.isfinite(vals).all():
        raise _fail(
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
                raise _fail(
                    path,
                    f"policy_kwargs actor_dim {str(declared)[:40]}, expected {obs_dim} "
                    "(not a centralised-critic checkpoint for these features)",
                )
            ok = isinstance(shape, list) and len(shape) == 1 and isinstance(shape[0], int)
            if not ok or shape[0] < obs_dim:
                raise _fail(path, f"observation shape {str(shape)[:80]}, expected [>= {obs_dim}]")
        elif not isinstance(shape, list) or shape != [obs_dim]:
            raise _fail(path, f"observation shape {str(shape)[:80]}, expected [{obs_dim}]")
        t = act[":type:"]
        kind = "box" if "Box" in t else "discrete" if "Discrete" in t else t[:80]
        if kind != act_kind:
            raise _fail(path, f"action space {t[:80]}, expected {act_kind}")
        if isinstance(pk, dict) and "activation_fn" in pk and "Tanh" not in str(pk)[:10000]:
            raise _fail(
                path, "policy_kwargs sets an activation_fn; only SB3's default tanh is supported"
            )
        layers, head = _actor_layers(sd, obs_dim, act_dim, path)
        low = high = None
        if kind == "box":
            low = _bounds(act, "low", act_dim, path)
            high = _bounds(act, "high", act_dim, path)
            if not (low <= high).all():
                raise _fail(path, "action_space low > high")
        return cls(layers, head, kind, low, high)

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
    """numpy's ``str(array)`` ``'[-1. -1.  1.]'`` -> JSON ``'[-1.0, -1.0, 1.0]'`` (ValueError
    on anything else)."""
    vals = text.strip().strip("[]").split()
    return "[" + ", ".join(str(float(v)) for v in vals) + "]"
