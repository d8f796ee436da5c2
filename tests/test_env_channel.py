"""The env's radio channel (`swarmzoo.envs.channel`): the station party, comm vectors, byte
packets, latency, jitter, loss, range, bandwidth, bad input, determinism and the brief's copy."""

from __future__ import annotations

import dataclasses
import math
import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test, seed_test
from swarmzoo.envs import ScenarioConfig, uav_swarm_v2
from swarmzoo.envs.channel import ChannelModel, decode_packet_slots, encode_packet_slots

PK = {"packets": True, "comms_slots": 2, "comms_packet_bytes": 16}
NOISY = {"comm_dim": 8, "comms_latency_s": 0.1, "comms_jitter_s": 0.3, "comms_loss_prob": 0.3}


def make(scenario="find_target_9x10", seed=0, **kw):
    env = uav_swarm_v2.parallel_env(scenario, **kw)
    obs, _ = env.reset(seed=seed)
    return env, obs


def line(n=2, xs=(2.0, 4.0), range_m=None, **kw):
    """``n`` drones flying (2D mode) along y = 5 at ``xs`` in an empty 20 x 10 m zone."""
    d = {"id": "line", "mission": "explore", "zone": [20.0, 10.0], "n_agents": n, "mode": "2d"}
    d |= {"takeoff_layout": [[x, 5.0] for x in xs], "obstacles": [], "max_steps": 2000}
    d |= {"comms_range_m": range_m, "collision_mode": "penalty", **kw}
    return make(ScenarioConfig.from_dict(d))


def act(env, move=None, comm=None, packets=()):
    """A drone's action: ``move`` (zeros), ``comm`` (zeros), ``packets`` [(dst, payload)]."""
    return _fill(env, env.act_layout, move, comm, packets)


def st_act(env, comm=None, packets=()):
    return _fill(env, env.spaces.station_act_layout, None, comm, packets)


def _fill(env, lay, move, comm, packets):
    a = np.zeros(lay.size, np.float32)
    if move is not None:
        a[lay.slices["move"]] = move
    if comm is not None:
        a[lay.slices["comm"]] = comm
    if packets:
        ch = env.brief.comms
        a[lay.slices["packets"]] = encode_packet_slots(list(packets), ch.slots, ch.packet_bytes)
    return a


def idle(env, **over):
    """Zero actions for every live party (the station too, where it has something to say)."""
    out = {a: act(env) for a in env.live_drones}
    if "gcs" in env.agents and env.action_space("gcs").shape[0]:
        out["gcs"] = st_act(env)
    return out | over


def slots(env, obs, agent):
    lay = env.station_layout if agent == "gcs" else env.obs_layout
    return lay.comm_slots_of(obs[agent])


def inbox(env, obs, agent):
    lay = env.station_layout if agent == "gcs" else env.obs_layout
    return decode_packet_slots(lay.get(obs[agent], "packets"), env.brief.comms.packet_bytes)


# ---- PettingZoo's own tests -------------------------------------------------------------------

KINDS = [
    {},
    {"comm_dim": 8},
    {"comm_dim": 8, **PK},
    {"comm_dim": 8, "station": "none"},
    {"collision_mode": "penalty", **PK, **NOISY},  # long episodes, lossy links
]


@pytest.mark.parametrize("kw", KINDS)
def test_pettingzoo_api_and_seed_tests_pass(kw):
    env = uav_swarm_v2.parallel_env("find_target_9x10", **kw)
    assert ("gcs" in env.possible_agents) == (kw.get("station") != "none")
    parallel_api_test(env, num_cycles=300)
    api_test(uav_swarm_v2.env("find_target_9x10", **kw), num_cycles=30)
    parallel_seed_test(lambda: uav_swarm_v2.parallel_env("find_target_9x10", **kw), 100)
    seed_test(lambda: uav_swarm_v2.env("find_target_9x10", **kw), num_cycles=100)


