"""What the end-to-end policy (``mappo_e2e``) sees: the drone's own observation, scaled, and its
home point from the brief.

`e2e_features` turns rows of ``uav_swarm_v2`` observations (one row per drone) into the actor's
input, the same function at training time (over every drone of a batch of worlds) and in
evaluation (over the drones of one episode). Every quantity is onboard or from the drone's own
brief (its takeoff point, the zone size, its own speed limits), scaled to about [-1, 1]:

=================  =====  ==============================================================
name               size   value
=================  =====  ==============================================================
``pos``            3      x / W, y / H, z / cruise altitude
``heading``        2      cos yaw, sin yaw
``vel``            3      vx, vy / max speed, vz / max climb rate
``yaw_rate``       1      yaw rate / max yaw rate
``flight_state``   4      one-hot: landed, flying, crashed, failed
``lidar``          K      range / lidar range
``teammates``      4*M    dx, dy, dz / lidar range, valid
``target``         4      visible, dx, dy, dz / lidar range (what the camera sees this step)
``elapsed``        1      mission clock / `TIME_SCALE_S` (not the step limit: a policy trained
                          with a shorter limit reads the same clock)
``home``           2      (home x - x) / W, (home y - y) / H
=================  =====  ==============================================================

No team coverage, no "target found by someone", no global state: those are the judge's or the
critic's (`swarmzoo.training.mappo`), never the actor's.
"""

from __future__ import annotations

import numpy as np
from swarmzoo.baselines.feature_layout import FeatureLayout
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.envs.observation_layout import ObsLayout

#: Seconds of mission clock that read as 1.0.
TIME_SCALE_S = 100.0


def e2e_layout(layout: ObsLayout) -> FeatureLayout:
    """The named fields of `e2e_features` for an env observation layout."""
    return FeatureLayout(
        (
            ("pos", 3),
            ("heading", 2),
            ("vel", 3),
            ("yaw_rate", 1),
            ("flight_state", 4),
            ("lidar", layout.n_lidar_rays),
            ("teammates", 4 * layout.n_teammates),
            ("target", 4),
            ("elapsed", 1),
            ("home", 2),
        )
    )


def n_e2e_features(layout: ObsLayout) -> int:
    return e2e_layout(layout).size


def e2e_features(
    obs: np.ndarray, home: np.ndarray, brief: MissionBrief, layout: ObsLayout
) -> np.ndarray:
    """``(R, n_e2e_features)`` float32 actor inputs from ``obs`` ``(R, obs_dim)`` and each row's
    home point ``home`` ``(R, 2)`` (see the module docstring)."""
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim != 2 or obs.shape[1] != layout.size:
        raise ValueError(
            f"e2e_features: observations must be (rows, {layout.size}), got {obs.shape}"
        )
    home = np.asarray(home, dtype=np.float64).reshape(len(obs), 2)
    W, H = brief.zone_size
    rng_m = brief.lidar_range_m
    pos = obs[:, layout.slices["pos"]]
    yaw = obs[:, layout.slices["yaw"]][:, 0]
    vel = obs[:, layout.slices["vel"]]
    mates = obs[:, layout.slices["teammates"]].reshape(len(obs), layout.n_teammates, 4).copy()
    mates[..., :3] /= rng_m
    target = obs[:, layout.slices["target"]].copy()
    target[:, 1:] /= rng_m
    parts = (
        pos / np.array([W, H, brief.cruise_altitude_m]),
        np.cos(yaw)[:, None],
        np.sin(yaw)[:, None],
        vel / np.array([brief.max_speed_mps, brief.max_speed_mps, brief.max_vz_mps]),
        obs[:, layout.slices["yaw_rate"]] / brief.max_yaw_rate_rps,
        obs[:, layout.slices["flight_state"]],
        obs[:, layout.slices["lidar"]] / rng_m,
        mates.reshape(len(obs), -1),
        target,
        obs[:, layout.slices["elapsed"]] / TIME_SCALE_S,
        (home - pos[:, :2]) / np.array([W, H]),
    )
    return np.concatenate(parts, axis=1).astype(np.float32)
