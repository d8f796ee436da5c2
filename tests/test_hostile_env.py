"""Hostile actions and copying the env: clear errors naming the agent, nothing advances the
episode; deepcopy/pickle work before reset and raise a TypeError after it."""

from __future__ import annotations

import copy
import pickle
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from swarmzoo.envs import uav_swarm_v2


@pytest.fixture(scope="module")
def env():
    e = uav_swarm_v2.parallel_env("find_target_9x10")
    e.reset(seed=0)
    return e


def _zero(env):
    return {a: np.zeros(4, np.float32) for a in env.live_drones}


@pytest.mark.parametrize(
    "bad, match",
    [
        (["0.5", "0", "1", "0"], "not numeric.*str"),
        ("0.5 0 1 0", "not numeric"),
        ([1 + 2j, 0, 0, 0], "not numeric.*complex"),
        (np.array([1 + 1j, 0, 0, 0]), "dtype complex"),
        (np.array([True, False, True, False]), "dtype bool"),
        ([True, 0, 0, 0], "not numeric.*bool"),
        ([10**400, 0, 0, 0], "too large for a float"),
        (None, "not numeric"),
        (object(), "not numeric"),
        (np.array(["1", "2", "3", "4"]), "dtype <U1"),
        (np.zeros(4, dtype=object), "dtype object"),
        ([None] * 4, "not numeric"),
        (5.0, "not numeric"),
        (np.float64(0.5), "not numeric"),
        (np.zeros((1, 4)), r"shape \(1, 4\)"),
        ([[0, 0, 0, 0]], r"shape \(1,\)|not numeric"),
        (np.array(["2020-01-01"] * 4, dtype="datetime64[D]"), "dtype datetime64"),
        ([0, float("nan"), 0, 0], "NaN or inf"),
        (np.array([0, np.inf, 0, 0]), "NaN or inf"),
    ],
)
def test_hostile_action_is_a_named_value_error(env, bad, match):
    a = _zero(env)
    a["uav_1"] = bad
    steps = int(env._core.steps[0])
    with pytest.raises(ValueError, match=match) as e:
        env.step(a)
    assert "uav_1" in str(e.value) and len(str(e.value)) < 600
    assert int(env._core.steps[0]) == steps and env.agents == ["uav_0", "uav_1", "gcs"]


def test_accepted_action_kinds(env):
    import torch

    for good in (
        np.zeros(4, np.float16),
        np.zeros(4, np.int64),
        [0, 0.5, np.float32(0.1), np.int8(1)],
        (0, 0, 0, 0),
        torch.zeros(4),
    ):
        a = _zero(env)
        a["uav_0"] = good
        env.step(a)
    a = _zero(env)
    a[7] = np.zeros(4)
    with pytest.raises(ValueError, match="unknown agent 7"):
        env.step(a)


@settings(
    max_examples=200,
    deadline=500,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    st.one_of(
        st.lists(
            st.one_of(
                st.floats(),
                st.integers(-(10**500), 10**500),
                st.booleans(),
                st.text(max_size=4),
                st.complex_numbers(),
                st.none(),
            ),
            max_size=6,
        ),
        hnp.arrays(hnp.scalar_dtypes(), hnp.array_shapes(max_dims=2, max_side=5)),
        st.text(max_size=10),
        st.floats(),
        st.none(),
    )
)
def test_property_actions_error_contract(env, bad):
    a = _zero(env)
    a["uav_0"] = bad
    t0 = time.perf_counter()
    try:
        env.step(a)
    except ValueError as exc:
        assert "uav_0" in str(exc) and len(str(exc)) < 600
    if not env.agents:
        env.reset(seed=0)
    assert time.perf_counter() - t0 < 1.0


def test_copy_and_pickle_before_reset_give_a_fresh_env():
    e = uav_swarm_v2.parallel_env("find_target_9x10", max_steps=50)
    for c in (copy.deepcopy(e), pickle.loads(pickle.dumps(e)), copy.copy(e)):
        assert c is not e and c.config == e.config
        o1, _ = c.reset(seed=4)
        o2, _ = uav_swarm_v2.parallel_env("find_target_9x10", max_steps=50).reset(seed=4)
        assert all(np.array_equal(o1[k], o2[k]) for k in o1)


def test_copy_and_pickle_after_reset_raise_a_clear_type_error():
    e = uav_swarm_v2.parallel_env("find_target_9x10")
    e.reset(seed=0)
    for f in (copy.deepcopy, copy.copy, pickle.dumps):
        with pytest.raises(TypeError, match="after reset.*constructor"):
            f(e)
