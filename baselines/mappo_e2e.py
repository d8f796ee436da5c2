"""``mappo_e2e``: one shared network flies every drone, end to end, with no planner.

Each drone's action is the deterministic output (the Gaussian mean) of the MAPPO actor trained
by ``swarmzoo-train mappo_explore`` / ``mappo_find_target`` (`swarmzoo.training.mappo`), applied
to that drone's own features (`swarmzoo.baselines.e2e_features`: its onboard observation, its
clock and its takeoff point from the brief). No GMP, no AMP, no path planner, no global state;
the actor was trained without messages, so its drones send none (the station is silent). The network is chosen by the brief's mission kind: the Explore actor (trained on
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
from swarmzoo.baselines.learned_actor import TorchActor
from swarmzoo.baselines.protocol import Team, action_dim, drone_action
from swarmzoo.baselines.sb3_checkpoint import check_checkpoint_file
from swarmzoo.envs.brief import MissionBrief

_DIR = importlib.resources.files("swarmzoo.baselines") / "checkpoints"
#: The shipped actors, by mission kind.
CHECKPOINTS = {
    "explore": _DIR / "mappo_explore.zip",
    "find_target": _DIR / "mappo_find_target.zip",
}


@functools.lru_cache(maxsize=8)
def _actor(path: str, actor_dim: int, act_dim: int) -> TorchActor:
    return TorchActor.load(path, actor_dim, "box", act_dim, actor_prefix=True)


def _paths(checkpoints: dict[str, str | Path] | None) -> dict[str, Any]:
    paths = dict(CHECKPOINTS)
    for mission, p in (checkpoints or {}).items():
        if mission not in CHECKPOINTS:
            raise ValueError(
                f"mappo_e2e: checkpoints key {mission!r} is not one of {sorted(CHECKPOINTS)}"
            )
        check_checkpoint_file(p)  # fail at construction, not at the first reset
        paths[mission] = p
    return paths


class MappoE2EDrone:
    """One drone flown by the end-to-end actor (see the module docstring)."""

    def __init__(self, agent: str, paths: dict[str, Any]) -> None:
        self.agent, self.paths = agent, paths
        self._actor: TorchActor | None = None

    def reset(self, brief: MissionBrief, observation: np.ndarray, info: dict) -> None:
        if brief.mode != "2.5d":
            raise ValueError("mappo_e2e: trained in 2.5D mode (4-d actions); got mode 2d")
        lay = brief.obs_layout
        self._actor = _actor(str(self.paths[brief.mission]), n_e2e_features(lay), action_dim(brief))
        self._brief = brief
        self._home = np.asarray(brief.takeoff_point(self.agent), dtype=np.float64)[None]

    def act(self, observation: np.ndarray, info: dict) -> np.ndarray:
        if self._actor is None:
            raise RuntimeError("mappo_e2e: act() before reset()")
        feats = e2e_features(observation[None], self._home, self._brief, self._brief.obs_layout)
        return drone_action(self._brief, self._actor.act(feats)[0])


def make_mappo_e2e(
    checkpoints: dict[str, str | Path] | None = None, checkpoint: str | Path | None = None
) -> Team:
    """``mappo_e2e``: every drone runs `MappoE2EDrone`; the station is silent. ``checkpoint``:
    one actor for both mission kinds; ``checkpoints``: one per kind."""
    if checkpoint is not None:
        if checkpoints:
            raise ValueError("mappo_e2e: give checkpoint or checkpoints, not both")
        checkpoints = dict.fromkeys(CHECKPOINTS, checkpoint)
    paths = _paths(checkpoints)
    return Team("mappo_e2e", lambda agent, seed: MappoE2EDrone(agent, paths))