def test_more_drones_than_packet_slots_keep_their_own_inbox_sizes():
    """Six drones read ``comms_slots`` (2) packets a step, the station one per drone (6)."""
    kw = {"comm_dim": 2, **PK}
    env = uav_swarm_v2.parallel_env("explore_20x30", **kw)
    assert env.station_layout.packet_slots == 6 and env.obs_layout.packet_slots == 2
    parallel_api_test(env, num_cycles=100)
    parallel_seed_test(lambda: uav_swarm_v2.parallel_env("explore_20x30", **kw), 50)


@pytest.mark.parametrize("kw", KINDS[:2])
def test_pettingzoo_render_test_passes(kw):
    render_test(lambda render_mode=None: uav_swarm_v2.env("find_target_9x10", render_mode, **kw))


# ---- comm vectors -----------------------------------------------------------------------------


@pytest.mark.parametrize("latency, steps", [(0.0, 1), (0.3, 3), (0.25, 3)])
def test_comm_vector_arrives_bit_equal_after_the_latency(latency, steps):
    env, obs = make(comm_dim=8, comms_latency_s=latency)
    rng = np.random.default_rng(1)
    v, w = rng.uniform(-1, 1, (2, 8)).astype(np.float32)
    assert slots(env, obs, "uav_1")[:, -1].tolist() == [0, 0]  # nothing yet
    first = idle(env, uav_0=act(env, comm=v), gcs=st_act(env, comm=w))
    for k in range(1, steps + 2):
        obs, *_ = env.step(first if k == 1 else idle(env))
        s1, s0, sg = slots(env, obs, "uav_1"), slots(env, obs, "uav_0"), slots(env, obs, "gcs")
        if k < steps:  # not before the latency: empty (all-zero) slots
            assert not s1.any() and not sg.any() and not s0.any(), k
            continue
        # Slots are the other parties in index order: payload, sender index, age, valid.
        assert s1[:, -3].tolist() == [0, 2] and s0[:, -3].tolist() == [1, 2]
        assert sg[:, -3].tolist() == [0, 1]
        if k == steps:
            for row, sent in ((s1[0], v), (sg[0], v), (s0[1], w), (s1[1], w)):
                assert row[:8].tobytes() == sent.tobytes()  # bit-equal float32
                assert row[-2] == pytest.approx(steps * 0.1) and row[-1] == 1.0
            assert not s0[0, :8].any() and s0[0, -1] == 1.0  # uav_1 sent zeros
        else:  # the zeros sent on the next step replaced it: the newest delivered
            assert not s1[0, :8].any() and s1[0, -1] == 1.0
            assert s1[0, -2] == pytest.approx(steps * 0.1)


def test_comm_values_are_clipped_and_a_silent_sender_ages():
    env, _ = make(comm_dim=2, faults=[{"agent": 0, "time_s": 0.3}])
    obs, *_ = env.step(idle(env, uav_0=act(env, comm=[5.0, -0.5])))
    assert slots(env, obs, "uav_1")[0, :2].tolist() == [1.0, -0.5]
    ages = []
    for _ in range(6):  # uav_0 fails at 0.3 s: its last vector stays, growing older
        obs, *_ = env.step(idle(env, uav_0=act(env, comm=[0.25, 0.25])))
        ages.append(float(slots(env, obs, "uav_1")[0, -2]))
    assert "uav_0" not in env.agents
    assert ages == pytest.approx([0.1, 0.1, 0.2, 0.3, 0.4, 0.5])
    assert slots(env, obs, "uav_1")[0].tolist()[:2] == [0.25, 0.25]


def _received(seed, loss=0.5, steps=300):
    """The distinct messages uav_1 and the station got of ``steps`` uav_0 sent."""
    env, obs = make(comm_dim=2, comms_loss_prob=loss, max_steps=steps + 10, seed=seed)
    got = {"uav_1": set(), "gcs": set()}
    for k in range(steps):
        obs, *_ = env.step(idle(env, uav_0=act(env, comm=[k / 512, 0.5])))
        for a, seen in got.items():
            row = slots(env, obs, a)[0]
            if row[-1] and row[-2] == pytest.approx(0.1):  # fresh: the one sent this step
                assert row[0] == np.float32(k / 512)
                seen.add(k)
    return got, env.channel_stats()


