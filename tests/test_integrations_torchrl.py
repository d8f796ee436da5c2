"""TorchRL: `pettingzoo_env` rolls out through deaths and episode ends (real PettingZooWrapper)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.integrations.numeric_infos import FixedInfoKeys
from swarmzoo.integrations.torchrl_env import pettingzoo_env
from torchrl.envs.utils import check_env_specs

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


def climb_and_fly_east(td):
    """Every drone climbs and flies +x at full speed: it takes off, then hits an obstacle or the
    east wall within a few seconds and crashes (collision_mode="crash", the default)."""
    act = torch.zeros(td["uav", "observation"].shape[:-1] + (4,))
    act[..., 0] = 1.0
    act[..., 2] = 1.0
    td["uav", "action"] = act
    return td


def test_rollout_with_deaths_and_episode_ends():
    env = pettingzoo_env("find_target_9x10", seed=3, max_steps=150)
    check_env_specs(env)
    T = 400
    td = env.rollout(T, policy=climb_and_fly_east, break_when_any_done=False)
    assert td.batch_size == torch.Size([T])
    assert td["uav", "observation"].shape == (T, 2, 45)
    assert td["uav", "action"].shape == (T, 2, 4)
    assert td["next", "uav", "reward"].shape == (T, 2, 1)
    assert td["state"].shape == (T, env.unwrapped.state_space.shape[0]) == (T, 29)
    nxt = td["next"]
    crashed = nxt["uav", "info", "crashed"] > 0
    assert crashed.any(), "flying into the wall should crash drones"
    # A drone that crashes is masked out from that step on, and is done.
    t, i = crashed.nonzero()[0].tolist()
    assert not nxt["uav", "mask"][t, i]
    assert nxt["uav", "terminated"][t, i, 0] and nxt["uav", "done"][t, i, 0]
    assert nxt["uav", "reward"][t, i, 0] < -4.0  # the -5 crash penalty reaches TorchRL
    # The world's episode ends only when every drone is done, then the env resets.
    done = nxt["done"].squeeze(-1)
    ends = done.nonzero().flatten().tolist()
    assert len(ends) >= 2
    for e in ends:
        assert nxt["uav", "done"][e].all()
        assert (nxt["uav", "info", "episode_end"][e].amax() == 1).item()
        if e + 1 < T:  # the reset: every drone back, unmasked, at elapsed 0
            assert td["uav", "mask"][e + 1].all()
            assert (td["uav", "observation"][e + 1, :, -1] == 0).all()
    not_end = ~done
    assert (nxt["uav", "info", "episode_end"][not_end] == 0).all()
    # Deaths before the end do not end the episode: some step has a drone masked, not done.
    partial = (~nxt["uav", "mask"]).any(-1) & not_end
    assert partial.any()
    # An all-crash episode is terminated, not truncated, and its drones_lost metric says 2.
    e = ends[0]
    assert nxt["terminated"][e] and not nxt["truncated"][e]
    assert nxt["uav", "info", "episode_drones_lost"][e].amax() == 2


def test_truncation_at_the_step_limit_keeps_every_drone():
    env = pettingzoo_env("find_target_9x10", seed=0, max_steps=20, collision_mode="penalty")
    td = env.rollout(45, break_when_any_done=False)
    done = td["next", "done"].squeeze(-1)
    assert done.nonzero().flatten().tolist() == [19, 39]
    assert td["next", "truncated"][19] and not td["next", "terminated"][19]
    assert td["next", "uav", "mask"][:19].all()
    assert td["next", "uav", "info", "episode_time_s"][19] == pytest.approx(2.0)


def test_fixed_info_keys_same_every_step_and_bad_input():
    env = FixedInfoKeys(uav_swarm_v2.parallel_env("find_target_9x10", max_steps=3))
    _, infos = env.reset(seed=0)
    keys = {a: set(i) for a, i in infos.items()}
    assert {"episode_success", "episode_drones_lost", "episode_end", "crashed"} <= keys["uav_0"]
    # The station has no events: its infos are the episode keys alone.
    assert keys["gcs"] == {k for k in keys["uav_0"] if k.startswith("episode_")}
    while env.agents:
        _, _, _, _, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        for a, info in infos.items():
            assert set(info) == keys[a]
            assert all(isinstance(v, (int, float)) for v in info.values())
    assert infos["uav_0"]["episode_end"] == 1 and infos["gcs"]["episode_end"] == 1
    with pytest.raises(TypeError, match="swarmzoo parallel env"):
        FixedInfoKeys(object())
    with pytest.raises(ValueError, match="seed"):
        pettingzoo_env("find_target_9x10", seed=-1)
    with pytest.raises(ValueError, match="no_such_field"):
        pettingzoo_env("find_target_9x10", no_such_field=1)


def test_mute_station_is_hidden_and_station_none_removes_it():
    for kw in ({}, {"station": "none"}):
        env = pettingzoo_env("find_target_9x10", seed=0, max_steps=10, **kw)
        assert env.group_map == {"uav": ["uav_0", "uav_1"]}
        td = env.rollout(12, break_when_any_done=False)
        assert set(td.keys()) >= {"uav", "state"} and "gcs" not in td
        assert td["next", "done"].squeeze(-1).nonzero().flatten().tolist() == [9]
    env = pettingzoo_env("find_target_9x10", seed=0, comm_dim=8, station="none")
    assert env.group_map == {"uav": ["uav_0", "uav_1"]}
    assert env.full_observation_spec["uav", "observation"].shape == (2, 45 + 11)


def test_talking_station_is_its_own_group_and_comm_reaches_every_party():
    env = pettingzoo_env("find_target_9x10", seed=1, comm_dim=8, max_steps=6)
    assert env.group_map == {"uav": ["uav_0", "uav_1"], "gcs": ["gcs"]}
    check_env_specs(env)
    lay, st_lay = env.unwrapped.obs_layout, env.unwrapped.station_layout
    c0 = torch.linspace(-0.8, 0.8, 8)  # what uav_0 broadcasts
    g = torch.full((8,), 0.25)  # what the station broadcasts

    def talk(td):
        act = torch.zeros(2, 12)
        act[0, 4:] = c0
        td["uav", "action"] = act
        td["gcs", "action"] = g[None]
        return td

    T = 8
    td = env.rollout(T, policy=talk, break_when_any_done=False)
    assert td["uav", "observation"].shape == (T, 2, 45 + 2 * 11)
    assert td["gcs", "observation"].shape == (T, 1, 1 + 2 * 11)
    assert td["gcs", "action"].shape == (T, 1, 8)
    nxt = td["next"]
    # Latency 0: what is sent at a step is in the receivers' observations after it.
    u1 = lay.comm_slots_of(nxt["uav", "observation"][0, 1].numpy())  # slots: uav_0, gcs
    np.testing.assert_allclose(u1[0, :8], c0.numpy(), atol=1e-6)
    assert u1[0, 8:].tolist() == pytest.approx([0.0, 0.1, 1.0])  # sender 0, age 0.1 s, valid
    np.testing.assert_allclose(u1[1, :8], g.numpy(), atol=1e-6)
    assert u1[1, 8] == 2 and u1[1, 10] == 1
    st = st_lay.comm_slots_of(nxt["gcs", "observation"][0, 0].numpy())  # slots: uav_0, uav_1
    np.testing.assert_allclose(st[0, :8], c0.numpy(), atol=1e-6)
    assert st[1, :8].tolist() == [0.0] * 8 and st[1, 10] == 1  # uav_1 sent zeros
    assert nxt["gcs", "observation"][0, 0, 0] == pytest.approx(0.1)  # the station's clock
    # The station never dies: it leaves (mask False) and is done with its world's episode.
    assert td["gcs", "mask"].all() and nxt["gcs", "mask"][:5].all() and not nxt["gcs", "mask"][5]
    done = nxt["done"].squeeze(-1)
    assert done.nonzero().flatten().tolist() == [5]
    assert (nxt["gcs", "done"].squeeze(-1).squeeze(-1) == done).all()
    assert nxt["gcs", "truncated"][5].all() and nxt["gcs", "info", "episode_end"][5] == 1
    assert torch.isfinite(nxt["gcs", "reward"]).all()
