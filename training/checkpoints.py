"""Save, validate and load SB3 checkpoints without unpickling anything from the file.

An SB3 ``.zip`` holds ``data`` (JSON: hyperparameters; objects JSON cannot hold are base64
cloudpickle blobs marked ``":serialized:"``), ``policy.pth`` (the network's state dict) and
optionally ``policy.optimizer.pth`` / ``pytorch_variables.pth``.

What is unpickled on load: **nothing from the file**. SB3 reads the ``.pth`` entries with
``torch.load(..., weights_only=True)`` (tensors and plain containers only), and for every
``":serialized:"`` entry of ``data`` this module passes a trusted replacement through SB3's
``custom_objects`` (which SB3 then uses instead of calling ``cloudpickle.loads``):
the policy class of the requested algorithm, the *expected* observation/action spaces, fresh
values for the training-loop state (last observation, episode buffers, rollout buffer class,
schedules, which SB3 rebuilds). A checkpoint carrying any other pickled entry is refused.

Validation before loading, each failure a ``ValueError`` naming the problem: the file exists and
is a zip; it has SB3's ``data`` and ``policy.pth`` entries; ``data`` is JSON; its observation and
action spaces match the expected ones (compared through SB3's own readable space description,
so no unpickling is needed to compare); the weights fit the network (shape mismatch).
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from typing import Any

from gymnasium import spaces

ALGOS = ("ppo", "maskable_ppo")

#: Serialized ``data`` entries that are training-loop state; SB3 rebuilds them (set to None).
_REBUILT = (
    "_last_obs",
    "_last_episode_starts",
    "_last_original_obs",
    "ep_info_buffer",
    "ep_success_buffer",
    "rollout_buffer_class",
    "lr_schedule",
)
_SCHEDULES = ("clip_range", "clip_range_vf")
_IGNORED_FIELDS = (":serialized:", "_np_random", ":type:")


def algo_class(algo: str) -> type:
    """The SB3 algorithm class for ``algo`` (``"ppo"`` or ``"maskable_ppo"``)."""
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    if algo == "maskable_ppo":
        from sb3_contrib import MaskablePPO

        return MaskablePPO
    raise ValueError(f"algo: {algo!r} is not one of {ALGOS}")


def _policy_class(algo: str) -> type:
    if algo == "ppo":
        from stable_baselines3.common.policies import ActorCriticPolicy

        return ActorCriticPolicy
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    return MaskableActorCriticPolicy


def save_checkpoint(model: Any, path: str | Path) -> Path:
    """Save ``model`` (an SB3 algorithm) to ``path`` (``.zip``), creating the folder."""
    path = Path(path)
    if path.suffix != ".zip":
        raise ValueError(f"checkpoint path must end in .zip, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    return path


def describe_space(space: spaces.Space) -> dict[str, Any]:
    """SB3's readable description of a space (the non-pickled fields of its ``data`` entry)."""
    from stable_baselines3.common.save_util import data_to_json

    entry = json.loads(data_to_json({"space": space}))["space"]
    return {k: v for k, v in entry.items() if k not in _IGNORED_FIELDS} | {
        ":type:": entry.get(":type:")
    }


def _check_space(name: str, entry: Any, expected: spaces.Space) -> None:
    if not isinstance(entry, dict):
        raise ValueError(f"checkpoint {name}: missing or not a serialized space")
    want = describe_space(expected)
    got = {k: v for k, v in entry.items() if k not in _IGNORED_FIELDS} | {
        ":type:": entry.get(":type:")
    }
    diff = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
    if diff:
        detail = ", ".join(f"{k}: file {got.get(k)!r} vs expected {want.get(k)!r}" for k in diff)
        raise ValueError(f"checkpoint {name} does not match the expected space ({detail})")


def read_data(path: str | Path) -> dict[str, Any]:
    """The parsed ``data`` JSON of a checkpoint after the structural checks (no unpickling)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"checkpoint {str(path)!r} does not exist")
    if not path.is_file():
        raise ValueError(f"checkpoint {str(path)!r} is not a file")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"checkpoint {str(path)!r} is not a zip file (corrupt or wrong format)")
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            for entry in ("data", "policy.pth"):
                if entry not in names:
                    raise ValueError(
                        f"checkpoint {str(path)!r} lacks SB3's {entry!r} entry (has {sorted(names)})"
                    )
            bad = zf.testzip()
            if bad is not None:
                raise ValueError(f"checkpoint {str(path)!r}: entry {bad!r} is corrupt (CRC)")
            raw = zf.read("data")
    except zipfile.BadZipFile as exc:
        raise ValueError(f"checkpoint {str(path)!r} is a corrupt zip: {exc}") from None
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"checkpoint {str(path)!r}: 'data' is not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"checkpoint {str(path)!r}: 'data' is not a JSON object")
    return data


def validate_checkpoint(
    path: str | Path, observation_space: spaces.Space, action_space: spaces.Space
) -> dict[str, Any]:
    """Check ``path`` without unpickling; return its ``data`` JSON. Raises ``ValueError``."""
    data = read_data(path)
    _check_space("observation_space", data.get("observation_space"), observation_space)
    _check_space("action_space", data.get("action_space"), action_space)
    return data


def _schedule_value(entry: Any, default: float) -> float:
    text = json.dumps(entry)
    found = re.search(r"ConstantSchedule\(val=([0-9.eE+-]+)\)", text)
    return float(found.group(1)) if found else default


def trusted_objects(
    data: dict[str, Any], algo: str, observation_space: spaces.Space, action_space: spaces.Space
) -> dict[str, Any]:
    """``custom_objects`` replacing every pickled entry of ``data``; refuses unknown ones."""
    objs: dict[str, Any] = {
        "policy_class": _policy_class(algo),
        "observation_space": observation_space,
        "action_space": action_space,
    }
    for key, value in data.items():
        if not (isinstance(value, dict) and ":serialized:" in value) or key in objs:
            continue
        if key in _REBUILT:
            objs[key] = None
        elif key in _SCHEDULES:
            objs[key] = _schedule_value(value, 0.2) if key == "clip_range" else None
        else:
            raise ValueError(
                f"checkpoint entry {key!r} is a pickled object this loader does not trust; "
                f"trusted pickled entries: {sorted(set(objs) | set(_REBUILT) | set(_SCHEDULES))}"
            )
    return objs


def load_checkpoint(
    path: str | Path,
    algo: str,
    observation_space: spaces.Space,
    action_space: spaces.Space,
    env: Any = None,
    device: str = "cpu",
    **kwargs: Any,
) -> Any:
    """Validate then load an SB3 checkpoint (see the module docstring for what is trusted).

    Args:
        path: the ``.zip``.
        algo: ``"ppo"`` or ``"maskable_ppo"``.
        observation_space, action_space: what the caller's env uses; must match the file's.
        env: optional env to attach (needed to continue training).
        device: torch device.
        kwargs: attributes to set on the loaded model (e.g. ``tensorboard_log``).
    """
    cls = algo_class(algo)
    data = validate_checkpoint(path, observation_space, action_space)
    custom = trusted_objects(data, algo, observation_space, action_space)
    try:
        return cls.load(path, env=env, device=device, custom_objects=custom, **kwargs)
    except RuntimeError as exc:  # state-dict mismatch, unreadable tensors
        raise ValueError(f"checkpoint {str(path)!r}: weights do not fit the policy ({exc})") from None
    except (zipfile.BadZipFile, EOFError, KeyError, json.JSONDecodeError) as exc:
        raise ValueError(f"checkpoint {str(path)!r} is corrupt: {exc}") from None
