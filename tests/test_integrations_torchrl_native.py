"""The native TorchRL env over the batched core: specs, deaths, per-world resets, a collector,
and world b equal to the PettingZoo env with the same seed."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from swarmzoo.envs import uav_swarm_v1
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
    ref = uav_swarm_v1.parallel_env("find_target_9x10")
    obs, _ = ref.reset(seed=8)  # world 1 has seed 7 + 1
    np.testing.assert_array_equal(td["uav", "observation"][1, 0].numpy(), obs["uav_0"])
    np.testing.assert_array_equal(td["state"][1].numpy(), ref.state())
    with pytest.raises(ValueError, match="num_envs"):
        SwarmzooVecEnv("find_target_9x10", num_envs=0)
    with pytest.raises(ValueError, match="seed"):
        SwarmzooVecEnv("find_target_9x10", num_envs=1, seed=-2)
