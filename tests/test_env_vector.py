"""The batched core's vector env: bit-exact with the parallel env, independent worlds, autoreset."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.events import EVENT_NAMES
from swarmzoo.envs.vector_env import METRIC_NAMES


def _actions(rng: np.random.Generator, venv, t: int) -> np.ndarray:
    """Random drone actions: moves and comm vectors in [-1, 1], random valid packet outboxes."""
    B, n, lay, space = venv.num_envs, venv.n_agents, venv.act_layout, venv.single_action_space
    a = rng.uniform(-1.0, 1.0, (B, n, venv.act_dim))
    if lay.slices["move"].stop == 4 and t % 40 < 8:
        a[..., 2] = np.abs(a[..., 2])  # climb now and then: take-offs, flights, crashes
    if "packets" in lay.slices:
        s = lay.slices["packets"]
        a[..., s] = rng.uniform(space.low[s], space.high[s], (B, n, s.stop - s.start))
    return a


def _station_actions(rng: np.random.Generator, venv) -> np.ndarray | None:
    """Random station actions (comm vector, packets), or None without a station."""
    if not venv.has_station:
        return None
    space, lay = venv.single_station_action_space, venv.spaces.station_act_layout
    st = rng.uniform(space.low, space.high, (venv.num_envs, space.shape[0]))
    if "packets" in lay.slices and rng.random() < 0.5:
        st[:, lay.slices["packets"]] = 0.0  # an empty outbox now and then
    return st


def _drone_obs(env, obs) -> np.ndarray:
    return np.stack([obs[a] for a in env.drones])


def _compare_with_parallel(scenario: str, steps: int, B: int = 8, **kw) -> dict[str, int]:
    """Drive B parallel envs and one B-world vector env with the same actions (the station's
    too, where there is one); compare everything both report, the station's part included."""
    seeds = [1000 + 7 * b for b in range(B)]
    venv = uav_swarm_v2.vector_env(scenario, num_envs=B, **kw)
    envs = [uav_swarm_v2.parallel_env(scenario, **kw) for _ in range(B)]
    vobs, vinfo = venv.reset(seed=seeds)
    station = venv.has_station
    for b, (env, s) in enumerate(zip(envs, seeds)):
        obs, _ = env.reset(seed=s)
        assert np.array_equal(_drone_obs(env, obs), vobs[b])
        assert station == ("gcs" in env.agents)
        if station:
            assert np.array_equal(obs["gcs"], vinfo["station_obs"][b])
    np.testing.assert_array_equal(venv.state(), np.stack([e.state() for e in envs]))
    rng = np.random.default_rng(5)
    counts = {"deaths": 0, "episodes": 0, "checked_rows": 0, "delivered": 0}
    for t in range(steps):
        act = _actions(rng, venv, t)
        st_act = _station_actions(rng, venv)
        active = venv.active
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(act, station_actions=st_act)
        for b, env in enumerate(envs):
            live = env.live_drones
            assert [env.possible_agents.index(a) for a in live] == np.flatnonzero(
                active[b]
            ).tolist()
            actions = {a: act[b, env.possible_agents.index(a)] for a in live}
            if station:
                actions["gcs"] = st_act[b]
            obs, rew, term, trunc, info = env.step(actions)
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
            if station:
                st_final = vinfo["final_station_obs"][b] if ended else vinfo["station_obs"][b]
                assert np.array_equal(st_final, obs["gcs"]), (scenario, t, b, "gcs")
                assert vinfo["station_reward"][b] == rew["gcs"]
                assert (term["gcs"] or trunc["gcs"]) == ended and not (term["gcs"] and trunc["gcs"])
            dead = ~active[b]
            assert not vrew[b, dead].any() and not vterm[b, dead].any()
            if ended:
                counts["episodes"] += 1
                m = info[live[0]]["episode_metrics"]
                for k in METRIC_NAMES:
                    got = vinfo["final_metrics"][k][b]
                    assert (math.isnan(got) and k not in m) or got == m[k], (k, got, m.get(k))
                st = env.channel_stats()
                counts["delivered"] += st.comm_delivered + st.packets_delivered
                obs, _ = env.reset()  # continues the world's generator, as the autoreset does
                assert np.array_equal(_drone_obs(env, obs), vobs[b])
                if station:
                    assert np.array_equal(obs["gcs"], vinfo["station_obs"][b])
                assert venv.active[b].all()
            # The channel carried the same messages in both.
            assert venv._core.channel.stats[b] == env.channel_stats(), (t, b)
        np.testing.assert_array_equal(venv.state(), np.stack([e.state() for e in envs]))
    return counts


NOISY = {"comms_latency_s": 0.1, "comms_jitter_s": 0.25, "comms_loss_prob": 0.3}
PACKETS = {"packets": True, "comms_slots": 2, "comms_packet_bytes": 16}


@pytest.mark.parametrize(
    "scenario, kw",
    [
        ("find_target_9x10", {"max_steps": 160}),
        ("explore_20x30_failure", {"max_steps": 300}),
        ("explore_20x30", {"mode": "2d", "max_steps": 200}),
        ("explore_20x30_failure", {"max_steps": 300, "comm_dim": 8}),
        ("find_target_9x10", {"max_steps": 160, "comm_dim": 8, **NOISY}),
        ("explore_20x30", {"max_steps": 200, "comm_dim": 8, "comms_range_m": 4.0, **NOISY}),
        ("find_target_9x10", {"max_steps": 160, "comm_dim": 4, **PACKETS, **NOISY}),
    ],
)
def test_vector_env_is_bit_exact_with_parallel_env(scenario, kw):
    counts = _compare_with_parallel(scenario, 1000, **kw)
    # The comparison saw what it is meant to cover: deaths and many auto-resets.
    assert counts["episodes"] >= 8 * 2, counts
    assert counts["deaths"] >= 8, counts
    assert counts["checked_rows"] > 8 * 500, counts
    if kw.get("comm_dim") or kw.get("packets"):
        assert counts["delivered"] > 8 * 500, counts  # and the channel carried messages


def test_worlds_never_touch():
    """uav_0 of world 0 flies through the spot where uav_1 of world 1 hovers: no contact."""
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2)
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
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=3, max_steps=20)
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
    assert info["final_station_obs"][:, 0] == pytest.approx(2.0)  # the station's clock
    assert (info["station_obs"][:, 0] == 0).all()


def test_disabled_autoreset_waits_for_reset_worlds():
    venv = uav_swarm_v2.vector_env(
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
    ref = uav_swarm_v2.parallel_env("find_target_9x10", max_steps=5)
    o, _ = ref.reset(seed=2)
    assert np.array_equal(obs1[1], _drone_obs(ref, o))
    assert np.array_equal(venv.station_obs[1], o["gcs"])  # the station's first one too
    assert np.array_equal(venv.reset_worlds([]), obs1)
    assert obs.shape == (2, venv.n_agents, venv.obs_dim)
    venv.step(a)


def test_dead_rows_ignore_their_actions_and_read_zero():
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2)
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
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2)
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
        uav_swarm_v2.vector_env("find_target_9x10", **kw)


def test_bad_seeds_are_named():
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2)
    with pytest.raises(ValueError, match="3 seeds for 2 worlds"):
        venv.reset(seed=[1, 2, 3][:1] * 2 + [4])
    with pytest.raises(ValueError, match=">= 0"):
        venv.reset(seed=[1, -2])
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros((2, 2, 4)))
