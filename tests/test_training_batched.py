"""SB3 on the batched core: the drone-row adapter and the masked PPO."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.training.batched_vec import BatchedVecEnv
from swarmzoo.training.masked_ppo import MaskedPPO, MaskedRolloutBuffer


def _env(B: int = 6, **kw) -> BatchedVecEnv:
    kw.setdefault("max_steps", 120)
    return BatchedVecEnv(uav_swarm_v2.vector_env("find_target_9x10", num_envs=B, **kw))


def test_rows_follow_the_vector_env_and_dead_rows_go_inactive():
    env = _env()
    env.seed(10_000)
    obs = env.reset()
    assert obs.shape == (12, env.observation_space.shape[0]) and env.active_mask.all()
    rng = np.random.default_rng(0)
    deaths = episodes = inactive_steps = 0
    for t in range(400):
        a = rng.uniform(-1, 1, (12, 4))
        a[:, 2] = np.abs(a[:, 2])  # climb and fly: crashes
        before = env.active_mask.copy()
        obs, rew, done, infos = env.step(a)
        assert np.array_equal(env.acted_mask, before)
        for r in range(12):
            if not before[r]:  # inactive: zero reward, done, no episode entry
                inactive_steps += 1
                assert rew[r] == 0.0 and done[r] and "episode" not in infos[r]
            elif done[r]:
                episodes += 1
                assert infos[r]["terminal_observation"].shape == obs[r].shape
                assert infos[r]["episode"]["l"] >= 1
        world_ended = done.reshape(6, 2).all(axis=1)
        deaths += int(np.count_nonzero(before & done & ~np.repeat(world_ended, 2)))
        assert not obs[~env.active_mask].any()  # rows that are out read zeros
    assert deaths > 0 and inactive_steps > 0 and episodes > 12


def test_masked_buffer_yields_only_live_samples():
    env = _env(B=4)
    env.seed(10_001)
    model = MaskedPPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    buf = model.rollout_buffer
    assert isinstance(buf, MaskedRolloutBuffer)
    masks = buf.masks.copy()
    assert 0.0 < masks.mean() < 1.0  # deaths happened, some rows were live
    n = sum(len(s.actions) for s in buf.get(64))
    assert n == int(masks.sum())
    # Every yielded observation is a live row's: none of them is the all-zero inactive one.
    assert all(np.abs(s.observations.numpy()).sum(axis=1).min() > 0 for s in buf.get(64))
    assert model.num_timesteps == 512 and len(model.ep_info_buffer) > 0


def test_masked_ppo_is_reproducible_and_refuses_an_env_without_masks():
    def train() -> list[np.ndarray]:
        env = _env(B=2)
        env.seed(10_002)
        m = MaskedPPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=3, device="cpu")
        m.learn(128)
        return [p.detach().numpy().copy() for p in m.policy.parameters()]

    a, b = train(), train()
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    from stable_baselines3.common.env_util import make_vec_env

    plain = make_vec_env("Pendulum-v1", n_envs=1)
    m = MaskedPPO("MlpPolicy", plain, n_steps=16, batch_size=16, device="cpu")
    with pytest.raises(TypeError, match="acted_mask"):
        m.learn(16)


def test_adapter_refuses_a_vector_env_without_same_step_autoreset():
    with pytest.raises(ValueError, match="same_step"):
        BatchedVecEnv(
            uav_swarm_v2.vector_env("find_target_9x10", num_envs=2, autoreset_mode="disabled")
        )
