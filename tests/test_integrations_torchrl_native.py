"""The native TorchRL env over the batched core: specs, deaths, per-world resets, a collector,
and world b equal to the PettingZoo env with the same seed."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.integrations.torchrl_native import SwarmzooVecEnv
from torchrl.collectors import SyncDataCollector
from torchrl.envs.utils import check_env_specs

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


def east_then_stay(td):
    """World 0's drones climb and fly east (they crash); the other worlds' drones stay landed."""
    act = torch.zeros(td["uav", "observation"].shape[:-1] + (4,))
    act[0, :, 0] = 1.0
    act[0, :, 2] = 1.0
    td["uav", "action"] = act
    return td


def test_specs_and_rollout_with_deaths_and_per_world_resets():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=3, seed=3, max_steps=150)
    check_env_specs(env)
    assert env.batch_size == torch.Size([3])
    td = env.rollout(160, policy=east_then_stay, break_when_any_done=False)
    assert td.batch_size == torch.Size([3, 160])
    assert td["uav", "observation"].shape == (3, 160, 2, 45)
    assert td["state"].shape == (3, 160, 29)
    nxt = td["next"]
    crashed = nxt["uav", "info", "crashed"][0] > 0  # (T, n)
    assert crashed[:, 0].any() and crashed[:, 1].any()
    t0 = int(crashed[:, 0].nonzero()[0])
    assert not nxt["uav", "mask"][0, t0, 0] and nxt["uav", "terminated"][0, t0, 0, 0]
    assert nxt["uav", "reward"][0, t0, 0, 0] < -4.0
    # World 0 ends when its last drone crashes; it alone is reset, the others run on.
    end0 = int(nxt["done"][0, :, 0].nonzero()[0])
    assert nxt["terminated"][0, end0] and nxt["uav", "done"][0, end0].all()
    info = nxt["uav", "info"]
    assert (info["episode_end"][0, end0] == 1).all() and info["episode_end"][0, :end0].sum() == 0
    assert (info["episode_drones_crashed"][0, end0] == 2).all()
    assert td["uav", "mask"][0, end0 + 1].all()
    assert float(td["uav", "observation"][0, end0 + 1, 0, -1]) == 0.0  # elapsed restarts
    assert not nxt["done"][1:, end0].any()
    assert float(td["uav", "observation"][1, end0 + 1, 0, -1]) > 0.0
    # Worlds 1-2 (drones parked) are truncated at the step limit, every drone live to the end.
    assert nxt["truncated"][1:, 149].all() and not nxt["terminated"][1:, 149].any()
    assert nxt["uav", "mask"][1:, :149].all()


def test_collector_gathers_frames_over_resets():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=4, seed=0, max_steps=25)
    col = SyncDataCollector(env, policy=None, frames_per_batch=200, total_frames=400)
    batches = list(col)
    col.shutdown()
    assert len(batches) == 2
    for b in batches:
        assert b.numel() == 200 and b["uav", "observation"].shape[-2:] == (2, 45)
    ends = sum(int(b["next", "done"].sum()) for b in batches)
    assert ends == 4 * (100 // 25)  # 4 worlds x 4 episodes of 25 steps in 100 steps each


def test_world_b_is_the_pettingzoo_env_with_the_same_seed():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=2, seed=7)
    td = env.reset()
    ref = uav_swarm_v2.parallel_env("find_target_9x10")
    obs, _ = ref.reset(seed=8)  # world 1 has seed 7 + 1
    np.testing.assert_array_equal(td["uav", "observation"][1, 0].numpy(), obs["uav_0"])
    np.testing.assert_array_equal(td["state"][1].numpy(), ref.state())
    with pytest.raises(ValueError, match="num_envs"):
        SwarmzooVecEnv("find_target_9x10", num_envs=0)
    with pytest.raises(ValueError, match="seed"):
        SwarmzooVecEnv("find_target_9x10", num_envs=1, seed=-2)


def test_mute_station_is_left_out_and_station_none_removes_it():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=2, seed=0)
    assert env.venv.has_station and not env.station
    assert env.group_map == {"uav": ["uav_0", "uav_1"]}
    env = SwarmzooVecEnv("find_target_9x10", num_envs=2, seed=0, comm_dim=8, station="none")
    assert env.group_map == {"uav": ["uav_0", "uav_1"]} and not env.venv.has_station
    check_env_specs(env)
    assert env.full_observation_spec["uav", "observation"].shape == (2, 2, 45 + 11)
    assert env.full_action_spec["uav", "action"].shape == (2, 2, 12)


def test_comm_vectors_reach_the_next_observation_and_the_station_is_a_group():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=2, seed=5, comm_dim=8, max_steps=50)
    assert env.group_map == {"uav": ["uav_0", "uav_1"], "gcs": ["gcs"]}
    check_env_specs(env)
    lay, st_lay = env.venv.obs_layout, env.venv.station_layout
    td = env.reset()
    assert td["uav", "observation"].shape == (2, 2, 45 + 2 * 11)
    assert td["gcs", "observation"].shape == (2, 1, 1 + 2 * 11)
    assert not td["gcs", "observation"].any()  # clock 0, nothing heard yet
    c = torch.tensor([[0.5, -0.5, 0.25, 1.0, -1.0, 0.0, 0.75, 0.1], [0.3] * 8])  # per world
    g = torch.full((2, 1, 8), -0.6)
    act = torch.zeros(2, 2, 12)
    act[:, 0, 4:] = c  # uav_0 of each world broadcasts its world's vector
    td["uav", "action"], td["gcs", "action"] = act, g
    nxt = env.step(td)["next"]
    for b in range(2):
        u1 = lay.comm_slots_of(nxt["uav", "observation"][b, 1].numpy())  # slots: uav_0, gcs
        np.testing.assert_allclose(u1[0, :8], c[b].numpy(), atol=1e-6)
        assert u1[0, 8:].tolist() == pytest.approx([0.0, 0.1, 1.0])  # sender, age (s), valid
        np.testing.assert_allclose(u1[1, :8], -0.6, atol=1e-6)
        assert u1[1, 8:].tolist() == pytest.approx([2.0, 0.1, 1.0])
        u0 = lay.comm_slots_of(nxt["uav", "observation"][b, 0].numpy())  # slots: uav_1, gcs
        assert u0[0, :8].tolist() == [0.0] * 8 and u0[0, 10] == 1  # uav_1 sent zeros
        st = st_lay.comm_slots_of(nxt["gcs", "observation"][b, 0].numpy())  # uav_0, uav_1
        np.testing.assert_allclose(st[0, :8], c[b].numpy(), atol=1e-6)
        assert st[0, 8:].tolist() == pytest.approx([0.0, 0.1, 1.0])
    assert nxt["gcs", "observation"][:, 0, 0].tolist() == pytest.approx([0.1, 0.1])
    assert nxt["gcs", "reward"].shape == (2, 1, 1) and nxt["gcs", "mask"].all()
    # Without ("gcs", "action") the station is silent: a fresh world never hears it.
    td = env.reset()
    td["uav", "action"] = torch.zeros(2, 2, 12)
    for _ in range(3):
        nxt = env.step(td)["next"]
        td = nxt.exclude("gcs")
        td["uav", "action"] = torch.zeros(2, 2, 12)
    slots = lay.get(nxt["uav", "observation"].numpy(), "comm").reshape(2, 2, 2, 11)
    assert (slots[..., 0, 10] == 1).all() and (slots[..., 1, 10] == 0).all()


def test_station_world_b_matches_the_pettingzoo_env_through_a_per_world_reset():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=2, seed=3, comm_dim=8, max_steps=150)
    ref = uav_swarm_v2.parallel_env("find_target_9x10", comm_dim=8, max_steps=150)
    o, _ = ref.reset(seed=4)  # world 1 has seed 3 + 1
    rng = np.random.default_rng(0)

    def policy(td):
        act = torch.as_tensor(rng.uniform(-1, 1, (2, 2, 12)), dtype=torch.float32)
        act[0, :, :4] = torch.tensor([1.0, 0.0, 1.0, 0.0])  # world 0 flies east and crashes
        act[1, :, :4] = 0.0  # world 1's drones stay landed (and talk)
        td["uav", "action"] = act
        td["gcs", "action"] = torch.as_tensor(rng.uniform(-1, 1, (2, 1, 8)), dtype=torch.float32)
        return td

    td = env.rollout(100, policy=policy, break_when_any_done=False)
    # World 1 is the parallel env with its seed, the station's observations included.
    for t in range(100):
        acts = {a: td["uav", "action"][1, t, i].numpy() for i, a in enumerate(ref.drones)}
        acts["gcs"] = td["gcs", "action"][1, t, 0].numpy()
        drones = np.stack([o[a] for a in ref.drones])
        np.testing.assert_array_equal(td["uav", "observation"][1, t].numpy(), drones)
        np.testing.assert_array_equal(td["gcs", "observation"][1, t, 0].numpy(), o["gcs"])
        o, r, *_ = ref.step(acts)
        assert float(td["next", "gcs", "reward"][1, t, 0, 0]) == pytest.approx(r["gcs"])
    # World 0 ended (every drone crashed) and was reset alone: its station starts over.
    end0 = int(td["next", "done"][0, :, 0].nonzero()[0])
    assert td["next", "gcs", "done"][0, end0].all() and td["next", "gcs", "terminated"][0, end0]
    assert not td["next", "gcs", "mask"][0, end0] and td["gcs", "mask"][0, end0 + 1]
    assert td["next", "gcs", "info", "episode_end"][0, end0] == 1
    assert td["next", "gcs", "info", "episode_drones_crashed"][0, end0] == 2
    fresh, _ = uav_swarm_v2.parallel_env("find_target_9x10", comm_dim=8).reset(seed=0)
    np.testing.assert_array_equal(td["gcs", "observation"][0, end0 + 1, 0].numpy(), fresh["gcs"])
    assert float(td["gcs", "observation"][1, end0 + 1, 0, 0]) > 0.0  # world 1 runs on


def test_collector_with_comm_and_the_station():
    env = SwarmzooVecEnv("find_target_9x10", num_envs=4, seed=0, max_steps=25, comm_dim=8)
    col = SyncDataCollector(env, policy=None, frames_per_batch=200, total_frames=200)
    (batch,) = list(col)
    col.shutdown()
    assert batch.numel() == 200
    assert batch["uav", "action"].shape[-2:] == (2, 12)
    assert batch["gcs", "action"].shape[-2:] == (1, 8)
    assert batch["next", "gcs", "observation"].shape[-2:] == (1, 23)
    assert int(batch["next", "gcs", "done"].sum()) == int(batch["next", "done"].sum()) == 8
