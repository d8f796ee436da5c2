"""The scripted `PathFollower` computes on floats what its former numpy code computed.

The follower was rewritten from small-vector numpy (``np.linalg.norm``, ``np.clip``, einsum on
2-vectors, float32 teammate and lidar arithmetic) to scalar float code for speed. The reference
below is that numpy code, verbatim; random observations (float32, as the env gives them) with
teammates inside the separation radius and lidar hits inside the safety range, over paths
followed for several steps, must give bit-identical commands.
"""

from __future__ import annotations

import math

import numpy as np
from swarmzoo.envs.geometry import wrap_angle
from swarmzoo.planners.flight_controller import PathFollower, carrot_on_path


def _ref_carrot(path, pos, s_min, lookahead):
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
    d = np.where(s_proj >= s_min - 0.05, d, np.inf)
    s = s_min if not np.isfinite(d).any() else max(float(s_proj[int(np.argmin(d))]), s_min)
    s_c = min(s + lookahead, total)
    k = int(np.clip(np.searchsorted(cum, s_c, side="right") - 1, 0, len(seg_len) - 1))
    frac = 0.0 if seg_len[k] <= 1e-12 else (s_c - cum[k]) / seg_len[k]
    return s, path[k] + np.clip(frac, 0.0, 1.0) * seg[k], total - s


class _Reference(PathFollower):
    """The follower's numpy implementation before the scalar rewrite."""

    def command(self, obs, layout, target_xyz, yaw_target=None, path=None, speed_scale=1.0):
        pos = layout.get(obs, "pos").astype(np.float64)
        yaw = float(layout.get(obs, "yaw")[0])
        target = np.asarray(target_xyz, dtype=np.float64)
        pos2, v_cap = pos[:2], self.v_cruise * speed_scale
        if path is not None and len(path) >= 2:
            if self._path_id != id(path):
                self._path_id, self._s = id(path), 0.0
            self._s, carrot, remaining = _ref_carrot(path, pos2, self._s, self.lookahead_m)
            dist_left = max(remaining, float(np.linalg.norm(path[-1] - pos2)))
            aim = carrot - pos2
        else:
            aim = target[:2] - pos2
            dist_left = float(np.linalg.norm(aim))
        n = float(np.linalg.norm(aim))
        if n < 1e-9:
            v = np.zeros(2)
        else:
            sp = min(v_cap, math.sqrt(2.0 * 0.6 * self.a_max * dist_left), self.k_pos * dist_left)
            v = aim / n * sp
        for dx, dy, dz, valid in layout.teammates(obs):
            if valid < 0.5 or abs(dz) > self.separation_dz_m:
                continue
            d = math.hypot(dx, dy)
            if d >= self.separation_m or d < 1e-6:
                continue
            u = np.array([dx, dy]) / d
            w = min(1.0, (self.separation_m - d) / max(self.separation_m - self.min_sep_m, 1e-6))
            toward = float(v @ u)
            if toward > 0:
                v = v - toward * u * w
            right = np.array([u[1], -u[0]])
            v = v - u * (0.6 * self.v_max * w) + right * (0.35 * self.v_max * w)
        ranges = layout.get(obs, "lidar")
        span = max(self.safety_m - (self.radius_m + 0.1), 1e-6)
        for i in np.flatnonzero(ranges < self.safety_m):
            a = yaw + 2.0 * math.pi * i / len(ranges)
            u = np.array([math.cos(a), math.sin(a)])
            w = float(np.clip((self.safety_m - ranges[i]) / span, 0.0, 1.0))
            toward = float(v @ u)
            if toward > 0:
                v = v - w * toward * u
            v = v - u * 0.3 * self.v_max * w
        sp = float(np.linalg.norm(v))
        if sp > self.v_max:
            v = v / sp * self.v_max
        vz_max = self.brief.max_vz_mps
        vz = float(np.clip(self.k_z * (target[2] - pos[2]), -vz_max, vz_max))
        if yaw_target is None:
            yaw_target = math.atan2(v[1], v[0]) if sp > 0.25 * self.v_cruise else yaw
        yaw_rate = self.k_yaw * wrap_angle(yaw_target - yaw)
        act = np.array(
            [
                v[0] / self.v_max,
                v[1] / self.v_max,
                vz / vz_max,
                yaw_rate / self.brief.max_yaw_rate_rps,
            ]
        )
        return np.clip(act, -1.0, 1.0).astype(np.float32)


def _obs(rng, lay, pos):
    o = np.zeros(lay.size, dtype=np.float32)
    o[lay.slices["pos"]] = pos
    o[lay.slices["yaw"]] = rng.uniform(-math.pi, math.pi)
    lidar = rng.uniform(0.3, 4.0, lay.n_lidar_rays)
    lidar[rng.random(lay.n_lidar_rays) < 0.7] = 4.0
    o[lay.slices["lidar"]] = lidar
    mates = np.column_stack(
        [
            rng.uniform(-1.6, 1.6, (lay.n_teammates, 2)),
            rng.choice([0.0, 0.3, 0.6, 0.6000001, 0.9], lay.n_teammates),
            rng.random(lay.n_teammates) < 0.8,
        ]
    )
    o[lay.slices["teammates"]] = mates.ravel()
    return o


def test_follower_commands_are_bit_identical_to_the_numpy_reference(make_brief):
    b = make_brief()
    lay = b.obs_layout
    rng = np.random.default_rng(7)
    for case in range(300):
        kw = {} if case % 3 else {"cruise_speed_frac": 0.6, "lookahead_m": 0.5}
        new, ref = PathFollower(b, **kw), _Reference(b, **kw)
        n = int(rng.integers(0, 6))
        path = None if n < 2 else rng.uniform(0.5, 8.5, (n, 2))
        if n >= 2 and case % 5 == 0:
            path[1] = path[0]  # a zero-length segment
        pos = np.array([*rng.uniform(0.5, 8.5, 2), 1.3])
        target = np.array([*rng.uniform(0.5, 8.5, 2), rng.uniform(0.5, 2.0)])
        if path is not None:
            target[:2] = path[-1]
        yaw_target = None if case % 4 else float(rng.uniform(-4, 4))
        for _ in range(8):  # follow for a few steps: the progress along the path is kept
            o = _obs(rng, lay, pos)
            a = new.command(o, lay, target, yaw_target, path=path, speed_scale=0.9)
            r = ref.command(o, lay, target, yaw_target, path=path, speed_scale=0.9)
            assert a.dtype == r.dtype == np.float32
            assert a.tobytes() == r.tobytes(), (case, a, r)
            assert new._s == ref._s
            pos[:2] += 0.3 * a[:2] + rng.normal(0, 0.02, 2)


def test_carrot_on_path_matches_the_numpy_reference():
    rng = np.random.default_rng(3)
    for _ in range(500):
        path = rng.uniform(-5, 5, (int(rng.integers(2, 9)), 2))
        pos = rng.uniform(-5, 5, 2)
        s_min = float(rng.uniform(0, 10))
        got, want = carrot_on_path(path, pos, s_min, 0.8), _ref_carrot(path, pos, s_min, 0.8)
        assert got[0] == want[0] and got[2] == want[2]
        assert got[1].tobytes() == np.asarray(want[1], dtype=np.float64).tobytes()
    one = np.array([[1.0, 2.0], [1.0, 2.0]])
    assert carrot_on_path(one, np.zeros(2), 0.3, 0.8)[0] == 0.0  # a zero-length path
