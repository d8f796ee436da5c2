"""Path-following flight controller: waypoint polyline + observation -> normalised velocity command.

This is the AMP's stand-in for Aerostack's trajectory controller (paper II/III-C). It produces
the env's action ``[vx, vy, vz, yaw_rate]`` (world frame, normalised to [-1, 1]) from the agent's
own observation only:

* **pursuit**: a carrot ``lookahead_m`` ahead along the polyline (progress along the path is kept
  monotonic so the carrot never runs backwards), speed ramped down near the goal so the drone
  stops on the point within the acceleration limit (v <= sqrt(2 a d));
* **altitude hold**: proportional vz to the goal altitude;
* **yaw**: face the direction of travel (the forward camera sees ahead) or a commanded yaw;
* **separation**: teammates from the ``teammates`` field inside ``separation_m`` (and vertically
  closer than ``separation_dz_m``) remove the approaching part of the velocity, push away and
  veer right (everyone veers right, so head-on pairs pass instead of freezing);
* **lidar safety**: rays shorter than ``safety_m`` remove the velocity component toward the hit.

`MoveController` is the interface the AMP uses for MoveToPoint; a learned controller (such as
``swarmzoo.baselines.learned.LearnedMoveController``) only has to provide ``reset()`` and
``command(...)`` with the same signature.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.geometry import wrap_angle
from swarmzoo.envs.observation_layout import ObsLayout


class MoveController(Protocol):
    """What the AMP needs from a controller."""

    def reset(self) -> None: ...

    def command(
        self,
        obs: np.ndarray,
        layout: ObsLayout,
        target_xyz: np.ndarray,
        yaw_target: float | None = None,
        path: np.ndarray | None = None,
        speed_scale: float = 1.0,
    ) -> np.ndarray: ...


def carrot_on_path(path: np.ndarray, pos: np.ndarray, s_min: float, lookahead: float) -> tuple:
    """Closest arclength of ``pos`` on ``path`` (not below ``s_min``) and the carrot point.

    Returns ``(s_closest, carrot_xy, remaining_length)``.
    """
    seg = np.diff(path, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = float(cum[-1])
    if total <= 1e-9:
        return 0.0, path[-1].copy(), 0.0
    safe = np.where(seg_len > 1e-12, seg_len, 1.0)
    t = np.clip(np.einsum("ij,ij->i", pos - path[:-1], seg) / safe**2, 0.0, 1.0)
    proj = path[:-1] + t[:, None] * seg
    d = np.linalg.norm(proj - pos, axis=1)
    s_proj = cum[:-1] + t * seg_len
    # Only segments at or after the progress so far (small slack for noise).
    d = np.where(s_proj >= s_min - 0.05, d, np.inf)
    if not np.isfinite(d).any():
        s = s_min
    else:
        s = max(float(s_proj[int(np.argmin(d))]), s_min)
    s_c = min(s + lookahead, total)
    k = int(np.clip(np.searchsorted(cum, s_c, side="right") - 1, 0, len(seg_len) - 1))
    frac = 0.0 if seg_len[k] <= 1e-12 else (s_c - cum[k]) / seg_len[k]
    carrot = path[k] + np.clip(frac, 0.0, 1.0) * seg[k]
    return s, carrot, total - s


class PathFollower:
    """Carrot pursuit with ramp-down, altitude hold, yaw control, separation and lidar safety.

    Args:
        brief: flight envelope (max speeds, acceleration, drone radius).
        lookahead_m: carrot distance along the path.
        cruise_speed_frac: cruise speed as a fraction of ``brief.max_speed_mps``.
        separation_m: horizontal distance at which teammates start to repel.
        separation_dz_m: teammates farther apart vertically are ignored.
        safety_m: lidar range under which motion toward the hit is removed.
    """

    def __init__(
        self,
        brief: MissionBrief,
        lookahead_m: float = 0.8,
        cruise_speed_frac: float = 1.0,
        separation_m: float | None = None,
        separation_dz_m: float = 0.6,
        safety_m: float | None = None,
        k_pos: float = 1.5,
        k_z: float = 2.0,
        k_yaw: float = 3.0,
    ) -> None:
        if lookahead_m <= 0 or not 0 < cruise_speed_frac <= 1:
            raise ValueError(
                "PathFollower: lookahead_m > 0 and 0 < cruise_speed_frac <= 1 required"
            )
        self.brief = brief
        self.lookahead_m = float(lookahead_m)
        self.v_max = float(brief.max_speed_mps)
        self.v_cruise = self.v_max * float(cruise_speed_frac)
        self.a_max = float(brief.max_accel_mps2)
        r = float(brief.drone_radius_m)
        self.separation_m = float(separation_m) if separation_m is not None else 2.0 * r + 0.9
        self.min_sep_m = 2.0 * r + 0.15
        self.separation_dz_m = float(separation_dz_m)
        self.radius_m = r
        self.safety_m = float(safety_m) if safety_m is not None else r + 0.25
        self.k_pos, self.k_z, self.k_yaw = float(k_pos), float(k_z), float(k_yaw)
        self._path_id: int | None = None
        self._s = 0.0

    def reset(self) -> None:
        self._path_id = None
        self._s = 0.0

    # --- the pieces ------------------------------------------------------------------------
    def _desired_velocity(
        self, pos2: np.ndarray, target2: np.ndarray, path: np.ndarray | None, speed_scale: float
    ) -> np.ndarray:
        v_cap = self.v_cruise * speed_scale
        if path is not None and len(path) >= 2:
            if self._path_id != id(path):
                self._path_id, self._s = id(path), 0.0
            self._s, carrot, remaining = carrot_on_path(path, pos2, self._s, self.lookahead_m)
            to_goal = float(np.linalg.norm(path[-1] - pos2))
            dist_left = max(remaining, to_goal)
            aim = carrot - pos2
        else:
            aim = target2 - pos2
            dist_left = float(np.linalg.norm(aim))
        n = float(np.linalg.norm(aim))
        if n < 1e-9:
            return np.zeros(2)
        # Ramp-down: stop on the goal within the acceleration limit; P-control when very close.
        speed = min(v_cap, math.sqrt(2.0 * 0.6 * self.a_max * dist_left), self.k_pos * dist_left)
        return aim / n * speed

    def _separate(self, v: np.ndarray, obs: np.ndarray, layout: ObsLayout) -> np.ndarray:
        if layout.n_teammates == 0:
            return v
        mates = layout.teammates(obs)
        for dx, dy, dz, valid in mates:
            if valid < 0.5 or abs(dz) > self.separation_dz_m:
                continue
            d = math.hypot(dx, dy)
            if d >= self.separation_m or d < 1e-6:
                continue
            u = np.array([dx, dy]) / d  # toward the teammate
            w = min(1.0, (self.separation_m - d) / max(self.separation_m - self.min_sep_m, 1e-6))
            toward = float(v @ u)
            if toward > 0:
                v = v - toward * u * w
            right = np.array([u[1], -u[0]])  # veer right of the teammate
            v = v - u * (0.6 * self.v_max * w) + right * (0.35 * self.v_max * w)
        return v

    def _lidar_safety(self, v: np.ndarray, obs: np.ndarray, layout: ObsLayout) -> np.ndarray:
        ranges = layout.get(obs, "lidar")
        close = np.flatnonzero(ranges < self.safety_m)
        if close.size == 0:
            return v
        yaw = float(layout.get(obs, "yaw")[0])
        # Weight 0 at safety_m, 1 at 0.1 m from the hull: the approaching velocity is removed
        # progressively and a push away grows as the hull nears the hit.
        span = max(self.safety_m - (self.radius_m + 0.1), 1e-6)
        for i in close:
            a = yaw + 2.0 * math.pi * i / len(ranges)
            u = np.array([math.cos(a), math.sin(a)])
            w = float(np.clip((self.safety_m - ranges[i]) / span, 0.0, 1.0))
            toward = float(v @ u)
            if toward > 0:
                v = v - w * toward * u
            v = v - u * 0.3 * self.v_max * w
        return v

    # --- the interface ---------------------------------------------------------------------
    def command(
        self,
        obs: np.ndarray,
        layout: ObsLayout,
        target_xyz: np.ndarray,
        yaw_target: float | None = None,
        path: np.ndarray | None = None,
        speed_scale: float = 1.0,
    ) -> np.ndarray:
        """Normalised ``[vx, vy, vz, yaw_rate]`` toward ``target_xyz`` (along ``path`` if given).

        ``yaw_target=None`` faces the direction of travel (or holds yaw when nearly still).
        """
        pos = layout.get(obs, "pos").astype(np.float64)
        yaw = float(layout.get(obs, "yaw")[0])
        target = np.asarray(target_xyz, dtype=np.float64)
        v = self._desired_velocity(pos[:2], target[:2], path, speed_scale)
        v = self._separate(v, obs, layout)
        v = self._lidar_safety(v, obs, layout)
        sp = float(np.linalg.norm(v))
        if sp > self.v_max:
            v = v / sp * self.v_max
        vz = float(
            np.clip(self.k_z * (target[2] - pos[2]), -self.brief.max_vz_mps, self.brief.max_vz_mps)
        )
        if yaw_target is None:
            yaw_target = math.atan2(v[1], v[0]) if sp > 0.25 * self.v_cruise else yaw
        yaw_rate = self.k_yaw * wrap_angle(yaw_target - yaw)
        act = np.array(
            [
                v[0] / self.v_max,
                v[1] / self.v_max,
                vz / self.brief.max_vz_mps,
                yaw_rate / self.brief.max_yaw_rate_rps,
            ]
        )
        return np.clip(act, -1.0, 1.0).astype(np.float32)
