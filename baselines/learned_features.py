"""What the learned controller sees and does, shared by its training env and its baseline.

Lives in ``baselines`` (not ``training``) because the layers let ``training`` import
``baselines`` but not the reverse, and both sides must compute bit-identical features.

**Waypoints** (`WaypointTracker`): the AMP hands the controller the path planner's polyline;
the tracker keeps the index of the current waypoint and advances past an intermediate waypoint
once the drone is within ``advance_radius_m`` of it, or has crossed the line through it
perpendicular to the next leg while within ``pass_radius_m``. The controller flies waypoint to
waypoint, stays on the leg it is on (the cross-track feature), and only stops on the last one.
(A plain 0.4 m advance radius let it cut the corners of the planner's 0.2 m-margin paths.)

**Features** (`controller_features`, all in the drone's *heading frame*, i.e. rotated by -yaw,
so the policy is rotation-equivariant; bounded to [-1, 1]):

=============  ====  ==========================================================================
name           size  meaning
=============  ====  ==========================================================================
wp_dir         2     unit vector to the current waypoint
wp_far         1     min(distance, 5 m) / 5 m
wp_near        2     offset to the waypoint clipped to +-1 m (fine resolution for stopping)
wp_dz          1     goal altitude - altitude, clipped to +-1 m
wp_final       1     1 if the current waypoint is the goal (the controller must stop there)
next_dir       2     unit vector of the next path leg (zeros at the goal)
next_len       1     min(next leg length, 5 m) / 5 m
remaining      1     min(path length after the current waypoint, 10 m) / 10 m
vel_xy         2     vx, vy (heading frame) / max speed
vel_z          1     vz / max vz
yaw_rate       1     / max yaw rate
altitude       1     z / 3 m
xtrack         2     offset to the closest point of the current leg, clipped to +-1 m
lidar          K     range / lidar range (rays are already relative to the heading)
teammates      4*M   dx, dy (heading frame) / 4 m, dz / 1 m (clipped), valid
flying         1     1 if flying
=============  ====  ==========================================================================

The fields are in this order (`controller_layout` gives their slices by name); the order is the
shipped checkpoint's contract.

The env's absolute position, target and mission-progress fields are left out on purpose: a
flight controller should not depend on where in the zone it is, and leaving them out is what lets
it carry over to zone sizes and layouts it was not trained on.

**Action**: ``[v_forward, v_left, vz, yaw_rate]`` in [-1, 1], the env's velocity command in the
heading frame; `heading_to_world` rotates it into the env's world-frame command.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from swarmzoo.baselines.feature_layout import FeatureLayout
from swarmzoo.envs.observation_layout import ObsLayout
from swarmzoo.planners.amp import AmpParams

#: The waypoint, own-motion and altitude fields, before the lidar (module docstring).
WAYPOINT_FIELDS = (
    ("wp_dir", 2),
    ("wp_far", 1),
    ("wp_near", 2),
    ("wp_dz", 1),
    ("wp_final", 1),
    ("next_dir", 2),
    ("next_len", 1),
    ("remaining", 1),
    ("vel_xy", 2),
    ("vel_z", 1),
    ("yaw_rate", 1),
    ("altitude", 1),
    ("xtrack", 2),
)
N_WAYPOINT_FEATURES = sum(n for _, n in WAYPOINT_FIELDS)
#: Arrival test of the AMP's MoveToPoint (the `swarmzoo.planners.amp.AmpParams` defaults).
ARRIVE_POS_M = AmpParams.pos_tol_m
ARRIVE_SPEED_MPS = AmpParams.speed_tol_mps
ARRIVE_DZ_M = AmpParams.alt_tol_m
_I = {name: sl.start for name, sl in FeatureLayout(WAYPOINT_FIELDS).slices.items()}


@functools.lru_cache(maxsize=32)
def controller_layout(n_lidar_rays: int, n_teammates: int) -> FeatureLayout:
    """The controller's feature layout for ``n_lidar_rays`` rays and ``n_teammates`` teammates."""
    return FeatureLayout(
        (*WAYPOINT_FIELDS, ("lidar", n_lidar_rays), ("teammates", 4 * n_teammates), ("flying", 1))
    )


def n_features(layout: ObsLayout) -> int:
    """Length of the controller's feature vector for an env observation layout."""
    return controller_layout(layout.n_lidar_rays, layout.n_teammates).size


class WaypointTracker:
    """Current waypoint along a polyline; advances past intermediate waypoints.

    Args:
        path: ``(L, 2)`` waypoints (the first is normally the start position).
        altitude_m: goal altitude of the whole move.
        advance_radius_m: distance at which an intermediate waypoint counts as passed.
    """

    def __init__(
        self,
        path: np.ndarray,
        altitude_m: float,
        advance_radius_m: float = 0.25,
        pass_radius_m: float = 0.6,
    ):
        p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(p) == 0:
            raise ValueError("WaypointTracker.path: needs at least one waypoint")
        self.path = p
        self.altitude_m = float(altitude_m)
        self.advance_radius_m = float(advance_radius_m)
        self.pass_radius_m = float(pass_radius_m)
        self.index = 1 if len(p) > 1 else 0
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        # tail[i] = path length from waypoint i to the goal
        self._tail = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])

    @property
    def goal(self) -> np.ndarray:
        return self.path[-1]

    @property
    def is_final(self) -> bool:
        return self.index == len(self.path) - 1

    def update(self, pos_xy: np.ndarray) -> None:
        """Advance past every intermediate waypoint reached or passed (see the module doc)."""
        while not self.is_final:
            wp = self.path[self.index]
            off = pos_xy - wp
            d = float(np.hypot(*off))
            passed = float(off @ (self.path[self.index + 1] - wp)) > 0.0
            if d < self.advance_radius_m or (passed and d < self.pass_radius_m):
                self.index += 1
            else:
                break

    def cross_track(self, pos_xy: np.ndarray) -> np.ndarray:
        """Vector from ``pos_xy`` to the closest point of the leg ending at the current waypoint."""
        b = self.path[self.index]
        a = self.path[self.index - 1] if self.index > 0 else b
        ab = b - a
        den = float(ab @ ab)
        t = 0.0 if den <= 1e-12 else min(max(float((pos_xy - a) @ ab) / den, 0.0), 1.0)
        return a + t * ab - pos_xy

    @property
    def tail_length(self) -> float:
        """Path length from the current waypoint to the goal."""
        return float(self._tail[self.index])

    def distance_to_goal(self, pos_xy: np.ndarray) -> float:
        """Distance to the current waypoint plus the path length after it."""
        return float(np.hypot(*(self.path[self.index] - pos_xy))) + self.tail_length


