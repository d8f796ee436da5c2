"""The field table is the one definition of every field: the layouts, the spaces' bounds, what the
core writes and the documentation all follow it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from swarmzoo.envs import field_docs, uav_swarm, uav_swarm_v2
from swarmzoo.envs.field_table import (
    ACTION,
    DRONE_OBS,
    FLIGHT_STATES,
    STATE,
    STATE_DRONE_FIELDS,
    STATION_OBS,
)
from swarmzoo.envs.spaces import STATE_PER_DRONE, extents

PAGE = Path(__file__).resolve().parents[1] / "docs" / "observations.md"


def test_the_committed_field_page_is_the_render_of_the_table():
    assert PAGE.read_text(encoding="utf-8") == field_docs.markdown(), (
        "docs/observations.md is stale: python -m swarmzoo.envs.field_docs > docs/observations.md"
    )


def test_the_env_page_shows_the_render_of_the_table():
    assert field_docs.rst_table() in uav_swarm.UavSwarmEnv.__doc__, (
        "UavSwarmEnv's observation table is stale: paste swarmzoo.envs.field_docs.rst_table()"
    )


def test_the_design_doc_links_the_field_page():
    design = (PAGE.parent / "design.md").read_text(encoding="utf-8")
    assert "(observations.md)" in design


@pytest.mark.parametrize(
    "overrides",
    [{}, {"comm_dim": 3}, {"packets": True, "comm_dim": 2}, {"station": "none", "mode": "2d"}],
)
def test_layouts_follow_the_table_order(overrides):
    env = uav_swarm_v2.parallel_env("find_target_9x10", **overrides)
    names = [f.name for f in DRONE_OBS]
    assert list(env.obs_layout.names) == [k for k in names if k in env.obs_layout.slices]
    assert env.obs_layout.names[:9] == tuple(names[:9])
    if env.station_layout is not None:
        st = [f.name for f in STATION_OBS]
        assert list(env.station_layout.names) == [k for k in st if k in env.station_layout.slices]
    acts = [f.name for f in ACTION]
    assert list(env.act_layout.names) == [k for k in acts if k in env.act_layout.slices]
    assert list(env.state_layout) == ["drones", *(f.name for f in STATE)]
    assert STATE_PER_DRONE == sum(
        env.obs_layout.slices[k].stop - env.obs_layout.slices[k].start for k in STATE_DRONE_FIELDS
    )


def test_bounds_are_the_table_rows_on_the_scenario_extents():
    env = uav_swarm_v2.parallel_env("explore_20x30", comm_dim=2)
    e = extents(env.config)
    assert (e.W, e.H) == env.config.largest_zone == (20.0, 30.0)
    sp, L = env.observation_space("uav_0"), env.obs_layout
    for f in DRONE_OBS:
        if f.name not in L.slices:
            continue
        low, high = f.bounds(e)
        s = L.slices[f.name]
        k = s.stop - s.start
        assert np.array_equal(sp.low[s], np.resize(np.float32(low), k)), f.name
        assert np.array_equal(sp.high[s], np.resize(np.float32(high), k)), f.name
    assert sp.high[L.slices["pos"]].tolist() == [20.0, 30.0, 3.0]


def test_the_core_writes_each_field_where_the_table_puts_it():
    env = uav_swarm_v2.parallel_env("find_target_9x10", comm_dim=2)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(15):
        acts = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents}
        obs, *_ = env.step(acts)
    w, L = env.world, env.obs_layout
    states = [FLIGHT_STATES[k] for k in w.state.tolist()]
    for i, a in enumerate(env.drones):
        if a not in obs:
            continue
        o = obs[a]
        assert np.allclose(L.get(o, "pos"), np.append(w.pos[i], w.z[i]), atol=1e-5)
        assert np.allclose(L.get(o, "vel"), np.append(w.vel[i], w.vz[i]), atol=1e-5)
        assert np.allclose(L.get(o, "yaw"), w.yaw[i], atol=1e-6)
        assert L.flight_state(o) == states[i]
        assert np.allclose(L.get(o, "elapsed"), 15 * env.config.physics.dt)
    state = env.state()
    rows = state[env.state_layout["drones"]].reshape(env.n, STATE_PER_DRONE)
    assert np.allclose(rows[:, :3], np.column_stack((w.pos, w.z)), atol=1e-5)
    assert np.allclose(rows[:, 3], w.yaw, atol=1e-6)
