"""The controller's training env: goals never drawn on the drone, swarm sizes and take-off
layouts drawn per episode, and the vectorised env over copies of different sizes."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.baselines.learned_features import ARRIVE_POS_M
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.training.controller_env import ControllerEnv, expert_action, make_vec_env
from swarmzoo.training.runs import load_hyperparams


def _expert_actions(env, fol, seen):
    """The scripted follower's action for every live drone (restarted on a new path)."""
    acts = {}
    for a in env.agents:
        if env._trackers[a] is not seen[a]:
            fol[a].reset()
            seen[a] = env._trackers[a]
        acts[a] = expert_action(env, a, fol[a])
    return acts


def _fly_expert(env: ControllerEnv, seed: int) -> dict:
    """One episode flown by the scripted follower; every goal draw and arrival is recorded."""
    draws: list[float] = []  # distance from the drone to each goal when it is drawn
    orig = env._new_goal

    def recording_new_goal(agent):
        orig(agent)
        pos = env.layout.get(env._raw[agent], "pos")[:2].astype(np.float64)
        draws.append(float(np.hypot(*(env._trackers[agent].goal - pos))))

    env._new_goal = recording_new_goal
    env.reset(seed=seed)
    fol = {a: PathFollower(env.brief) for a in env.agents}
    seen = {a: env._trackers[a] for a in env.agents}
    last: dict[str, int] = {}
    gaps: list[int] = []  # steps between consecutive arrivals of one drone
    while env.agents:
        _, rew, _, _, infos = env.step(_expert_actions(env, fol, seen))
        for a, info in infos.items():
            if info["arrived"]:
                assert rew[a] > 2.0  # the arrival bonus was paid
                if a in last:
                    gaps.append(env._t - last[a])
                last[a] = env._t
    return {"draws": draws, "gaps": gaps}


#: Home goals dominate, so a drone back on its takeoff point is often sent home again: the case
#: that paid the arrival bonus twice in a row (before goals were re-drawn).
HOME_HEAVY = {
    "n_agents": 3,
    "episode_steps": 400,
    "home_goal_prob": 0.7,
    "near_goal_prob": 0.1,
}


def test_no_goal_is_drawn_on_the_drone_and_no_free_arrival_bonus():
    env = ControllerEnv("find_target_9x10", **HOME_HEAVY)
    assert env.min_goal_dist_m > ARRIVE_POS_M
    draws, gaps = [], []
    for seed in range(3):
        r = _fly_expert(env, 20_000 + seed)
        draws += r["draws"]
        gaps += r["gaps"]
    assert len(gaps) >= 10  # the expert arrives many times
    assert min(draws) >= env.min_goal_dist_m  # every goal is a real move away
    # stopping on a goal >= 0.5 m away takes more than a couple of steps
    assert min(gaps) > 2


def test_the_legacy_goal_draw_pays_the_bonus_again_without_a_move():
    """``min_goal_dist_m=0`` is the old draw: the same episodes then have goals drawn on the
    drone and arrivals right after the previous one (what the test above rules out)."""
    env = ControllerEnv("find_target_9x10", min_goal_dist_m=0.0, **HOME_HEAVY)
    draws, gaps = [], []
    for seed in range(3):
        r = _fly_expert(env, 20_000 + seed)
        draws += r["draws"]
        gaps += r["gaps"]
    assert min(draws) < ARRIVE_POS_M
    assert min(gaps) <= 2


def test_swarm_size_and_takeoff_layout_are_drawn_per_episode():
    env = ControllerEnv(
        "explore_20x30", n_agents=[2, 16], takeoff_layouts=["edge", "clustered"], episode_steps=5
    )
    assert env.possible_agents == [f"uav_{i}" for i in range(16)]
    seen = set()
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        n = len(env.agents)
        assert 2 <= n <= 16 and env.brief.n_agents == n and set(obs) == set(env.agents)
        pts = np.array([env.brief.takeoff_point(a) for a in env.agents])
        # clustered: a 1.2 m grid from the bottom-left corner; edge: one row along y = 1 m
        clustered = n > 1 and bool(np.ptp(pts[:, 1]) > 0.5 or np.ptp(pts[:, 0]) < 10.0)
        seen.add((n, clustered))
    assert len({n for n, _ in seen}) >= 6
    assert {c for _, c in seen} == {True, False}
    # the same reset seed, the same episode
    a, _ = env.reset(seed=5)
    n5 = len(env.agents)
    b, _ = env.reset(seed=5)
    assert len(env.agents) == n5 and all(np.array_equal(a[k], b[k]) for k in a)


