"""The controller task's reward (`swarmzoo.training.controller_env.ControllerEnv`, whose module
docstring describes each term) and its weights."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from swarmzoo.baselines.learned_features import ARRIVE_DZ_M, ARRIVE_POS_M, ARRIVE_SPEED_MPS

if TYPE_CHECKING:
    from swarmzoo.training.controller_env import ControllerEnv


@dataclass(frozen=True)
class ControllerRewards:
    """Reward weights of the controller task (`swarmzoo.training.controller_env`'s docstring).

    ``mate_proximity`` (per teammate at overlapping altitude, ramping from a 0.6 m gap to
    contact) is off by default: with it (and ``hold_prob``/``mate_goal_prob`` traffic) the
    4-drone controller collided no less often on the Table I scenarios and flew ReturnHome
    slower. The shipped 2-16-drone configuration uses a small one (-0.1, with collision -10).
    """

    progress: float = 1.0
    arrival: float = 3.0
    time: float = -0.005
    altitude: float = -0.05
    heading: float = 0.005
    proximity: float = -0.1
    mate_proximity: float = 0.0
    cross_track: float = -0.2
    collision: float = -5.0
    crash: float = -5.0


def controller_reward(
    env: ControllerEnv, agent: str, o: np.ndarray, events: list[str]
) -> tuple[float, bool]:
    """``(reward, arrived)`` of ``agent`` for its new observation ``o`` and its env
    ``events`` (the terms of `ControllerRewards`; advances its waypoint tracker)."""
    L, w, b = env.layout, env.rewards, env.brief
    tr = env._trackers[agent]
    pos = L.get(o, "pos").astype(np.float64)
    tr.update(pos[:2])
    d = tr.distance_to_goal(pos[:2])
    r = w.progress * (env._dist[agent] - d) + w.time
    env._dist[agent] = d
    dz = abs(b.cruise_altitude_m - pos[2])
    r += w.altitude * min(dz, 1.0)
    wp = tr.path[tr.index] - pos[:2]
    if float(np.hypot(*wp)) > 0.5:
        yaw = float(L.get(o, "yaw")[0])
        r += w.heading * math.cos(math.atan2(wp[1], wp[0]) - yaw)
    r += w.cross_track * min(float(np.hypot(*tr.cross_track(pos[:2]))), 1.0)
    for m_dx, m_dy, m_dz, valid in L.teammates(o).tolist():
        if valid > 0.5 and abs(m_dz) < 0.4:
            gap = math.hypot(m_dx, m_dy) - 2.0 * b.drone_radius_m
            r += w.mate_proximity * min(max((0.6 - gap) / 0.6, 0.0), 1.0)
    near = float(np.min(L.get(o, "lidar")))
    r += w.proximity * float(
        np.clip((env.proximity_m - near) / (env.proximity_m - b.drone_radius_m), 0.0, 1.0)
    )
    if "collision" in events:
        r += w.collision
    if "crashed" in events:
        r += w.crash
    speed = float(np.hypot(*L.get(o, "vel")[:2]))
    arrived = (
        tr.is_final
        and float(np.hypot(*(tr.goal - pos[:2]))) < ARRIVE_POS_M
        and speed < ARRIVE_SPEED_MPS
        and dz < ARRIVE_DZ_M
    )
    if agent in env._hold:
        arrived = False  # holding: no arrival bonus, the timer ends the hold
    if arrived:
        r += w.arrival
    return float(r), arrived
