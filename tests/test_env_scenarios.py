"""Scenarios: Table I numbers, layout rules (reachability, clearances), seeding."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist
from swarmzoo.envs import layout, list_scenarios, load_scenario, uav_swarm_v2
from swarmzoo.envs.sensors import SensorSuite

TABLE_I = {
    # id: (mission, zone, UAVs, obstacles, target)
    "find_target_9x10": ("find_target", (9.0, 10.0), 2, 6, (2.0, 7.0, 1.3)),
    "find_target_20x20": ("find_target", (20.0, 20.0), 4, 11, (3.0, 15.0, 1.3)),
    "explore_20x30": ("explore", (20.0, 30.0), 6, 12, None),
}

EXPECTED_IDS = {
    "find_target_9x10",
    "find_target_20x20",
    "explore_20x30",
    "find_target_9x10_random_target",
    "find_target_20x20_random_target",
    "find_target_20x20_clustered",
    "explore_20x30_clustered",
    "explore_20x30_failure",
    "explore_20x30_lossy",
    "explore_swarm_64",
    "explore_swarm_256",
    "random",
    "find_target_20x20_harsh_camera",
    "ladder_1_find_6x6",
    "ladder_2_find_9x10",
    "ladder_3_explore_10x10",
}

#: The task ladder below Table I: (mission, zone, UAVs, obstacles), from easy to hard.
LADDER = {
    "ladder_1_find_6x6": ("find_target", (6.0, 6.0), 1, 0),
    "ladder_2_find_9x10": ("find_target", (9.0, 10.0), 2, 0),
    "ladder_3_explore_10x10": ("explore", (10.0, 10.0), 3, 3),
}


def test_registered_ids():
    assert set(list_scenarios()) == EXPECTED_IDS


@pytest.mark.parametrize("sid", sorted(TABLE_I))
def test_table_one_numbers(sid):
    mission, zone, n, m, target = TABLE_I[sid]
    env = uav_swarm_v2.parallel_env(sid)
    env.reset(seed=11)
    b, snap = env.brief, env.snapshot()
    assert (b.mission, b.zone_size, b.n_agents, len(b.obstacles)) == (mission, zone, n, m)
    assert np.all(b.obstacles[:, 2] == 0.2) and b.cruise_altitude_m == 1.3
    assert (snap["target"] is None) if target is None else snap["target"].tolist() == list(target)
    assert b.drone_radius_m == 0.3 and b.dt == 0.1 and b.max_speed_mps == 1.0


@pytest.mark.parametrize("sid", sorted(LADDER))
def test_ladder_rungs_keep_the_contract_and_draw_their_target(sid):
    mission, zone, n, m = LADDER[sid]
    env = uav_swarm_v2.parallel_env(sid)
    env.reset(seed=3)
    b = env.brief
    assert (b.mission, b.zone_size, b.n_agents, len(b.obstacles)) == (mission, zone, n, m)
    assert b.drone_radius_m == 0.3 and b.dt == 0.1 and b.cruise_altitude_m == 1.3
    assert "gcs" in env.possible_agents  # the same channel and station as Table I
    if mission == "find_target":
        first = env.snapshot()["target"].tolist()
        env.reset(seed=4)
        assert env.snapshot()["target"].tolist() != first  # drawn per seed, never published


def test_variants():
    assert load_scenario("explore_20x30_lossy").comms_loss_prob == 0.3
    f = load_scenario("explore_20x30_failure").faults
    assert len(f) == 1 and f[0].agent is None and f[0].window_s is not None
    assert load_scenario("find_target_20x20_random_target").target == "random"
    big = load_scenario("explore_swarm_256")
    assert big.n_agents == 256 and big.zone[0] * big.zone[1] / 256 >= 50  # sane density
    assert load_scenario("explore_swarm_64").n_agents == 64


def _check_layout(cfg, lay):
    dr = cfg.physics.drone_radius
    obs, tk = lay.obstacles, lay.takeoff
    W, H = lay.zone
    spacing, wall = layout.obstacle_spacing(cfg.obstacle_radius, dr)
    open_zone = cfg.n_obstacles == 0 and cfg.random is None  # the open ladder rungs
    assert (len(obs) == 0) == open_zone
    if len(obs) == 0:
        assert (tk > dr).all() and layout.reachable(lay.zone, obs.reshape(0, 3), dr, tk)
        return
    if len(obs) > 1:
        d = cdist(obs[:, :2], obs[:, :2]) + np.eye(len(obs)) * 1e9
        assert d.min() >= spacing - 1e-9
    assert (obs[:, 0] >= wall - 1e-9).all() and (obs[:, 0] <= W - wall + 1e-9).all()
    assert (obs[:, 1] >= wall - 1e-9).all() and (obs[:, 1] <= H - wall + 1e-9).all()
    assert cdist(tk, obs[:, :2]).min() >= layout.TAKEOFF_CLEAR_M
    assert (tk > dr).all() and (tk[:, 0] < W - dr).all() and (tk[:, 1] < H - dr).all()
    if len(tk) > 1:
        assert (cdist(tk, tk) + np.eye(len(tk)) * 1e9).min() >= 2 * dr
    if lay.target is not None:
        assert cdist(lay.target[None, :2], obs[:, :2]).min() >= layout.TARGET_CLEAR_M - 1e-9
    assert layout.reachable(lay.zone, obs, dr, tk)


@pytest.mark.parametrize("sid", sorted(EXPECTED_IDS - {"explore_swarm_256"}))
def test_layout_rules_hold_over_seeds(sid):
    cfg = load_scenario(sid)
    for seed in range(8):
        _check_layout(cfg, layout.generate(cfg, np.random.default_rng(seed)))


def test_layout_rules_hold_256():
    cfg = load_scenario("explore_swarm_256")
    _check_layout(cfg, layout.generate(cfg, np.random.default_rng(0)))


def test_reachability_detects_a_blocked_passage():
    # A wall of touching poles across a 6 x 6 zone splits it.
    poles = np.array([[x, 3.0, 0.2] for x in np.arange(0.2, 6.0, 0.35)])
    assert not layout.reachable((6.0, 6.0), poles, 0.3, np.array([[1.0, 1.0]]))
    assert layout.reachable((6.0, 6.0), poles[::4], 0.3, np.array([[1.0, 1.0]]))
    with pytest.raises(ValueError, match="splits the free space"):
        load_scenario("explore_20x30", obstacles=[[x, 15.0, 0.2] for x in np.arange(0.2, 20, 0.35)])


def test_takeoff_layouts():
    edge = layout.takeoff_points("edge", 6, (20.0, 30.0))
    assert np.allclose(edge[:, 1], 1.0) and np.ptp(edge[:, 0]) > 15  # spread along the bottom
    clus = layout.takeoff_points("clustered", 6, (20.0, 30.0))
    assert clus.max() <= 4.0 and (cdist(clus, clus) + 9 * np.eye(6)).min() >= 1.2 - 1e-9
    two_rows = layout.takeoff_points("edge", 256, (160.0, 160.0))
    assert len(np.unique(two_rows[:, 1])) == 2 and len(two_rows) == 256
    with pytest.raises(ValueError, match="n_agents"):
        layout.takeoff_points("clustered", 200, (9.0, 10.0))


def test_layouts_differ_by_seed_and_repeat_for_equal_seed():
    env = uav_swarm_v2.parallel_env("explore_20x30")
    env.reset(seed=1)
    a = env.brief.obstacles.copy()
    env.reset(seed=2)
    b = env.brief.obstacles.copy()
    env.reset(seed=1)
    assert np.array_equal(env.brief.obstacles, a) and not np.array_equal(a, b)
    fixed = uav_swarm_v2.parallel_env("explore_20x30", layout_seed=9)
    fixed.reset(seed=1)
    c = fixed.brief.obstacles.copy()
    fixed.reset(seed=2)
    assert np.array_equal(fixed.brief.obstacles, c)


def test_random_scenario_draws_zone_and_target():
    env = uav_swarm_v2.parallel_env("random")
    zones, targets = set(), []
    for seed in range(5):
        env.reset(seed=seed)
        W, H = env.brief.zone_size
        assert 8.0 <= W <= 30.0 and 8.0 <= H <= 30.0
        zones.add((W, H))
        t = env.snapshot()["target"]
        assert 0 < t[0] < W and 0 < t[1] < H
        targets.append(t)
        assert env.observation_space("uav_0").contains(
            env.step({a: np.zeros(4, np.float32) for a in env.live_drones})[0]["uav_0"]
        )
    assert len(zones) == 5


@pytest.mark.parametrize(
    "sid", ["find_target_9x10", "find_target_20x20", "find_target_20x20_random_target"]
)
def test_target_visible_from_reachable_free_space(sid):
    cfg = load_scenario(sid)
    for seed in range(5):
        lay = layout.generate(cfg, np.random.default_rng(seed))
        s = SensorSuite(lay.zone, lay.obstacles, cfg.physics.camera, 16, 4.0, 0.3)
        ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        pts = lay.target[:2] + 2.0 * np.column_stack([np.cos(ang), np.sin(ang)])
        W, H = lay.zone
        ok = (pts[:, 0] > 0.3) & (pts[:, 0] < W - 0.3) & (pts[:, 1] > 0.3) & (pts[:, 1] < H - 0.3)
        ok &= cdist(pts, lay.obstacles[:, :2]).min(1) > 0.5
        pts = pts[ok]
        yaw = np.arctan2(lay.target[1] - pts[:, 1], lay.target[0] - pts[:, 0])
        pos3 = np.column_stack([pts, np.full(len(pts), 1.3)])
        vis = s.target_visible(pos3, yaw, lay.target, np.ones(len(pts), bool))
        assert vis.sum() >= len(pts) // 2