def _c(v: float) -> float:
    """Clip a scalar to [-1, 1] (plain Python: numpy's clip is slow on scalars)."""
    return -1.0 if v < -1.0 else min(v, 1.0)


def _rot(x: float, y: float, c: float, s: float) -> tuple[float, float]:
    """World vector -> heading frame (rotation by -yaw, with c = cos yaw, s = sin yaw)."""
    return c * x + s * y, -s * x + c * y


def controller_features(
    obs: np.ndarray,
    layout: ObsLayout,
    tracker: WaypointTracker,
    max_speed: float,
    max_vz: float,
    max_yaw_rate: float,
    lidar_range: float,
) -> np.ndarray:
    """The controller's feature vector (see the module docstring) for one agent."""
    pos = layout.get(obs, "pos").tolist()
    yaw = float(layout.get(obs, "yaw")[0])
    c, s = math.cos(yaw), math.sin(yaw)
    fl = controller_layout(layout.n_lidar_rays, layout.n_teammates)
    f = np.zeros(fl.size, dtype=np.float32)
    i = _I
    wp = tracker.path[tracker.index]
    dx, dy = _rot(float(wp[0] - pos[0]), float(wp[1] - pos[1]), c, s)
    d = math.hypot(dx, dy)
    if d > 1e-9:
        f[i["wp_dir"]], f[i["wp_dir"] + 1] = dx / d, dy / d
    f[i["wp_far"]] = min(d, 5.0) / 5.0
    f[i["wp_near"]], f[i["wp_near"] + 1] = _c(dx), _c(dy)
    f[i["wp_dz"]] = _c(tracker.altitude_m - float(pos[2]))
    f[i["wp_final"]] = 1.0 if tracker.is_final else 0.0
    xt = tracker.cross_track(np.array(pos[:2]))
    xx, xy = _rot(float(xt[0]), float(xt[1]), c, s)
    f[i["xtrack"]], f[i["xtrack"] + 1] = _c(xx), _c(xy)
    if not tracker.is_final:
        nxt = tracker.path[tracker.index + 1] - wp
        nx, ny = _rot(float(nxt[0]), float(nxt[1]), c, s)
        n = math.hypot(nx, ny)
        if n > 1e-9:
            f[i["next_dir"]], f[i["next_dir"] + 1] = nx / n, ny / n
        f[i["next_len"]] = min(n, 5.0) / 5.0
    f[i["remaining"]] = min(tracker.tail_length, 10.0) / 10.0
    vel = layout.get(obs, "vel")
    vx, vy = _rot(float(vel[0]), float(vel[1]), c, s)
    f[i["vel_xy"]], f[i["vel_xy"] + 1] = vx / max_speed, vy / max_speed
    f[i["vel_z"]] = float(vel[2]) / max_vz
    f[i["yaw_rate"]] = float(layout.get(obs, "yaw_rate")[0]) / max_yaw_rate
    f[i["altitude"]] = float(pos[2]) / 3.0
    lid = layout.get(obs, "lidar")
    f[fl["lidar"]] = np.minimum(lid, lidar_range) / lidar_range
    j = fl.index("teammates")
    for m_dx, m_dy, m_dz, valid in layout.teammates(obs).tolist():
        if valid > 0.5:
            tx, ty = _rot(float(m_dx), float(m_dy), c, s)
            f[j : j + 4] = (_c(tx / 4.0), _c(ty / 4.0), _c(float(m_dz)), 1.0)
        j += 4
    f[fl.index("flying")] = 1.0 if layout.flight_state(obs) == "flying" else 0.0
    np.clip(f, -1.0, 1.0, out=f)
    return f


def heading_to_world(action: np.ndarray, yaw: float) -> np.ndarray:
    """``[v_fwd, v_left, vz, yaw_rate]`` (heading frame) -> the env's world-frame command."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    c, s = math.cos(yaw), math.sin(yaw)
    vx, vy = c * a[0] - s * a[1], s * a[0] + c * a[1]
    n = math.hypot(vx, vy)
    if n > 1.0:
        vx, vy = vx / n, vy / n
    return np.array([vx, vy, a[2], a[3]], dtype=np.float32)


def world_to_heading(command: np.ndarray, c: float, s: float) -> np.ndarray:
    """The env's world-frame command ``[vx, vy, vz, yaw_rate]`` -> the heading frame ``[v_fwd,
    v_left, vz, yaw_rate]`` (float32, unclipped: the rotation `heading_to_world` undoes), for a
    drone whose yaw has cosine ``c`` and sine ``s``: what the controller learns to output. The
    arithmetic is that of ``c``, ``s`` and the command (Python floats with a float32 command
    rotate in float32, numpy float64 ones in float64)."""
    x, y = _rot(command[0], command[1], c, s)
    return np.array([x, y, command[2], command[3]], np.float32)