def test_loss_drops_about_half_deterministically_and_independently_per_receiver():
    got, stats = _received(0)
    sigma = math.sqrt(300 * 0.25)
    for a in ("uav_1", "gcs"):
        assert abs(len(got[a]) - 150) < 4 * sigma, (a, len(got[a]))
    assert got["uav_1"] != got["gcs"]  # each receiver draws its own loss
    assert stats.comm_sent == stats.comm_delivered + stats.comm_lost == 6 * 300
    assert abs(stats.comm_lost - 900) < 4 * math.sqrt(1800 * 0.25)
    assert _received(0) == (got, stats) and _received(1)[0] != got
    assert _received(0, loss=0.0)[1].comm_lost == 0


def test_range_limits_drone_links_and_the_station_hears_everyone():
    env, obs = line(3, xs=(2.0, 4.0, 12.0), range_m=5.0, comm_dim=1, **PK | {"comms_slots": 4})
    go = {f"uav_{i}": act(env, comm=[0.1], packets=[(2, b"x"), (3, b"y")]) for i in (0, 1)}
    go["uav_2"] = act(env, comm=[0.1], packets=[(3, b"y")])
    obs, *_ = env.step(idle(env, **go))
    heard = {a: slots(env, obs, a)[:, -1].tolist() for a in env.agents}
    # uav_0 <-> uav_1 at 2 m; uav_2 is 8 and 10 m away; the station (party 3) reaches the
    # whole zone, both ways.
    assert heard == {"uav_0": [1, 0, 1], "uav_1": [1, 0, 1], "uav_2": [0, 0, 1], "gcs": [1, 1, 1]}
    assert [s for s, _, _ in inbox(env, obs, "gcs")] == [0, 1, 2]
    assert inbox(env, obs, "uav_2") == []  # uav_0's and uav_1's packets to it are out of range
    st = env.channel_stats()
    assert st.comm_out_of_range == 4 and st.packets_out_of_range == 2
    for _ in range(100):  # uav_2 flies in; the range is measured when a message is sent
        x = env.obs_layout.get(obs["uav_2"], "pos")[0]
        move = [-1.0, 0.0, 0.0] if x > 6.5 else [0.0, 0.0, 0.0]
        obs, *_ = env.step(idle(env, uav_2=act(env, move=move, comm=[0.3])))
    assert slots(env, obs, "uav_0")[1].tolist() == pytest.approx([0.3, 2, 0.1, 1])


def test_jitter_keeps_each_link_fifo():
    env, obs = make(comm_dim=1, comms_latency_s=0.1, comms_jitter_s=0.5, max_steps=500, **PK)
    got, ages, last_sent = [], set(), -1.0
    for k in range(90):
        pk = [(1, bytes([k]))] if k < 60 else []
        obs, *_ = env.step(idle(env, uav_0=act(env, comm=[k / 128], packets=pk)))
        for src, age, payload in inbox(env, obs, "uav_1"):
            assert src == 0
            got.append(payload[0])
            ages.add(round(age, 3))
        row = slots(env, obs, "uav_1")[0]
        if row[-1]:
            sent = round(float(env.obs_layout.get(obs["uav_1"], "elapsed")[0] - row[-2]), 3)
            assert sent >= last_sent and row[0] == np.float32(round(sent * 10) / 128)
            last_sent = sent
    assert got == list(range(60))  # every packet, in the order sent
    assert len(ages) > 2  # the jitter did spread them


# ---- packets ----------------------------------------------------------------------------------


def test_unicast_and_broadcast_packets_arrive_unchanged():
    env, obs = make(**PK)
    msg = bytes(range(7, 23))  # 16 bytes: the most a packet holds here
    obs, *_ = env.step(idle(env, gcs=st_act(env, packets=[(1, msg)])))
    assert inbox(env, obs, "uav_1") == [(2, pytest.approx(0.1), msg)]
    assert inbox(env, obs, "uav_0") == [] and inbox(env, obs, "gcs") == []
    obs, *_ = env.step(idle(env, uav_0=act(env, packets=[(3, b"\x00\xffall")])))  # 3 = broadcast
    for a in ("uav_1", "gcs"):
        assert inbox(env, obs, a) == [(0, pytest.approx(0.1), b"\x00\xffall")]
    assert inbox(env, obs, "uav_0") == []
    assert env.channel_stats().sent_by_kind == {7: 1, 0: 1}


