"""ParallelVecEnv against SB3's VecEnv expectations, on a tiny fake PettingZoo parallel env."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor
from swarmzoo.training.vec_adapter import ParallelVecEnv


class FakeParallel(ParallelEnv):
    """Agent ``i`` dies (terminates) after ``death[i]`` steps; everyone is truncated at
    ``limit``. Observation = [agent index, step, last action[0], seed marker]; reward = 1 + i."""

    metadata: ClassVar[dict] = {"name": "fake_v0"}

    def __init__(self, n_agents: int = 3, death: tuple[int, ...] = (2, 4, 99), limit: int = 6):
        self.possible_agents = [f"a{i}" for i in range(n_agents)]
        self.death = death
        self.limit = limit
        self.render_mode = None
        self.reset_seeds: list[int | None] = []
        self.received: list[dict] = []
        self._obs = spaces.Box(-100.0, 100.0, (4,), np.float32)
        self._act = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def observation_space(self, agent):
        return self._obs

    def action_space(self, agent):
        return self._act

    def _o(self, i: int, a0: float = 0.0) -> np.ndarray:
        marker = -1.0 if self._seed is None else float(self._seed % 97) + 1.0
        return np.array([i, self.t, a0, marker], dtype=np.float32)

    def reset(self, seed=None, options=None):
        self.reset_seeds.append(seed)
        self._seed = seed
        self.t = 0
        self.agents = list(self.possible_agents)
        return {a: self._o(i) for i, a in enumerate(self.possible_agents)}, {
            a: {} for a in self.agents
        }

    def step(self, actions):
        self.received.append(dict(actions))
        assert set(actions) == set(self.agents), (actions.keys(), self.agents)
        self.t += 1
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        for a in list(self.agents):
            i = self.possible_agents.index(a)
            obs[a] = self._o(i, float(actions[a][0]))
            rew[a] = 1.0 + i
            term[a] = self.t >= self.death[i]
            trunc[a] = self.t >= self.limit and not term[a]
            info[a] = {"is_success": bool(term[a])}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, info


def make(n_copies=2, **kw) -> ParallelVecEnv:
    return ParallelVecEnv([lambda: FakeParallel(**kw) for _ in range(n_copies)])


def test_shapes_and_spaces():
    venv = make(2)
    assert venv.num_envs == 6 and venv.max_agents == 3
    obs = venv.reset()
    assert obs.shape == (6, 4) and obs.dtype == np.float32
    assert venv.observation_space.shape == (4,) and venv.action_space.shape == (2,)
    np.testing.assert_array_equal(obs[:, 0], [0, 1, 2, 0, 1, 2])
    assert venv.active_mask.all()
    obs, rew, dones, infos = venv.step(np.zeros((6, 2), np.float32))
    assert obs.shape == (6, 4) and rew.shape == (6,) and dones.shape == (6,)
    assert rew.dtype == np.float32 and dones.dtype == bool and len(infos) == 6
    with pytest.raises(ValueError, match="action rows"):
        venv.step(np.zeros((5, 2), np.float32))


def test_actions_routed_to_right_agent_and_dead_rows_ignored():
    venv = make(2)
    venv.reset()
    acts = np.arange(12, dtype=np.float32).reshape(6, 2) / 100
    obs, *_ = venv.step(acts)
    np.testing.assert_allclose(obs[:, 2], acts[:, 0])
    venv.step(acts)  # a0 dies at t=2
    venv.step(acts)
    last = venv.envs[1].received[-1]
    assert set(last) == {"a1", "a2"}  # dead a0 got no action
    np.testing.assert_allclose(last["a1"], acts[4])


def test_death_done_then_inactive_rows_done_every_step_until_copy_reset():
    venv = make(1)  # a0 dies at 2, a1 at 4, a2 truncated at 6
    venv.reset()
    zeros = np.zeros((3, 2), np.float32)
    log = [venv.step(zeros) for _ in range(7)]
    dones = np.array([d for _, _, d, _ in log])
    # step k (1-based) -> index k-1; after death the row is done on every step until the reset
    np.testing.assert_array_equal(dones[:, 0], [0, 1, 1, 1, 1, 1, 0])
    np.testing.assert_array_equal(dones[:, 1], [0, 0, 0, 1, 1, 1, 0])
    np.testing.assert_array_equal(dones[:, 2], [0, 0, 0, 0, 0, 1, 0])
    obs2, _rew2, _, info2 = log[1]
    assert info2[0]["episode"] == {"r": 2.0, "l": 2, "t": info2[0]["episode"]["t"]}
    assert info2[0]["TimeLimit.truncated"] is False and info2[0]["is_success"] is True
    np.testing.assert_array_equal(info2[0]["terminal_observation"], [0, 2, 0, -1])
    np.testing.assert_array_equal(obs2[0], 0.0)  # inactive row gets zero observation
    np.testing.assert_array_equal(venv.active_mask, [1, 1, 1])  # after the last reset
    _obs3, rew3, _, info3 = log[2]
    assert rew3[0] == 0.0 and info3[0]["inactive"] is True and "episode" not in info3[0]
    np.testing.assert_array_equal(info3[0]["terminal_observation"], 0.0)
    # step 6: a2 truncated -> real end with bootstrap flag; a0, a1 inactive, no episode entry
    obs6, rew6, _, info6 = log[5]
    assert info6[2]["TimeLimit.truncated"] is True and info6[2]["episode"]["l"] == 6
    assert info6[2]["episode"]["r"] == 18.0
    for r in (0, 1):
        assert info6[r]["inactive"] is True and "episode" not in info6[r] and rew6[r] == 0.0
    # the returned observation is the reset observation
    np.testing.assert_array_equal(obs6[:, 1], 0.0)
    np.testing.assert_array_equal(obs6[:, 0], [0, 1, 2])
    assert len(venv.envs[0].reset_seeds) == 2


def test_active_mask_tracks_deaths():
    venv = make(1)
    venv.reset()
    zeros = np.zeros((3, 2), np.float32)
    masks = []
    for _ in range(6):
        venv.step(zeros)
        masks.append(venv.active_mask.copy())
    np.testing.assert_array_equal(masks[1], [0, 1, 1])
    np.testing.assert_array_equal(masks[3], [0, 0, 1])
    np.testing.assert_array_equal(masks[5], [1, 1, 1])  # copy reset


def test_rewards_zero_for_inactive_and_episode_info_only_on_real_ends():
    venv = make(2)
    venv.reset()
    n_episode = 0
    for _ in range(12):
        _, rew, dones, infos = venv.step(np.zeros((6, 2), np.float32))
        for r in range(6):
            if infos[r].get("inactive"):
                assert rew[r] == 0.0
            if "episode" in infos[r]:
                n_episode += 1
                assert dones[r]
    assert n_episode == 2 * 3 * 2  # two full copy-episodes of 6 steps, three agents, two copies


def test_padding_rows_permanently_inactive():
    venv = ParallelVecEnv(
        [lambda: FakeParallel(2, (3, 99), 4), lambda: FakeParallel(3, (3, 99, 99), 4)]
    )
    assert venv.num_envs == 6
    obs = venv.reset()
    np.testing.assert_array_equal(venv.active_mask, [1, 1, 0, 1, 1, 1])
    np.testing.assert_array_equal(obs[2], 0.0)
    for _ in range(9):
        _, rew, dones, infos = venv.step(np.zeros((6, 2), np.float32))
        assert dones[2] and rew[2] == 0.0 and infos[2]["inactive"] is True
        assert "episode" not in infos[2]
    with pytest.raises(ValueError, match="max_agents"):
        ParallelVecEnv([lambda: FakeParallel(3)], max_agents=2)


def test_seeding_reproducible_and_auto_reset_seeds_drawn():
    a, b = make(2), make(2)
    assert a.seed(10) == [10, 10, 10, 11, 11, 11]
    b.seed(10)
    oa, ob = a.reset(), b.reset()
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(oa[:, 3], [11, 11, 11, 12, 12, 12])
    for _ in range(6):
        a.step(np.zeros((6, 2), np.float32))
        b.step(np.zeros((6, 2), np.float32))
    sa = [e.reset_seeds for e in a.envs]
    assert sa == [e.reset_seeds for e in b.envs]
    assert sa[0][0] == 10 and isinstance(sa[0][1], int) and sa[0][1] != sa[1][1]
    c = make(1)
    c.reset()
    assert c.envs[0].reset_seeds == [None]  # unseeded: the env decides


def test_get_set_attr_env_method_env_is_wrapped():
    venv = make(2)
    venv.reset()
    assert venv.get_attr("limit") == [6] * 6
    venv.set_attr("limit", 3, indices=[4])
    assert venv.get_attr("limit") == [6, 6, 6, 3, 3, 3]
    assert (
        venv.env_method("observation_space", "a0", indices=[0, 5]) == [venv.observation_space] * 2
    )
    assert venv.env_is_wrapped(Monitor) == [False] * 6
    assert venv.get_attr("render_mode", indices=2) == [None]
    with pytest.raises(IndexError):
        venv.get_attr("limit", indices=[6])


def test_sb3_ppo_rollout_inactive_targets_zero_and_episode_starts_follow_dones():
    venv = make(2)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(32)
    buf = model.rollout_buffer
    assert buf.generator_ready  # SB3 flattened (n_steps, n_envs) -> (n_envs * n_steps)

    def unflat(x):
        if x.shape[0] == 16:  # not among the arrays SB3 flattens
            return x
        return x.reshape(6, 16, *x.shape[1:]).swapaxes(0, 1)

    obs, returns, starts = unflat(buf.observations), unflat(buf.returns), unflat(buf.episode_starts)
    returns, starts = returns.reshape(16, 6), starts.reshape(16, 6)
    assert obs.shape == (16, 6, 4)
    inactive = np.all(obs == 0.0, axis=-1)
    assert inactive.sum() > 10
    # the value target of every inactive sample is exactly zero, even at the rollout's end
    np.testing.assert_allclose(returns[inactive], 0.0, atol=1e-6)
    # a0 (row 0) lives 2 steps per 6-step copy episode: each real sample of it follows a start
    # or its first real step; the first real step of every copy episode is an episode start
    real0 = ~inactive[:, 0]
    first_real = real0 & np.concatenate([[True], ~real0[:-1]])
    assert starts[first_real, 0].all()
    # real returns of the always-alive agent a2 are positive (reward 3 per step)
    assert (returns[~inactive[:, 2], 2] > 0).all()
    assert len(model.ep_info_buffer) > 0
    assert all(set(e) == {"r", "l", "t"} for e in model.ep_info_buffer)
    assert {e["l"] for e in model.ep_info_buffer} <= {2, 4, 6}


def test_mismatched_spaces_rejected():
    class Odd(FakeParallel):
        def observation_space(self, agent):
            return spaces.Box(-1, 1, (5 if agent == "a1" else 4,), np.float32)

    with pytest.raises(ValueError, match="observation space"):
        ParallelVecEnv([lambda: Odd()])
