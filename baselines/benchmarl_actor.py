"""A BenchMARL-trained team (MAPPO or IPPO, ``python -m swarmzoo.integrations.benchmarl_train``)
as a registry policy: its exported actors evaluated in plain torch.

The export is a folder (`CARD`, one actor file per group, the learning curve): the card says how
it was trained (algorithm, scenario, ``comm_dim``, env overrides, frames) and which actor file
each group has: ``uav`` (one network shared by every drone) and, when the station talked in
training, ``gcs``. Evaluate it under the policy name ``benchmarl:<folder>``
(`swarmzoo.baselines.registry.BENCHMARL_PREFIX`; `benchmarl_policy_name` makes it), which
``make_team`` builds in any process, the isolated parties' worker processes included:

    run_episode(benchmarl_policy_name("runs/mappo"), "ladder_1_find_6x6", 0, isolation="process")

**An actor file** (`FORMAT`) is a ``torch.save`` dict of plain tensors, ints and strings, read
with ``torch.load(weights_only=True)``: the MLP's ``(weight, bias)`` layers, the activation
between them (none after the last), the group's observation and action sizes, the action
bounds and the distribution. The network outputs ``2 * act_dim`` values: the Gaussian's
``loc`` then its scale (BenchMARL's ``NormalParamExtractor`` splits the output in halves). The
deterministic action (BenchMARL's under ``ExplorationType.DETERMINISTIC``) is, for
``"tanh_normal"`` (TorchRL's ``TanhNormal``, BenchMARL's default ``use_tanh_normal: true``),
``tanh(loc)`` clamped to ``1 - eps`` (float32 resolution, TorchRL's safe tanh) and mapped
affinely onto ``[low, high]`` where those are not ``[-1, 1]``; for ``"normal"``
(``IndependentNormal``) ``loc`` itself (the env clips moves and comm floats to [-1, 1]).

**What each party sees**: its own observation only, the same vector BenchMARL's actor read in
training: a drone's PettingZoo observation is its row of ``("uav", "observation")`` (onboard
values, then one comm slot per other party when ``comm_dim > 0``), the station's is
``("gcs", "observation")``. A drone returns its move command then its comm floats; the station
its comm floats, or it is silent (`swarmzoo.baselines.protocol.SilentStation`) when the export
has no ``gcs`` actor. The team's env options are the card's ``comm_dim`` (and ``packets`` where
training set it); other training overrides (``max_steps``, ``station="none"``...) are the
scenario's and must be passed again, and an observation of another size is refused at reset.

Every file is validated (missing, too large, not this format, bad shapes, NaN weights, sizes
that disagree with the card or the env) with a ValueError or FileNotFoundError naming it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.protocol import Team, action_dim
from swarmzoo.baselines.registry import BENCHMARL_PREFIX
from swarmzoo.envs.channel import packet_out_size

#: The actor files' format tag; the card's name in an export folder.
FORMAT = "swarmzoo-benchmarl-actor-v1"
CARD = "card.json"
#: Activations an actor may name (``torch.nn.functional`` names) and its distributions.
ACTIVATIONS = ("tanh", "relu", "elu", "silu", "gelu", "sigmoid", "leaky_relu")
DISTRIBUTIONS = ("tanh_normal", "normal")
#: The groups a card may list (TorchRL's group names of `swarmzoo.integrations.torchrl_native`).
GROUPS = ("uav", "gcs")
_MAX_BYTES = 256 * 2**20


def _bad(path: Path, why: str) -> ValueError:
    return ValueError(f"{path}: {why}")


def _int(header: dict, key: str, path: Path) -> int:
    v = header.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 1_000_000:
        raise _bad(path, f"{key} must be a positive int, got {str(v)[:40]!r}")
    return v


class BenchmarlActor:
    """One group's exported actor: ``act(obs)`` is BenchMARL's deterministic action."""

    def __init__(self, path: str | Path) -> None:
        import torch

        self._torch = torch
        path = self.path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"BenchMARL actor file not found: {path}")
        if path.stat().st_size > _MAX_BYTES:
            raise _bad(path, f"larger than {_MAX_BYTES} bytes; not an exported actor")
        try:
            d = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # noqa: BLE001 - any unreadable file is a bad export
            raise _bad(path, f"not a BenchMARL actor export ({type(e).__name__}: {e})") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise _bad(path, f"format is not {FORMAT!r}")
        self.group = d.get("group")
        if self.group not in GROUPS:
            raise _bad(path, f"group must be one of {GROUPS}, got {str(self.group)[:40]!r}")
        self.obs_dim, self.act_dim = _int(d, "obs_dim", path), _int(d, "act_dim", path)
        self.activation = d.get("activation")
        if self.activation not in ACTIVATIONS:
            raise _bad(path, f"activation must be one of {ACTIVATIONS}")
        self.distribution = d.get("distribution")
        if self.distribution not in DISTRIBUTIONS:
            raise _bad(path, f"distribution must be one of {DISTRIBUTIONS}")
        self.layers = self._layers(d.get("layers"), path)
        self.low, self.high = (self._bound(d, k, path) for k in ("low", "high"))
        if not bool((self.low < self.high).all()):
            raise _bad(path, "action bounds: low must be < high")
        self._affine = bool((self.low != -1).any() or (self.high != 1).any())
        self._act = getattr(torch.nn.functional, self.activation)

    def _layers(self, layers: Any, path: Path) -> list:
        torch = self._torch
        if not isinstance(layers, list) or not 1 <= len(layers) <= 64:
            raise _bad(path, "layers must be a list of 1 to 64 (weight, bias) pairs")
        out, width = [], self.obs_dim
        for i, layer in enumerate(layers):
            if not isinstance(layer, dict):
                raise _bad(path, f"layer {i}: expected a dict of weight and bias")
            w, b = layer.get("weight"), layer.get("bias")
            ok = (
                isinstance(w, torch.Tensor)
                and isinstance(b, torch.Tensor)
                and w.dtype == b.dtype == torch.float32
                and w.ndim == 2
                and w.shape[1] == width
                and tuple(b.shape) == (w.shape[0],)
            )
            if not ok:
                raise _bad(
                    path,
                    f"layer {i}: expected float32 weight (h, {width}) and bias (h,), got "
                    f"{getattr(w, 'shape', None)} and {getattr(b, 'shape', None)}",
                )
            if not (torch.isfinite(w).all() and torch.isfinite(b).all()):
                raise _bad(path, f"layer {i} holds NaN or inf")
            out.append((w, b))
            width = w.shape[0]
        if width != 2 * self.act_dim:
            raise _bad(
                path,
                f"the last layer has {width} outputs, expected 2 x act_dim = {2 * self.act_dim}",
            )
        return out

    def _bound(self, d: dict, key: str, path: Path):
        torch = self._torch
        v = d.get(key)
        if (
            not isinstance(v, torch.Tensor)
            or tuple(v.shape) != (self.act_dim,)
            or v.dtype != torch.float32
            or not torch.isfinite(v).all()
        ):
            raise _bad(path, f"{key} must be {self.act_dim} finite float32 action bounds")
        return v

    def forward(self, obs: Any):
        """The deterministic action (torch) of observations ``(..., obs_dim)`` (torch)."""
        torch = self._torch
        x = obs
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            x = torch.nn.functional.linear(x, w, b)
            if i < last:
                x = self._act(x)
        loc = x[..., : self.act_dim]
        if self.distribution == "normal":
            return loc
        lim = 1.0 - torch.finfo(loc.dtype).resolution
        y = loc.tanh().clamp(-lim, lim)
        if self._affine:
            y = (self.high + self.low) / 2 + (self.high - self.low) / 2 * y
        return y

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action (float32 numpy) of one observation or a batch."""
        torch = self._torch
        x = np.asarray(obs, dtype=np.float32)
        if x.shape[-1:] != (self.obs_dim,):
            raise ValueError(
                f"{self.path}: trained on {self.group} observations of size {self.obs_dim}, "
                f"got shape {x.shape}"
            )
        with torch.inference_mode():
            return self.forward(torch.from_numpy(x)).numpy().astype(np.float32)


