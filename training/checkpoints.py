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

Validation before loading, each failure a ``ValueError`` naming the file and the problem: the
whole archive is checked by `swarmzoo.baselines.sb3_checkpoint.read_checkpoint` (size limits and
declared uncompressed sizes before inflating, known entries, CRCs, ``data`` a JSON object, every
``.pth`` a plain tensor archive read with ``weights_only=True``, ``policy.pth`` a mapping of names
to finite float32 tensors); the observation and action spaces match the expected ones (compared
through SB3's own readable space description, so no unpickling is needed to compare); the
weights fit the network (SB3's exact-match load; a missing, extra or misshapen tensor). SB3 is
then given the validated bytes (an in-memory copy), never the file again.
"""

from __future__ import annotations

import json
import re
import zipfile
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from swarmzoo.baselines.sb3_checkpoint import CheckpointContents, read_checkpoint

ALGOS = ("ppo", "masked_ppo", "maskable_ppo", "mappo")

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
    """The SB3 algorithm class for ``algo`` (``"ppo"``, ``"masked_ppo"`` or
    ``"maskable_ppo"``)."""
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    if algo in ("masked_ppo", "mappo"):
        from swarmzoo.training.masked_ppo import MaskedPPO

        return MaskedPPO
    if algo == "maskable_ppo":
        from sb3_contrib import MaskablePPO

        return MaskablePPO
    raise ValueError(f"algo: {algo!r} is not one of {ALGOS}")


def _policy_class(algo: str) -> type:
    if algo == "mappo":
        from swarmzoo.training.mappo import CentralCriticPolicy

        return CentralCriticPolicy
    if algo in ("ppo", "masked_ppo"):
        from stable_baselines3.common.policies import ActorCriticPolicy

        return ActorCriticPolicy
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    return MaskableActorCriticPolicy


def save_checkpoint(model: Any, path: str | Path) -> Path:
    """Save ``model`` (an SB3 algorithm) to ``path`` (``.zip``), creating the folder.

    The file is made reproducible: SB3 stores the wall-clock start time and each episode's
    wall time (``ep_info_buffer[i]["t"]``), and zip entries carry the time they were written;
    those are saved as 0 and 1980-01-01, so the same run writes the same bytes.
    """
    path = Path(path)
    if path.suffix != ".zip":
        raise ValueError(f"checkpoint path must end in .zip, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    buf, start = getattr(model, "ep_info_buffer", None), getattr(model, "start_time", None)
    if buf is not None:
        model.ep_info_buffer = deque(
            ({k: v for k, v in e.items() if k != "t"} for e in buf), maxlen=buf.maxlen
        )
    model.start_time = 0
    try:
        model.save(path)
    finally:
        model.ep_info_buffer, model.start_time = buf, start
    _normalise_zip(path)
    return path


def _normalise_zip(path: Path) -> None:
    """Rewrite the zip with fixed entry times (same names, order and contents)."""
    with zipfile.ZipFile(path) as z:
        entries = [(i.filename, z.read(i)) for i in z.infolist()]
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)


def describe_space(space: spaces.Space) -> dict[str, Any]:
    """SB3's readable description of a space (the non-pickled fields of its ``data`` entry)."""
    from stable_baselines3.common.save_util import data_to_json

    entry = json.loads(data_to_json({"space": space}))["space"]
    return {k: v for k, v in entry.items() if k not in _IGNORED_FIELDS} | {
        ":type:": entry.get(":type:")
    }


def _check_space(name: str, entry: Any, expected: spaces.Space) -> None:
    if not isinstance(entry, dict):
        raise ValueError(f"checkpoint {name}: missing or not a serialized space")  # noqa: TRY004
    want = describe_space(expected)
    got = {k: v for k, v in entry.items() if k not in _IGNORED_FIELDS} | {
        ":type:": entry.get(":type:")
    }
    diff = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
    if diff:
        detail = ", ".join(f"{k}: file {got.get(k)!r} vs expected {want.get(k)!r}" for k in diff)
        raise ValueError(f"checkpoint {name} does not match the expected space ({detail})")


def read_data(path: str | Path) -> dict[str, Any]:
    """The parsed ``data`` JSON of a checkpoint after the full structural checks (no unpickling)."""
    return read_checkpoint(path).data


#: Rollout-buffer budget of a loaded model: n_steps * n_envs transitions and their bytes.
MAX_ROLLOUT_TRANSITIONS = 2**20
MAX_ROLLOUT_BYTES = 512 * 1024 * 1024
MAX_LAYER_WIDTH = 8192
MAX_LAYERS = 16
_POLICY_KWARGS = (
    "net_arch",
    "ortho_init",
    "log_std_init",
    "squash_output",
    "full_std",
    "use_expln",
    "share_features_extractor",
    "normalize_images",
    "actor_dim",
)


def _widths(sd: dict, prefix: str) -> list[int]:
    out = []
    for k in sorted(
        (k for k in sd if re.fullmatch(rf"{prefix}\.\d+\.weight", k)),
        key=lambda k: int(k.split(".")[-2]),
    ):
        out.append(int(sd[k].shape[0]))
    return out


def _check_hyperparameters(
    ck: CheckpointContents, observation_space: spaces.Space, action_space: spaces.Space
) -> None:
    """What SB3 builds from ``data`` before loading weights stays small and fits the weights:
    ``net_arch`` matches the state dict's layer widths, the rollout buffer fits its budget."""
    data, sd = ck.data, ck.state_dict

    def fail(msg: str) -> ValueError:
        return ValueError(f"checkpoint {str(ck.path)[:200]!r}: {msg}")

    pk = data.get("policy_kwargs", {})
    if pk is None:
        pk = {}
    if not isinstance(pk, dict):
        raise fail(f"'data' policy_kwargs must be a JSON object, got {type(pk).__name__}")
    if ":serialized:" not in pk:
        bad = [k for k in pk if k not in _POLICY_KWARGS]
        if bad:
            raise fail(
                f"policy_kwargs keys {str(bad)[:200]} not supported; allowed: "
                f"{list(_POLICY_KWARGS)}"
            )
        arch = pk.get("net_arch", None)
        if arch is not None:
            pi, vf = (arch.get("pi"), arch.get("vf")) if isinstance(arch, dict) else (arch, arch)
            for name, widths, prefix in (
                ("pi", pi, "mlp_extractor.policy_net"),
                ("vf", vf, "mlp_extractor.value_net"),
            ):
                ok = (
                    isinstance(widths, list)
                    and len(widths) <= MAX_LAYERS
                    and all(
                        isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_LAYER_WIDTH
                        for w in widths
                    )
                )
                if not ok:
                    raise fail(
                        f"policy_kwargs net_arch {name} must be a list of at most "
                        f"{MAX_LAYERS} ints in [1, {MAX_LAYER_WIDTH}], got "
                        f"{str(widths)[:100]}"
                    )
                if widths != _widths(sd, prefix):
                    raise fail(
                        f"weights do not fit the policy: net_arch {name} {widths} does "
                        f"not match the layers of policy.pth ({_widths(sd, prefix)})"
                    )
    counts = {}
    for k in ("n_steps", "n_envs", "batch_size", "n_epochs"):
        v = data.get(k, 1)
        if not (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 2**31):
            raise fail(f"'data' {k} must be an int in [1, 2**31], got {str(v)[:60]}")
        counts[k] = v
    n = counts["n_steps"] * counts["n_envs"]
    per = 4 * (
        int(np.prod(observation_space.shape or (1,)))
        + 2 * int(np.prod(action_space.shape or (1,)))
        + 8
    )
    if n > MAX_ROLLOUT_TRANSITIONS or n * per > MAX_ROLLOUT_BYTES:
        raise fail(
            f"n_steps * n_envs = {n} transitions (~{n * per // 2**20} MiB of rollout "
            f"buffer); the budget is {MAX_ROLLOUT_TRANSITIONS} transitions and "
            f"{MAX_ROLLOUT_BYTES // 2**20} MiB"
        )


def _validate(
    path: str | Path, observation_space: spaces.Space, action_space: spaces.Space
) -> CheckpointContents:
    ck = read_checkpoint(path)
    for name, space in (("observation_space", observation_space), ("action_space", action_space)):
        try:
            _check_space(name, ck.data.get(name), space)
        except ValueError as exc:
            raise ValueError(f"checkpoint {str(ck.path)[:200]!r}: {exc}") from None
    _check_hyperparameters(ck, observation_space, action_space)
    return ck


def validate_checkpoint(
    path: str | Path, observation_space: spaces.Space, action_space: spaces.Space
) -> dict[str, Any]:
    """Check ``path`` without unpickling; return its ``data`` JSON. Raises ``ValueError``."""
    return _validate(path, observation_space, action_space).data


def _schedule_value(entry: Any, default: float) -> float:
    text = json.dumps(entry)[:100_000]
    found = re.search(r"ConstantSchedule\(val=([0-9.eE+-]{1,40})\)", text)
    try:
        v = float(found.group(1)) if found else default
    except ValueError:
        return default
    return v if 0.0 < v < 10.0 else default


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
        algo: ``"ppo"``, ``"masked_ppo"`` or ``"maskable_ppo"``.
        observation_space, action_space: what the caller's env uses; must match the file's.
        env: optional env to attach (needed to continue training).
        device: torch device.
        kwargs: attributes to set on the loaded model (e.g. ``tensorboard_log``).
    """
    cls = algo_class(algo)
    ck = _validate(path, observation_space, action_space)
    custom = trusted_objects(ck.data, algo, observation_space, action_space)
    try:
        return cls.load(ck.as_zip(), env=env, device=device, custom_objects=custom, **kwargs)
    except RuntimeError as exc:  # state-dict mismatch, unreadable tensors
        raise ValueError(
            f"checkpoint {str(path)[:200]!r}: weights do not fit the policy ({str(exc)[:300]})"
        ) from None
    except (
        zipfile.BadZipFile,
        EOFError,
        KeyError,
        json.JSONDecodeError,
        TypeError,
        AttributeError,
        IndexError,
    ) as exc:
        raise ValueError(
            f"checkpoint {str(path)[:200]!r} does not fit the {algo} policy "
            f"({type(exc).__name__}: {str(exc)[:300]})"
        ) from None
