"""The batched core's vector env: bit-exact with the parallel env, independent worlds, autoreset."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmzoo.envs import uav_swarm_v1
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.vector_env import METRIC_NAMES


def _actions(rng: np.random.Generator, B: int, n: int, dim: int, t: int) -> np.ndarray:
    a = rng.uniform(-1.0, 1.0, (B, n, dim))
    if dim == 4 and t % 40 < 8:
        a[..., 2] = np.abs(a[..., 2])  # climb now and then: take-offs, flights, crashes
    return a


def _compare_with_parallel(scenario: str, steps: int, B: int = 8, **kw) -> dict[str, int]:
    """Drive B parallel envs and one B-world vector env with the same actions; compare all."""
    seeds = [1000 + 7 * b for b in range(B)]
    venv = uav_swarm_v1.vector_env(scenario, num_envs=B, **kw)
    envs = [uav_swarm_v1.parallel_env(scenario, **kw) for _ in range(B)]
    vobs, _ = venv.reset(seed=seeds)
    for b, (env, s) in enumerate(zip(envs, seeds)):
        obs, _ = env.reset(seed=s)
        assert np.array_equal(np.stack([obs[a] for a in env.possible_agents]), vobs[b])
    np.testing.assert_array_equal(venv.state(), np.stack([e.state() for e in envs]))
    rng = np.random.default_rng(5)
    n, dim = venv.n_agents, venv.act_dim
    counts = {"deaths": 0, "episodes": 0, "checked_rows": 0}
    for t in range(steps):
        act = _actions(rng, B, n, dim, t)
        active = venv.active
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(act)
        for b, env in enumerate(envs):
            live = list(env.agents)
            assert [env.possible_agents.index(a) for a in live] == np.flatnonzero(
                active[b]
            ).tolist()
            obs, rew, term, trunc, info = env.step(
                {a: act[b, env.possible_agents.index(a)] for a in live}
            )
            ended = not env.agents
            assert bool(vinfo["ended"][b]) == ended
            final = vinfo["final_obs"][b] if ended else vobs[b]
            for a in live:
                i = env.possible_agents.index(a)
                assert np.array_equal(final[i], obs[a]), (scenario, t, b, a)
                assert vrew[b, i] == rew[a] and vterm[b, i] == term[a]
                assert vtrunc[b, i] == trunc[a]
                assert [int(info[a][k]) for k in EVENT_NAMES] == vinfo["events"][b, i].tolist()
                counts["deaths"] += int(term[a] and not ended)
                counts["checked_rows"] += 1
            dead = ~active[b]
            assert not vrew[b, dead].any() and not vterm[b, dead].any()
            if ended:
                counts["episodes"] += 1
                m = info[live[0]]["episode_metrics"]
                for k in METRIC_NAMES:
                    got = vinfo["final_metrics"][k][b]
                    assert (math.isnan(got) and k not in m) or got == m[k], (k, got, m.get(k))
                obs, _ = env.reset()  # continues the world's generator, as the autoreset does
                assert np.array_equal(np.stack([obs[a] for a in env.possible_agents]), vobs[b])
                assert venv.active[b].all()
        np.testing.assert_array_equal(venv.state(), np.stack([e.state() for e in envs]))
    return counts


@pytest.mark.parametrize(
    "scenario, kw",
    [
        ("find_target_9x10", {"max_steps": 160}),
        ("explore_20x30_failure", {"max_steps": 300}),
        ("explore_20x30", {"mode": "2d", "max_steps": 200}),
    ],
)
def test_vector_env_is_bit_exact_with_parallel_env(scenario, kw):
    counts = _compare_with_parallel(scenario, 1000, **kw)
    # The comparison saw what it is meant to cover: deaths and many auto-resets.
    assert counts["episodes"] >= 8 * 2, counts
    assert counts["deaths"] >= 8, counts
    assert counts["checked_rows"] > 8 * 500, counts


def test_worlds_never_touch():
    """uav_0 of world 0 flies through the spot where uav_1 of world 1 hovers: no contact."""
    venv = uav_swarm_v1.vector_env("find_target_9x10", num_envs=2)
    venv.reset(seed=[3, 3])  # the same layout in both worlds
    core = venv._core
    a = np.zeros((2, venv.n_agents, 4))
    for _ in range(15):  # world 0: uav_0 climbs; world 1: uav_1 climbs
        a[0, 0] = [0, 0, 1, 0]
        a[1, 1] = [0, 0, 1, 0]
        venv.step(a)
    start, goal = core.world.pos[0, 0].copy(), core.world.pos[1, 1].copy()
    z0, z1 = core.world.z[0, 0], core.world.z[1, 1]
    assert abs(z0 - z1) < 0.1  # same altitude: in one space they would collide
    closest = np.inf
    for _ in range(80):
        d = goal - core.world.pos[0, 0]
        a[:] = 0.0
        a[0, 0, :2] = d / max(np.linalg.norm(d), 1e-9)
        venv.step(a)
        closest = min(closest, float(np.linalg.norm(core.world.pos[0, 0] - goal)))
    assert closest < 0.15, (start, goal, closest)
    assert core.world.total_collisions.tolist() == [0, 0]
    assert venv.active.all()


def test_same_step_autoreset_reports_the_finished_episode():
    venv = uav_swarm_v1.vector_env("find_target_9x10", num_envs=3, max_steps=20)
    venv.reset(seed=0)
    a = np.zeros((3, venv.n_agents, 4))
    for t in range(20):
        obs, _, _, trunc, info = venv.step(a)
    assert info["ended"].all() and info["_final_obs"].all() and trunc.all()
    assert np.isfinite(info["final_metrics"]["time_s"]).all()
    assert info["final_metrics"]["time_s"].tolist() == pytest.approx([2.0] * 3)
    assert info["final_active"].all()
    el = venv.obs_layout.slices["elapsed"]
    assert (obs[..., el] == 0).all()  # the new episodes' first observations
    assert info["final_obs"][..., el] == pytest.approx(2.0)


def test_disabled_autoreset_waits_for_reset_worlds():
    venv = uav_swarm_v1.vector_env(
        "find_target_9x10", num_envs=2, max_steps=5, autoreset_mode="disabled"
    )
    venv.reset(seed=[1, 2])
    a = np.zeros((2, venv.n_agents, 4))
    for _ in range(5):
        venv.step(a)
    with pytest.raises(RuntimeError, match="reset_worlds"):
        venv.step(a)
    obs = venv.reset_worlds(np.array([True, False]))
    with pytest.raises(RuntimeError, match=r"worlds \[1\]"):
        venv.step(a)
    obs1 = venv.reset_worlds([1], seed=2)
    ref = uav_swarm_v1.parallel_env("find_target_9x10", max_steps=5)
    o, _ = ref.reset(seed=2)
    assert np.array_equal(obs1[1], np.stack([o[k] for k in ref.possible_agents]))
    assert np.array_equal(venv.reset_worlds([]), obs1)
    assert obs.shape == (2, venv.n_agents, venv.obs_dim)
    venv.step(a)


def test_dead_rows_ignore_their_actions_and_read_zero():
    venv = uav_swarm_v1.vector_env("find_target_9x10", num_envs=2)
    venv.reset(seed=4)
    core = venv._core
    core.world.fail(0, 1)
    core.live[0, 1] = False
    a = np.zeros((2, venv.n_agents, 4))
    a[0, 1] = np.nan  # a dead drone's action is not read
    obs, rew, term, _, _ = venv.step(a)
    assert not obs[0, 1].any() and rew[0, 1] == 0.0 and not term[0, 1]
    a[1, 0] = np.inf
    with pytest.raises(ValueError, match=r"world 1, uav_0"):
        venv.step(a)


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((2, 2, 3)), r"shape \(2, 2, 4\)"),
        (np.full((2, 2, 4), "x"), "real numbers"),
        ([[[0, 0, 0]]], "shape"),
    ],
)
def test_bad_actions_are_named(bad, match):
    venv = uav_swarm_v1.vector_env("find_target_9x10", num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        venv.step(bad)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": True}, "num_envs"),
        ({"autoreset_mode": "next_step"}, "autoreset_mode"),
        ({"n_agents": -1}, "n_agents"),
    ],
)
def test_bad_construction_is_named(kw, match):
    with pytest.raises(ValueError, match=match):
        uav_swarm_v1.vector_env("find_target_9x10", **kw)


def test_bad_seeds_are_named():
    venv = uav_swarm_v1.vector_env("find_target_9x10", num_envs=2)
    with pytest.raises(ValueError, match="3 seeds for 2 worlds"):
        venv.reset(seed=[1, 2, 3][:1] * 2 + [4])
    with pytest.raises(ValueError, match=">= 0"):
        venv.reset(seed=[1, -2])
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros((2, 2, 4)))
