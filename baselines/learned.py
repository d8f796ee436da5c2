"""Learned policies as baselines: the GMP/AMP with a learned controller, and learned reassignment.

* ``gmp_learned_controller``: the paper's GMP plan and the AMP's task logic (``gmp_paper``'s team,
  `swarmzoo.baselines.scripted.gmp_team`), with `LearnedMoveController` flying every MoveToPoint and ReturnHome through
  the AMP's ``move_controller`` hook. It still gets the path planner's waypoints and flies them
  waypoint to waypoint (`swarmzoo.baselines.learned_features`); Takeoff, Hover, TurnInYaw, Land
  and the Find Target manoeuvres stay scripted, as the AMP's other tasks.
* ``learned_reassign`` (a learned correction of the teacher's score) and
  ``learned_reassign_ppo`` (a MaskablePPO chooser): see `swarmzoo.baselines.learned_reassign`.

They run the shipped checkpoints (``baselines/checkpoints/``): the networks in plain torch on
CPU with deterministic actions (`swarmzoo.baselines.learned_actor.TorchActor`), the scorer from
its JSON file; pass ``checkpoint=PATH`` to use another one.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.learned_actor import TorchActor
from swarmzoo.baselines.learned_features import (
    WaypointTracker,
    controller_features,
    heading_to_world,
    n_features,
)
from swarmzoo.baselines.protocol import Team
from swarmzoo.baselines.sb3_checkpoint import check_checkpoint_file
from swarmzoo.baselines.scripted import gmp_team
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.observation_layout import ObsLayout
from swarmzoo.planners import strategies
from swarmzoo.planners.amp import AmpParams
from swarmzoo.planners.gmp import GmpParams

#: The shipped checkpoints: package data of ``swarmzoo.baselines``, found wherever it is installed.
CHECKPOINT_DIR = importlib.resources.files("swarmzoo.baselines") / "checkpoints"
CONTROLLER_CHECKPOINT = CHECKPOINT_DIR / "controller.zip"
REASSIGN_CHECKPOINT = CHECKPOINT_DIR / "reassign_scorer.json"
REASSIGN_PPO_CHECKPOINT = CHECKPOINT_DIR / "reassign.zip"


@functools.lru_cache(maxsize=8)
def _actor(path: str, obs_dim: int, kind: str, act_dim: int) -> TorchActor:
    return TorchActor.load(path, obs_dim, kind, act_dim)


def controller_scale(brief: MissionBrief) -> tuple[float, float, float, float]:
    """The brief's normalising scales of the controller's features (`controller_features`):
    max speed, max climb rate, max yaw rate, lidar range."""
    return (brief.max_speed_mps, brief.max_vz_mps, brief.max_yaw_rate_rps, brief.lidar_range_m)


class LearnedMoveController:
    """`MoveController` (the AMP's hook) backed by the learned controller.

    ``command`` follows the polyline ``path`` the AMP planned (a new path object restarts the
    waypoint tracker) to ``target_xyz``; ``yaw_target`` and ``speed_scale`` are not used: the
    policy chooses its own heading and speed.
    """

    def __init__(
        self,
        brief: MissionBrief,
        checkpoint: str | Path | None = None,
        advance_radius_m: float = 0.25,
    ) -> None:
        self.brief = brief
        layout = brief.obs_layout
        path = str(checkpoint or CONTROLLER_CHECKPOINT)
        self.actor = _actor(path, n_features(layout), "box", 4)
        self.advance_radius_m = float(advance_radius_m)
        self._scale = controller_scale(brief)
        self._tracker: WaypointTracker | None = None
        self._path_id: int | None = None

    def reset(self) -> None:
        self._tracker = None
        self._path_id = None

    def command(
        self,
        obs: np.ndarray,
        layout: ObsLayout,
        target_xyz: np.ndarray,
        yaw_target: float | None = None,
        path: np.ndarray | None = None,
        speed_scale: float = 1.0,
    ) -> np.ndarray:
        f = self.features(obs, layout, target_xyz, path)
        act = self.actor.act(f)
        return heading_to_world(act, float(layout.get(obs, "yaw")[0]))

    def features(
        self,
        obs: np.ndarray,
        layout: ObsLayout,
        target_xyz: np.ndarray,
        path: np.ndarray | None = None,
    ) -> np.ndarray:
        """The policy's input for this step (advances the waypoint tracker along ``path``; a
        new path object restarts it; no path: straight to ``target_xyz``)."""
        target = np.asarray(target_xyz, dtype=np.float64)
        if path is None or len(path) < 2:
            path = np.array([layout.get(obs, "pos")[:2], target[:2]], dtype=np.float64)
        if self._tracker is None or self._path_id != id(path):
            self._tracker = WaypointTracker(path, float(target[2]), self.advance_radius_m)
            self._path_id = id(path)
        self._tracker.update(layout.get(obs, "pos")[:2].astype(np.float64))
        return controller_features(obs, layout, self._tracker, *self._scale)


def make_gmp_learned_controller(checkpoint: str | Path | None = None, **kwargs: Any) -> Team:
    """``gmp_learned_controller``: the ``gmp_paper`` team (paper strategy, the paper's message
    protocol: exactly its scripted teacher, but for the controller) with `LearnedMoveController`
    on every drone."""
    _check(kwargs)
    if checkpoint is not None:  # fail at construction, not at the first reset
        check_checkpoint_file(checkpoint)
    kw: dict[str, Any] = {
        "gmp_params": GmpParams(protocol="paper"),
        "amp_params": AmpParams(protocol="paper"),
    }
    kw.update(kwargs)
    return gmp_team(
        "gmp_learned_controller",
        strategies.PaperStrategy,
        move_controller_factory=lambda brief: LearnedMoveController(brief, checkpoint),
        **kw,
    )


def make_learned_reassign(checkpoint: str | Path | None = None, **kwargs: Any) -> Team:
    """``learned_reassign``: the teacher's score with a correction learned by the cross-entropy
    method (`swarmzoo.baselines.reassign_scorer`), at the station; see
    `swarmzoo.baselines.learned_reassign`."""
    from swarmzoo.baselines.learned_reassign import reassign_team

    _check(kwargs)
    return reassign_team("learned_reassign", "learned", checkpoint or REASSIGN_CHECKPOINT, **kwargs)


def make_learned_reassign_ppo(checkpoint: str | Path | None = None, **kwargs: Any) -> Team:
    """``learned_reassign_ppo``: the same team with the MaskablePPO chooser
    (``swarmzoo-train reassign``)."""
    from swarmzoo.baselines.learned_reassign import reassign_team

    _check(kwargs)
    return reassign_team(
        "learned_reassign_ppo", "learned", checkpoint or REASSIGN_PPO_CHECKPOINT, **kwargs
    )


def _check(kwargs: dict[str, Any]) -> None:
    unknown = sorted(set(kwargs) - {"gmp_params", "amp_params"})
    if unknown:
        raise TypeError(
            f"unknown keyword arguments {unknown}; allowed: ['checkpoint', 'gmp_params', "
            "'amp_params']"
        )