class BenchmarlExport:
    """An export folder: its card and its groups' actors (validated on construction)."""

    def __init__(self, folder: str | Path) -> None:
        folder = self.folder = Path(folder)
        card = folder / CARD
        if not folder.is_dir():
            raise FileNotFoundError(f"BenchMARL export folder not found: {folder}")
        if not card.is_file():
            raise FileNotFoundError(f"BenchMARL export card not found: {card}")
        try:
            self.card = json.loads(card.read_text(encoding="utf-8"))
        except (ValueError, OSError) as e:
            raise _bad(card, f"not a JSON card ({e})") from None
        groups = self.card.get("groups") if isinstance(self.card, dict) else None
        if not isinstance(groups, dict) or "uav" not in groups or set(groups) - set(GROUPS):
            raise _bad(card, f"groups must map 'uav' (and optionally 'gcs') to actors: {groups!r}")
        comm = self.card.get("comm_dim")
        if isinstance(comm, bool) or not isinstance(comm, int) or comm < 0:
            raise _bad(card, f"comm_dim must be an int >= 0, got {comm!r}")
        self.comm_dim = comm
        env_config = self.card.get("env_config", {})
        if not isinstance(env_config, dict):
            raise _bad(card, "env_config must be a mapping")
        self.packets = bool(env_config.get("packets", False))
        self.actors: dict[str, BenchmarlActor] = {}
        for g, spec in groups.items():
            if not isinstance(spec, dict) or not isinstance(spec.get("file"), str):
                raise _bad(card, f"groups.{g}.file must be a file name")
            actor = BenchmarlActor(folder / Path(spec["file"]).name)
            for key in ("obs_dim", "act_dim"):
                if spec.get(key) != getattr(actor, key):
                    raise _bad(
                        actor.path,
                        f"{key} {getattr(actor, key)}, but the card says {spec.get(key)!r}",
                    )
            if actor.group != g:
                raise _bad(actor.path, f"holds group {actor.group!r}, the card lists it as {g!r}")
            self.actors[g] = actor

    def overrides_hint(self) -> str:
        """The training overrides, for error messages."""
        return f"comm_dim={self.comm_dim}, env_config={self.card.get('env_config', {})}"


