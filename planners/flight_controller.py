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

The arithmetic is scalar float code on the 2-vectors (numpy calls on 2-element arrays cost more
than the maths); each step rounds as the numpy expression it replaces did, float32 steps of
float32 observations included (tests/test_planners_follower_exact.py checks bit-identity with
that numpy code).

`MoveController` is the interface the AMP uses for MoveToPoint; a learned controller (such as
``swarmzoo.baselines.learned.LearnedMoveController``) only has to provide ``reset()`` and
``command(...)`` with the same signature.
"""

from __future__ import annotations

import itertools
import math
import struct
import weakref
from bisect import bisect_right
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
    s, (cx, cy), remaining = _carrot(
        _geometry(path), float(pos[0]), float(pos[1]), s_min, lookahead
    )
    return s, np.array([cx, cy]), remaining


def _geometry(path: np.ndarray) -> tuple:
    """The per-path constants of `_carrot`: vertices, segments, their lengths and the
    cumulative arclength, as floats (the operations and their order of the numpy code they
    replace: ``np.diff``, ``np.linalg.norm(axis=1)``, ``np.cumsum``)."""
    pts = np.asarray(path, dtype=np.float64)[:, :2].tolist()
    seg = [(bx - ax, by - ay) for (ax, ay), (bx, by) in itertools.pairwise(pts)]
    seg_len = [math.sqrt(sx * sx + sy * sy) for sx, sy in seg]
    cum = [0.0]
    for n in seg_len:
        cum.append(cum[-1] + n)
    return pts, seg, seg_len, cum


def _carrot(geo: tuple, px: float, py: float, s_min: float, lookahead: float) -> tuple:
    """`carrot_on_path` on 2-vectors as floats: ``(s, (carrot_x, carrot_y), remaining)``."""
    pts, seg, seg_len, cum = geo
    total = cum[-1]
    if total <= 1e-9:
        return 0.0, tuple(pts[-1]), 0.0
    lim = s_min - 0.05  # only segments at or after the progress so far (slack for noise)
    best_d, s = math.inf, None
    for (ax, ay), (sx, sy), n, c in zip(pts, seg, seg_len, cum):
        safe = n if n > 1e-12 else 1.0
        t = ((px - ax) * sx + (py - ay) * sy) / (safe * safe)
        t = _clip(t, 0.0, 1.0)
        ex, ey = ax + t * sx - px, ay + t * sy - py
        d = math.sqrt(ex * ex + ey * ey)
        s_proj = c + t * n
        if s_proj >= lim and d < best_d:  # the first closest, as np.argmin
            best_d, s = d, s_proj
    s = s_min if s is None else max(s, s_min)
    s_c = min(s + lookahead, total)
    k = min(max(bisect_right(cum, s_c) - 1, 0), len(seg_len) - 1)
    frac = 0.0 if seg_len[k] <= 1e-12 else (s_c - cum[k]) / seg_len[k]
    frac = _clip(frac, 0.0, 1.0)
    (ax, ay), (sx, sy) = pts[k], seg[k]
    return s, (ax + frac * sx, ay + frac * sy), total - s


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
        self._geo_of: weakref.ref | None = None
        self._geo: tuple = ()
        self._lims: dict = {}

    def reset(self) -> None:
        self._path_id = None
        self._s = 0.0

    # --- the pieces (on 2-vectors as floats; each step rounds as the numpy expression in its
    # comment would, float32 included, so the command is bit-identical to that arithmetic) ---
    def _limits(self, dtype: np.dtype) -> tuple:
        """The rounding of ``dtype`` (numpy computes ``float32 op Python float`` in float32) and
        the thresholds as such arithmetic sees them: separation dz, safety range, lidar span."""
        lim = self._lims.get(dtype)
        if lim is None:
            rnd = _rounding(dtype)
            span = max(self.safety_m - (self.radius_m + 0.1), 1e-6)
            lim = (rnd, rnd(self.separation_dz_m), rnd(self.safety_m), rnd(span))
            self._lims[dtype] = lim
        return lim

    def _geometry_of(self, path: np.ndarray) -> tuple:
        """`_geometry` of ``path``, cached while the same (not mutated) array is followed."""
        ref = self._geo_of
        if ref is None or ref() is not path:
            self._geo = _geometry(path)
            try:  # a weak reference: an id is never kept alive (nor reused) by the cache
                self._geo_of = weakref.ref(path)
            except TypeError:
                self._geo_of = None
        return self._geo

    def _desired_velocity(
        self, px: float, py: float, tx: float, ty: float, path, speed_scale: float
    ) -> tuple[float, float]:
        v_cap = self.v_cruise * speed_scale
        if path is not None and len(path) >= 2:
            if self._path_id != id(path):
                self._path_id, self._s = id(path), 0.0
            geo = self._geometry_of(path)
            self._s, (cx, cy), remaining = _carrot(geo, px, py, self._s, self.lookahead_m)
            gx, gy = geo[0][-1]
            gx, gy = gx - px, gy - py
            dist_left = max(remaining, math.sqrt(gx * gx + gy * gy))  # |path[-1] - pos|
            ax, ay = cx - px, cy - py
        else:
            ax, ay = tx - px, ty - py
            dist_left = math.sqrt(ax * ax + ay * ay)
        n = math.sqrt(ax * ax + ay * ay)
        if n < 1e-9:
            return 0.0, 0.0
        # Ramp-down: stop on the goal within the acceleration limit; P-control when very close.
        speed = min(v_cap, math.sqrt(2.0 * 0.6 * self.a_max * dist_left), self.k_pos * dist_left)
        return ax / n * speed, ay / n * speed

    def _separate(self, vx: float, vy: float, obs: np.ndarray, layout: ObsLayout) -> tuple:
        if layout.n_teammates == 0:
            return vx, vy
        rnd, dz_max, _, _ = self._limits(obs.dtype)
        sep = self.separation_m
        for dx, dy, dz, valid in layout.teammates(obs).tolist():
            if valid < 0.5 or abs(dz) > dz_max:
                continue
            d = math.hypot(dx, dy)
            if d >= sep or d < 1e-6:
                continue
            rd = rnd(d)
            ux, uy = rnd(dx / rd), rnd(dy / rd)  # u = np.array([dx, dy]) / d: toward the mate
            w = min(1.0, (sep - d) / max(sep - self.min_sep_m, 1e-6))
            toward = vx * ux + vy * uy  # v @ u
            if toward > 0:  # v = v - toward * u * w
                rt, rw = rnd(toward), rnd(w)
                vx, vy = vx - rnd(rnd(rt * ux) * rw), vy - rnd(rnd(rt * uy) * rw)
            # v = v - u * (0.6 v_max w) + right * (0.35 v_max w), right = (u_y, -u_x): veer right
            c_away, c_right = rnd(0.6 * self.v_max * w), rnd(0.35 * self.v_max * w)
            vx = vx - rnd(ux * c_away) + rnd(uy * c_right)
            vy = vy - rnd(uy * c_away) + rnd(-ux * c_right)
        return vx, vy

    def _lidar_safety(self, vx: float, vy: float, obs: np.ndarray, layout: ObsLayout) -> tuple:
        ranges = layout.get(obs, "lidar").tolist()
        rnd, _, lim, span = self._limits(obs.dtype)
        close = [i for i, r in enumerate(ranges) if r < lim]
        if not close:
            return vx, vy
        yaw = float(layout.get(obs, "yaw")[0])
        # Weight 0 at safety_m, 1 at 0.1 m from the hull: the approaching velocity is removed
        # progressively and a push away grows as the hull nears the hit.
        for i in close:
            a = yaw + 2.0 * math.pi * i / len(ranges)
            ux, uy = math.cos(a), math.sin(a)
            w = _clip(rnd(rnd(lim - ranges[i]) / span), 0.0, 1.0)  # (safety_m - r) / span
            toward = vx * ux + vy * uy
            if toward > 0:
                vx, vy = vx - w * toward * ux, vy - w * toward * uy
            vx, vy = vx - ux * 0.3 * self.v_max * w, vy - uy * 0.3 * self.v_max * w
        return vx, vy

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
        ``path`` is read once per array: it must not be changed in place while followed.
        """
        px, py, pz = layout.get(obs, "pos").tolist()
        yaw = float(layout.get(obs, "yaw")[0])
        tx, ty, tz = np.asarray(target_xyz, dtype=np.float64)[:3].tolist()
        vx, vy = self._desired_velocity(px, py, tx, ty, path, speed_scale)
        vx, vy = self._separate(vx, vy, obs, layout)
        vx, vy = self._lidar_safety(vx, vy, obs, layout)
        sp = math.sqrt(vx * vx + vy * vy)
        if sp > self.v_max:
            vx, vy = vx / sp * self.v_max, vy / sp * self.v_max
        vz_max = self.brief.max_vz_mps
        vz = _clip(self.k_z * (tz - pz), -vz_max, vz_max)
        if yaw_target is None:
            yaw_target = math.atan2(vy, vx) if sp > 0.25 * self.v_cruise else yaw
        yaw_rate = self.k_yaw * wrap_angle(yaw_target - yaw)
        act = (
            vx / self.v_max,
            vy / self.v_max,
            vz / vz_max,
            yaw_rate / self.brief.max_yaw_rate_rps,
        )
        return np.array([_clip(a, -1.0, 1.0) for a in act], dtype=np.float32)


def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of one float."""
    return lo if x < lo else min(x, hi)


def _same(x: float) -> float:
    return x


_F32 = struct.Struct("f")


def _f32(x: float) -> float:
    """``x`` rounded to float32 (round to nearest even, as numpy casts)."""
    try:
        return _F32.unpack(_F32.pack(x))[0]
    except OverflowError:  # finite but beyond float32: numpy gives inf
        return math.copysign(math.inf, x)


def _rounding(dtype: np.dtype):
    """``float -> float`` rounding to ``dtype``: `_f32` for float32, else the identity.

    numpy computes ``float32 array op Python float`` in float32; one float64 operation rounded
    to float32 gives the same bits (double rounding is innocuous for +, -, *, / from float32
    operands), which is how the controller reproduces that arithmetic on floats. (Float64
    observations are exact; other dtypes are computed in float64.)
    """
    return _f32 if dtype == np.float32 else _same
