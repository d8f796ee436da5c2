"""Validation of an SB3 checkpoint ``.zip`` without unpickling anything.

`read_checkpoint` (used by `swarmzoo.baselines.learned_actor.TorchActor` and
`swarmzoo.training.checkpoints`) checks the whole file before anything is built from it, and every
failure is a ``ValueError`` naming the file and the entry. Limits: the file at most
`MAX_FILE_BYTES`, at most `MAX_ENTRIES` entries, each entry's *declared* uncompressed size at most
`MAX_ENTRY_BYTES` and their sum at most `MAX_TOTAL_BYTES` (checked before inflating: a zip bomb is
refused unread; an entry that inflates past its declared size fails its CRC), only stored or
deflated, unencrypted entries, known SB3 entry names, no name twice. ``data`` is UTF-8 JSON (an
object, at most `MAX_DATA_BYTES`). Each ``.pth`` entry is a torch zip archive of stored entries,
read with ``torch.load(weights_only=True)`` (a pickle payload is refused, nothing executes);
``policy.pth`` must be a flat mapping of string keys to finite float32 tensors.
"""

from __future__ import annotations

import io
import json
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


def checkpoint_error(path: Path, msg: str) -> ValueError:
    """The `ValueError` of a bad checkpoint: ``msg`` after the (shortened) file name."""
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
        raise checkpoint_error(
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
                    raise checkpoint_error(
                        path, f"entry {info.filename!r} inflates past its declared size"
                    )
    except (
        zipfile.BadZipFile,
        zlib.error,
        EOFError,
        OSError,
        NotImplementedError,
        RuntimeError,
    ) as exc:
        raise checkpoint_error(
            path, f"entry {info.filename!r} is corrupt ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    if len(out) != info.file_size:
        raise checkpoint_error(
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
        raise checkpoint_error(
            path, f"is a corrupt zip ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_ENTRIES:
            raise checkpoint_error(path, f"{len(infos)} entries; at most {MAX_ENTRIES} allowed")
        names = [i.filename for i in infos]
        for entry in REQUIRED_ENTRIES:
            if entry not in names:
                raise checkpoint_error(
                    path, f"lacks SB3's {entry!r} entry (has {sorted(names)[:16]})"
                )
        if len(set(names)) != len(names):
            raise checkpoint_error(path, "an entry name appears twice")
        total = 0
        for i in infos:
            if i.filename not in SB3_ENTRIES:
                raise checkpoint_error(
                    path,
                    f"unexpected entry {i.filename[:100]!r}; allowed entries: {list(SB3_ENTRIES)}",
                )
            if i.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise checkpoint_error(
                    path,
                    f"entry {i.filename!r} uses compression method "
                    f"{i.compress_type}; allowed: stored or deflated",
                )
            if i.flag_bits & 0x1:
                raise checkpoint_error(path, f"entry {i.filename!r} is encrypted")
            limit = MAX_DATA_BYTES if i.filename == "data" else MAX_ENTRY_BYTES
            if i.file_size > limit:
                raise checkpoint_error(
                    path,
                    f"entry {i.filename!r} declares {i.file_size} bytes "
                    f"uncompressed; the limit is {limit}",
                )
            total += i.file_size
        if total > MAX_TOTAL_BYTES:
            raise checkpoint_error(
                path,
                f"entries declare {total} bytes uncompressed in all; the limit is "
                f"{MAX_TOTAL_BYTES} (a zip bomb?)",
            )
        return {i.filename: _read_entry(zf, i, path) for i in infos}


def _parse_data(raw: bytes, path: Path) -> dict:
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise checkpoint_error(
            path, f"'data' is not valid JSON ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    if not isinstance(data, dict):
        raise checkpoint_error(path, f"'data' is not a JSON object (got {type(data).__name__})")
    return data


def _torch_load(raw: bytes, name: str, path: Path) -> Any:
    """``torch.load(weights_only=True)`` of a torch zip archive of stored entries."""
    import torch

    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:
            infos = inner.infolist()
            if len(infos) > MAX_TENSOR_ENTRIES + 16:
                raise checkpoint_error(path, f"entry {name!r}: {len(infos)} records, too many")
            for i in infos:
                if i.compress_type != zipfile.ZIP_STORED or i.file_size > len(raw):
                    raise checkpoint_error(
                        path,
                        f"entry {name!r}: record {i.filename[:80]!r} is compressed "
                        "or larger than the entry; a torch archive stores records",
                    )
    except zipfile.BadZipFile:
        raise checkpoint_error(
            path, f"entry {name!r} is not a torch zip archive (torch.save format)"
        ) from None
    try:
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - UnpicklingError (a pickle payload), corrupt data
        raise checkpoint_error(
            path,
            f"entry {name!r} is not a plain tensor file ({type(exc).__name__}: "
            f"{str(exc)[:200]}); only tensors and plain containers are read, "
            "nothing is unpickled",
        ) from None


def _check_state_dict(sd: Any, path: Path) -> dict:
    import torch

    if not isinstance(sd, dict):
        raise checkpoint_error(
            path, f"'policy.pth' must hold a mapping of names to tensors, got {type(sd).__name__}"
        )
    if len(sd) > MAX_TENSOR_ENTRIES:
        raise checkpoint_error(
            path, f"'policy.pth' holds {len(sd)} tensors; at most {MAX_TENSOR_ENTRIES}"
        )
    for k, v in sd.items():
        if not isinstance(k, str):
            raise checkpoint_error(path, f"'policy.pth' key {str(k)[:60]!r} is not a string")
        if not isinstance(v, torch.Tensor):
            raise checkpoint_error(
                path, f"'policy.pth' entry {k[:80]!r} is a {type(v).__name__}, not a tensor"
            )
        if v.dtype != torch.float32:
            raise checkpoint_error(
                path, f"'policy.pth' entry {k[:80]!r} has dtype {v.dtype}; float32 expected"
            )
        if v.layout != torch.strided or v.is_sparse or v.is_quantized:
            raise checkpoint_error(path, f"'policy.pth' entry {k[:80]!r} is not a dense tensor")
        if not bool(torch.isfinite(v).all()):
            raise checkpoint_error(path, f"'policy.pth' entry {k[:80]!r} holds NaN or inf")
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
                raise checkpoint_error(
                    path, f"entry {name!r} must hold a mapping, got {type(obj).__name__}"
                )
    return CheckpointContents(path, data, sd, entries)