def test_a_full_inbox_queues_packets_for_later_steps_and_loses_none():
    env, obs = make(**PK)  # 2 slots per step in and out
    sent = {0: [], 2: []}
    got = {0: [], 2: []}
    for k in range(12):
        over = {}
        if k < 5:  # 4 packets a step for uav_1: twice what it can read
            sent[0] += [bytes([k, j]) for j in range(2)]
            sent[2] += [bytes([100 + k, j]) for j in range(2)]
            over = {"uav_0": act(env, packets=[(1, p) for p in sent[0][-2:]])}
            over["gcs"] = st_act(env, packets=[(1, p) for p in sent[2][-2:]])
        obs, *_ = env.step(idle(env, **over))
        box = inbox(env, obs, "uav_1")
        assert len(box) == (2 if k < 10 else 0), k
        for src, age, p in box:
            got[src].append(p)
            assert age == pytest.approx((k + 1 - p[0] % 100) * 0.1)  # it waited in the queue
    assert got == sent  # all of them, each link in the order sent
    st = env.channel_stats()
    assert st.packets_sent == st.packets_delivered == 20 and st.packets_lost == 0


# ---- bad input --------------------------------------------------------------------------------


def _bad(env, agent, field, values):
    lay = env.spaces.station_act_layout if agent == "gcs" else env.act_layout
    a = np.zeros(lay.size, np.float32)
    if field == "packets":  # raw (possibly invalid) slot rows: dst, length, first bytes
        ch = env.brief.comms
        rows = np.zeros((ch.slots, 2 + ch.packet_bytes), np.float32)
        for j, r in enumerate(values):
            rows[j, : len(r)] = r
        values = rows.reshape(-1)
    a[lay.slices[field]] = values
    return a


@pytest.mark.parametrize("agent", ["uav_1", "gcs"])
@pytest.mark.parametrize(
    "field, values, match",
    [
        ("packets", [[1, 17]], r"packets slot 0: length 17 is not in \[0, 16\].*oversized"),
        ("packets", [[0, 1], [5, 2, 1, 2]], r"packets slot 1: destination 5 is not a party"),
        ("packets", [[3, 2, 7, 256]], r"packets slot 0: bytes must lie in \[0, 255\]"),
        ("packets", [[3, -1]], r"packets slot 0: length -1 is not in \[0, 16\] \(negative\)"),
        ("packets", [[3, 1, 7, np.nan]], r"NaN or inf in field 'packets'"),  # past the length
        ("comm", [0.0, np.nan, 0.0], r"NaN or inf in field 'comm'"),
        ("comm", [0.0, 0.0, -np.inf], r"NaN or inf in field 'comm'"),
    ],
)
def test_bad_messages_are_refused_naming_the_party_and_the_field(agent, field, values, match):
    env, _ = make(comm_dim=3, **PK)
    good = idle(env)
    for bad in (_bad(env, agent, field, values), list(_bad(env, agent, field, values))):
        with pytest.raises(ValueError, match=match) as e:
            env.step(good | {agent: bad})
        assert f"actions[{agent!r}]" in str(e.value) and len(str(e.value)) < 600
    assert int(env._core.steps[0]) == 0 and env.agents == ["uav_0", "uav_1", "gcs"]
    assert env.channel_stats().packets_sent == 0
    env.step(good)  # the episode goes on


