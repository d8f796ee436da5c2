"""``mappo_e2e``: one shared network flies every drone, end to end, with no planner.

Each drone's action is the deterministic output (the Gaussian mean) of the MAPPO actor trained
by ``swarmzoo-train mappo_explore`` / ``mappo_find_target`` (`swarmzoo.training.mappo`), applied
to that drone's own features (`swarmzoo.baselines.e2e_features`: its onboard observation, its
clock and its takeoff point from the brief). No GMP, no AMP, no channel, no path planner, no
global state. The network is chosen by the brief's mission kind: the Explore actor (trained on
``explore_20x30``) or the Find Target actor (trained on ``find_target_20x20``); on other
scenarios of the same mission it flies as it is (whatever it achieves there is its result).

The checkpoints are SB3 ``.zip`` files of the centralised-critic policy; only the actor's
weights are read, in plain torch (`swarmzoo.baselines.learned_actor.TorchActor`), so
evaluation needs neither SB3 nor the critic.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.e2e_features import e2e_features, n_e2e_features
from swarmzoo.baselines.learned_actor import TorchActor, check_checkpoint_file
from swarmzoo.baselines.protocol import action_dim
from swarmzoo.envs.brief import MissionBrief

_DIR = importlib.resources.files("swarmzoo.training") / "checkpoints"
#: The shipped actors, by mission kind.
CHECKPOINTS = {
    "explore": _DIR / "mappo_explore.zip",
    "find_target": _DIR / "mappo_find_target.zip",
}


@functools.lru_cache(maxsize=8)
def _actor(path: str, actor_dim: int, act_dim: int) -> TorchActor:
    return TorchActor.load(path, actor_dim, "box", act_dim, actor_prefix=True)


class MappoE2EPolicy:
    """The end-to-end policy (see the module docstring).

    Args:
        seed: unused (the actor is deterministic); kept for the registry's signature.
        checkpoints: ``{"explore": PATH, "find_target": PATH}`` to replace the shipped actors.
    """

    name = "mappo_e2e"

    def __init__(self, seed: int = 0, checkpoints: dict[str, str | Path] | None = None) -> None:
        self.seed = int(seed)
        paths = dict(CHECKPOINTS)
        for mission, p in (checkpoints or {}).items():
            if mission not in CHECKPOINTS:
                raise ValueError(
                    f"mappo_e2e: checkpoints key {mission!r} is not one of {sorted(CHECKPOINTS)}"
                )
            check_checkpoint_file(p)  # fail at construction, not at the first reset
            paths[mission] = p
        self.paths = paths
        self._actor: TorchActor | None = None
        self._brief: MissionBrief | None = None
        self._home: dict[str, np.ndarray] = {}

    def reset(self, brief: MissionBrief, observations: dict, infos: dict) -> None:
        if brief.mode != "2.5d":
            raise ValueError("mappo_e2e: trained in 2.5D mode (4-d actions); got mode 2d")
        lay = brief.obs_layout
        self._actor = _actor(str(self.paths[brief.mission]), n_e2e_features(lay), action_dim(brief))
        self._brief = brief
        self._home = {
            a: np.asarray(p, dtype=np.float64)
            for a, p in zip(brief.agents, brief.takeoff_points, strict=True)
        }

    def act(self, observations: dict[str, np.ndarray], infos: dict) -> dict[str, np.ndarray]:
        if self._actor is None or self._brief is None:
            raise RuntimeError("mappo_e2e: act() before reset()")
        if not observations:
            return {}
        agents = list(observations)
        obs = np.stack([observations[a] for a in agents])
        home = np.stack([self._home[a] for a in agents])
        feats = e2e_features(obs, home, self._brief, self._brief.obs_layout)
        acts = self._actor.act(feats)
        return {a: acts[i] for i, a in enumerate(agents)}


def make_mappo_e2e(seed: int = 0, **kwargs: Any) -> MappoE2EPolicy:
    """``mappo_e2e`` (see `MappoE2EPolicy`)."""
    return MappoE2EPolicy(seed=seed, **kwargs)