def test_sizes_that_do_not_fit_are_left_out():
    # edge take-off in find_target_9x10: rows of 7 drones 1.2 m apart in the lower half (4 rows)
    env = ControllerEnv("find_target_9x10", n_agents=[20, 40], takeoff_layouts=["edge"])
    assert env.n_agents_range == (20, 28)
    with pytest.raises(ValueError, match="no swarm size"):
        ControllerEnv("find_target_9x10", n_agents=[30, 40], takeoff_layouts=["edge"])
    env = ControllerEnv("random", n_agents=[12, 16], episode_steps=5)
    for seed in range(3):
        env.reset(seed=seed)
        assert 12 <= len(env.agents) <= 16
    with pytest.raises(ValueError, match="n_agents"):
        ControllerEnv("find_target_9x10", n_agents=[3, 2])
    with pytest.raises(ValueError, match="takeoff_layouts"):
        ControllerEnv("find_target_9x10", takeoff_layouts=["ring"])


def test_shipped_env_section_trains_over_varied_swarms():
    """The shipped hyperparameters: copies of 2-16 drones (padding rows inactive), clustered
    take-offs, crossing traffic, and several scenarios."""
    env_cfg = load_hyperparams("controller")["env"]
    lo, hi = env_cfg["n_agents"]
    assert lo <= 2 and hi >= 16
    assert "clustered" in env_cfg["takeoff_layouts"]
    assert env_cfg["mate_goal_prob"] > 0 and env_cfg["hold_prob"] > 0
    assert env_cfg["min_goal_dist_m"] > ARRIVE_POS_M
    assert len(set(env_cfg["scenarios"])) >= 3
    cfg = dict(env_cfg, scenarios=["explore_20x30", "random"], episode_steps=3)
    venv = make_vec_env(cfg, 2, seed=10_000)
    assert venv.max_agents == hi
    sizes = set()
    for _ in range(4):
        venv.reset()
        for c in range(2):
            live = int(venv.active_mask[c * hi : (c + 1) * hi].sum())
            assert live == len(venv.envs[c].agents) >= lo
            sizes.add(live)
        for _ in range(3):  # episode_steps: the copies reset with new sizes
            venv.step(np.zeros((venv.num_envs, 4), np.float32))
    assert len(sizes) >= 3
    venv.close()


def test_teammate_goals_lie_beyond_the_teammate_not_on_it():
    """Crossing traffic: with two drones and only teammate goals, each goal is 1-3 m beyond the
    other drone as seen from this one (its path runs past it), never on top of it."""
    env = ControllerEnv(
        "explore_20x30",
        n_agents=2,
        home_goal_prob=0.0,
        near_goal_prob=0.0,
        mate_goal_prob=1.0,
        episode_steps=200,
    )
    records = []  # (distance goal-teammate, distance drone-goal, distance drone-teammate)
    orig = env._new_goal

    def recording_new_goal(agent):
        orig(agent)
        pos = env.layout.get(env._raw[agent], "pos")[:2].astype(np.float64)
        (other,) = [a for a in env.agents if a != agent] or [None]
        if other is not None:
            mate = env.layout.get(env._raw[other], "pos")[:2].astype(np.float64)
            goal = env._trackers[agent].goal
            records.append(
                (np.hypot(*(goal - mate)), np.hypot(*(goal - pos)), np.hypot(*(mate - pos)))
            )

    env._new_goal = recording_new_goal
    for seed in range(3):
        env.reset(seed=30_000 + seed)
        fol = {a: PathFollower(env.brief) for a in env.agents}
        seen = {a: env._trackers[a] for a in env.agents}
        while env.agents:
            env.step(_expert_actions(env, fol, seen))
    rec = np.array(records)
    assert len(rec) >= 6
    assert rec[:, 0].min() > 2 * env.brief.drone_radius_m  # never on the teammate
    assert np.median(rec[:, 0]) >= 1.0
    assert np.mean(rec[:, 1] > rec[:, 2]) > 0.8  # mostly farther than the teammate: a crossing


def test_lane_goals_send_neighbours_along_parallel_lanes():
    """Lane goals: 3-10 m straight ahead along y, toward the far side of the zone."""
    env = ControllerEnv(
        "explore_20x30",
        n_agents=8,
        takeoff_layouts=["edge"],
        home_goal_prob=0.0,
        near_goal_prob=0.0,
        lane_goal_prob=1.0,
        episode_steps=5,
    )
    offs = []
    for seed in range(3):
        env.reset(seed=40_000 + seed)
        for a in env.agents:
            start = env.layout.get(env._raw[a], "pos")[:2]
            offs.append(env._trackers[a].goal - start)
    offs = np.array(offs)
    # from the bottom row: up the zone (a goal inside an obstacle is moved to the nearest free
    # spot, so only most stay within a lane's width of their own column)
    assert np.all(offs[:, 1] > 1.0)
    in_lane = (np.abs(offs[:, 0]) <= 0.35) & (offs[:, 1] >= 3.0) & (offs[:, 1] <= 10.0)
    assert in_lane.mean() >= 0.75