def test_wrong_shapes_and_a_missing_station_are_refused():
    env, _ = make(comm_dim=3, **PK)
    good = idle(env)
    n_act, n_st = env.act_layout.size, env.spaces.station_act_layout.size
    assert (n_act, n_st) == (4 + 3 + 2 * 18, 3 + 2 * 18)
    for agent, bad, match in [
        ("uav_0", np.zeros(4), rf"actions\['uav_0'\]: shape \(4,\), expected \({n_act},\)"),
        ("uav_0", np.zeros(n_st), rf"actions\['uav_0'\]: shape \({n_st},\)"),
        ("gcs", np.zeros(n_act), rf"actions\['gcs'\]: shape \({n_act},\), expected \({n_st},\)"),
        ("gcs", np.zeros(0), r"actions\['gcs'\]: shape \(0,\)"),
    ]:
        with pytest.raises(ValueError, match=match):
            env.step(good | {agent: bad})
    with pytest.raises(ValueError, match="missing action for live agent 'gcs'"):
        env.step({a: good[a] for a in env.live_drones})
    assert int(env._core.steps[0]) == 0


def test_the_vector_env_names_the_world_party_and_field():
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2, comm_dim=3, **PK)
    venv.reset(seed=0)
    a = np.zeros((2, 2, venv.act_dim))
    st = np.zeros((2, venv.single_station_action_space.shape[0]))
    pk = venv.act_layout.slices["packets"]
    a[1, 0, pk.start : pk.start + 2] = [1, 17]
    with pytest.raises(ValueError, match=r"actions\['1, uav_0'\] packets slot 0: length 17"):
        venv.step(a, station_actions=st)
    a[1, 0] = 0.0
    j = venv.spaces.station_act_layout.slices["packets"].start
    st[0, j : j + 2] = [9, 1]
    with pytest.raises(ValueError, match=r"actions\['0, gcs'\] packets slot 0: destination 9"):
        venv.step(a, station_actions=st)
    st[:] = 0.0
    st[1, 1] = np.nan
    with pytest.raises(ValueError, match=r"station_actions\[1\] \(world 1, gcs\).*'comm'"):
        venv.step(a, station_actions=st)
    a[0, 1, venv.act_layout.slices["comm"].start] = np.inf
    with pytest.raises(ValueError, match=r"world 0, uav_1\).*'comm'"):
        venv.step(a)
    with pytest.raises(ValueError, match=r"station_actions: expected shape \(2, 39\)"):
        venv.step(np.zeros_like(a), station_actions=np.zeros((2, 3)))
    assert venv._core.steps.tolist() == [0, 0]
    none = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2, station="none")
    none.reset(seed=0)
    with pytest.raises(ValueError, match="station_actions: this env has no station"):
        none.step(np.zeros((2, 2, 4)), station_actions=np.zeros((2, 0)))


@pytest.mark.parametrize(
    "key, value",
    [
        ("comm_dim", -1),
        ("comm_dim", 65),
        ("comm_dim", 1.5),
        ("comms_slots", 0),
        ("comms_packet_bytes", 8),
        ("station", "x"),
        ("comms_range_m", -1),
        ("comms_range_m", float("nan")),
        ("comms_jitter_s", -0.1),
        ("comms_latency_s", float("inf")),
        ("comms_loss_prob", 1.0),
        ("packets", "yes"),
    ],
)
def test_bad_channel_keys_are_refused_naming_the_key(key, value):
    for build in (uav_swarm_v2.parallel_env, uav_swarm_v2.vector_env):
        with pytest.raises(ValueError, match=key):
            build("find_target_9x10", **{key: value})


# ---- determinism and the brief ----------------------------------------------------------------


def _run(seed, steps=400, payload=None, tamper=None, **kw):
    """Random flights with random comm vectors (``payload``: a fixed one instead), resets when
    an episode ends; returns every observation and the channel's totals."""
    env, obs = make(seed=seed, max_steps=120, **(NOISY | kw))
    if tamper:
        tamper(env)
    rng = np.random.default_rng(9)
    trace, stats = [obs], []
    for _ in range(steps):
        if not env.agents:
            stats.append(env.channel_stats())
            trace.append(env.reset()[0])
            if tamper:
                tamper(env)
        acts = {}
        for a in env.agents:
            comm = rng.uniform(-1, 1, 8) if payload is None else payload
            acts[a] = st_act(env, comm) if a == "gcs" else act(env, rng.uniform(-1, 1, 4), comm)
        trace.append(env.step(acts)[0])
    return trace, stats + [env.channel_stats()]