def _check(actor: BenchmarlActor, export: BenchmarlExport, obs: np.ndarray, act: int, who: str):
    size = int(np.asarray(obs).reshape(-1).shape[0])
    if size != actor.obs_dim or act != actor.act_dim:
        raise ValueError(
            f"{actor.path}: the {actor.group} actor maps observations of size {actor.obs_dim} "
            f"to {actor.act_dim} action components, but this env gives the {who} {size} and "
            f"takes {act} (train and evaluate with the same overrides: {export.overrides_hint()})"
        )


class BenchmarlDrone:
    """One drone flown by the export's ``uav`` actor (a `PartyPolicy`)."""

    def __init__(self, export: BenchmarlExport) -> None:
        self.export, self.actor = export, export.actors["uav"]

    def reset(self, brief: Any, observation: np.ndarray, info: dict[str, Any]) -> None:
        ch = brief.comms
        act = action_dim(brief) + ch.comm_dim + packet_out_size(ch)
        _check(self.actor, self.export, observation, act, "drone")

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self.actor.act(observation)


class BenchmarlStation:
    """The ground station run by the export's ``gcs`` actor (a `PartyPolicy`)."""

    def __init__(self, export: BenchmarlExport) -> None:
        self.export, self.actor = export, export.actors["gcs"]

    def reset(self, brief: Any, observation: np.ndarray, info: dict[str, Any]) -> None:
        ch = brief.comms
        _check(self.actor, self.export, observation, ch.comm_dim + packet_out_size(ch, True), "gcs")

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self.actor.act(observation)


def benchmarl_team(folder: str | Path, name: str | None = None) -> Team:
    """The `Team` of the export in ``folder`` (validated now)."""
    export = BenchmarlExport(folder)
    options: dict[str, Any] = {"comm_dim": export.comm_dim}
    if export.packets:
        options["packets"] = True
    station = (lambda seed: BenchmarlStation(export)) if "gcs" in export.actors else None
    return Team(
        name or benchmarl_policy_name(folder),
        lambda agent, seed: BenchmarlDrone(export),
        station,
        options,
    )


def benchmarl_policy_name(folder: str | Path) -> str:
    """The policy name of the export in ``folder``: ``benchmarl:<absolute folder>``."""
    return BENCHMARL_PREFIX + str(Path(folder).resolve())


def make_benchmarl_policy(path: str | Path | None = None, name: str | None = None, **kwargs):
    """Registry factory: ``path`` is an export folder; returns its `benchmarl_team`."""
    if path is None or not str(path):
        raise ValueError("make_benchmarl_policy: path (a BenchMARL export folder) is required")
    if kwargs:
        raise ValueError(f"make_benchmarl_policy: unknown arguments {sorted(kwargs)}")
    return benchmarl_team(path, name)