def _same(x, y):
    return len(x) == len(y) and all(
        a.keys() == b.keys() and all(a[k].tobytes() == b[k].tobytes() for k in a)
        for a, b in zip(x, y)
    )


def test_same_seed_and_actions_give_bit_identical_observations():
    trace, stats = _run(3)
    assert len(stats) >= 3  # episodes ended (crashes, the step limit) and were reset
    assert all(s.comm_lost > 0 for s in stats)
    again, stats2 = _run(3)
    assert _same(trace, again) and stats == stats2
    other, _ = _run(4)
    assert not _same(trace, other)


def test_what_the_parties_send_never_shifts_the_channels_draws():
    """Two payloads, the same flights: the same messages are lost and delayed."""
    a, sa = _run(5, steps=150, payload=np.full(8, 0.5))
    b, sb = _run(5, steps=150, payload=np.full(8, -0.25))
    env, _ = make(**NOISY)
    for x, y in zip(a, b):
        for k in x:  # sender, age, valid of every slot
            sx, sy = slots(env, x, k)[:, -3:], slots(env, y, k)[:, -3:]
            assert sx.tobytes() == sy.tobytes()
    assert sa == sb


def test_the_brief_describes_the_channel_and_a_policy_cannot_change_it():
    kw = {"comm_dim": 4, "comms_range_m": 6.0, "comms_slots": 3, "comms_packet_bytes": 32}
    env, _ = make(**NOISY | kw | {"packets": True})
    want = ChannelModel(
        latency_s=0.1, loss_prob=0.3, jitter_s=0.3, range_m=6.0, slots=3, station_slots=3,
        queue_len=256, packet_bytes=32, comm_dim=4, packets=True, station=True,
    )  # fmt: skip
    assert env.brief.comms == want and env.brief.station_layout == env.station_layout
    with pytest.raises(dataclasses.FrozenInstanceError):
        env.brief.comms.loss_prob = 0.0

    def tamper(env):  # a policy that forces its copy, then replaces the brief altogether
        object.__setattr__(env.brief.comms, "loss_prob", 0.0)
        object.__setattr__(env.brief.comms, "latency_s", 5.0)
        perfect = ChannelModel(comm_dim=8, slots=64)
        env.brief = dataclasses.replace(env.brief, comms=perfect)

    ref = _run(6, steps=200)
    assert _same(ref[0], _run(6, steps=200, tamper=tamper)[0])
    assert ref[1] == _run(6, steps=200, tamper=tamper)[1]
    fresh, _ = make(**NOISY | kw | {"packets": True})
    assert fresh.brief.comms == want
    venv = uav_swarm_v2.vector_env("find_target_9x10", num_envs=2, **NOISY)
    venv.reset(seed=0)
    object.__setattr__(venv.brief(0).comms, "loss_prob", 0.0)
    assert venv.brief(0).comms.loss_prob == 0.3 and venv._core.channel.model.loss_prob == 0.3


def test_without_the_station_only_drones_talk():
    env, obs = make(comm_dim=2, station="none", **PK)
    assert env.possible_agents == env.drones == ["uav_0", "uav_1"]
    assert env.station_layout is None and env.brief.station_layout is None
    assert env.obs_layout.comm_slots == 1 and not env.brief.comms.station
    obs, *_ = env.step(
        {"uav_0": act(env, comm=[0.5, 0.5], packets=[(2, b"all")]), "uav_1": act(env)}
    )
    assert slots(env, obs, "uav_1")[0].tolist() == pytest.approx([0.5, 0.5, 0, 0.1, 1])
    assert inbox(env, obs, "uav_1") == [(0, pytest.approx(0.1), b"all")]  # 2 = broadcast
    with pytest.raises(ValueError, match="unknown agent 'gcs'"):
        env.step({"gcs": np.zeros(0), **{a: act(env) for a in env.live_drones}})
