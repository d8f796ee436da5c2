"""SuperSuit + SB3: `death_padded` keeps the vector env's rows fixed through deaths and resets;
SB3 PPO trains on it through ``concat_vec_envs_v1``."""

from __future__ import annotations

import numpy as np
import pytest
import supersuit as ss
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.integrations.death_padding import death_padded

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


def test_padding_semantics_through_a_crash():
    env = death_padded(uav_swarm_v2.parallel_env("find_target_9x10", max_steps=400))
    obs, infos = env.reset(seed=3)
    assert env.agents == env.possible_agents and all(i["active"] == 1 for i in infos.values())
    go = np.array([1.0, 0.0, 1.0, 0.0], dtype=np.float32)  # climb, full speed east
    stay = np.zeros(4, dtype=np.float32)
    died_at, seen_padded, steps = None, False, 0
    while env.agents:
        # uav_0 flies into the wall; uav_1 stays landed (alive) until the step limit.
        obs, rew, term, trunc, infos = env.step({"uav_0": go, "uav_1": stay})
        steps += 1
        assert set(obs) == set(rew) == set(term) == set(trunc) == set(env.possible_agents)
        if died_at is None and infos["uav_0"].get("crashed"):
            died_at = steps
            assert rew["uav_0"] < -4.0 and not term["uav_0"] and env.agents
        elif died_at is not None and env.agents:
            seen_padded = True
            assert infos["uav_0"] == {"active": 0}
            assert rew["uav_0"] == 0.0 and not obs["uav_0"].any()
            assert not term["uav_0"] and not trunc["uav_0"]
    assert died_at is not None and seen_padded and steps == 400
    # The end is visible to every row: the dead drone terminated, the live one truncated.
    assert term["uav_0"] and not trunc["uav_0"] and trunc["uav_1"] and not term["uav_1"]
    assert infos["uav_1"]["episode_metrics"]["drones_crashed"] == 1
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"uav_0": go, "uav_1": stay})
    with pytest.raises(TypeError, match="ParallelEnv"):
        death_padded("find_target_9x10")


class Tally(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.crashes = self.padded = self.row_dones = 0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self.crashes += int(info.get("crashed", 0))
            self.padded += int(info.get("active", 1) == 0)
        self.row_dones += int(np.count_nonzero(self.locals["dones"]))
        return True


def test_sb3_ppo_trains_over_deaths_and_resets():
    env = death_padded(uav_swarm_v2.parallel_env("find_target_9x10", max_steps=200))
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = VecMonitor(ss.concat_vec_envs_v1(venv, 4, base_class="stable_baselines3"))
    assert venv.num_envs == 8  # 4 worlds x 2 drones, one row each
    venv.reset()
    # SuperSuit's SB3 wrapper has no seed(): pass no seed to PPO (seed worlds via reset).
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, device="cpu")
    tally = Tally()
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(4096, callback=tally)
    assert model.num_timesteps >= 4096
    assert tally.crashes > 0 and tally.padded > 0  # drones died and were padded
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 8 and tally.row_dones == len(episodes)
    lengths = {int(e["l"]) for e in episodes}
    assert 200 in lengths  # worlds that ran to the step limit
    assert all(np.isfinite(e["r"]) for e in episodes)
    changed = any(not np.allclose(a, b.detach()) for a, b in zip(before, model.policy.parameters()))
    assert changed
    venv.close()


def test_the_station_is_hidden_mute_or_talking():
    base = uav_swarm_v2.parallel_env("find_target_9x10", max_steps=5)
    assert base.possible_agents == ["uav_0", "uav_1", "gcs"]
    env = death_padded(base)
    assert env.possible_agents == ["uav_0", "uav_1"]
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(infos) == {"uav_0", "uav_1"} and env.agents == env.possible_agents
    stay = np.zeros(4, dtype=np.float32)
    for _ in range(5):
        obs, rew, term, trunc, infos = env.step({"uav_0": stay, "uav_1": stay})
        assert set(obs) == set(rew) == set(term) == set(trunc) == {"uav_0", "uav_1"}
    assert all(trunc.values()) and not env.agents
    assert infos["uav_0"]["episode_metrics"]["time_s"] == pytest.approx(0.5)
    # A talking station is hidden too: it sends the zero vector every step.
    env = death_padded(uav_swarm_v2.parallel_env("find_target_9x10", comm_dim=8))
    lay = env.unwrapped.obs_layout
    obs, _ = env.reset(seed=0)
    c = np.full(8, 0.5, dtype=np.float32)
    obs, *_ = env.step({"uav_0": np.r_[stay, c], "uav_1": np.zeros(12, np.float32)})
    slots = lay.comm_slots_of(obs["uav_1"])  # from uav_0, from gcs
    np.testing.assert_allclose(slots[0, :8], c)
    assert slots[1].tolist() == pytest.approx([0.0] * 8 + [2.0, 0.1, 1.0])


@pytest.mark.parametrize("station", ["party", "none"])
def test_sb3_ppo_trains_with_comm_vectors(station):
    par = uav_swarm_v2.parallel_env("find_target_9x10", max_steps=100, comm_dim=8, station=station)
    venv = ss.pettingzoo_env_to_vec_env_v1(death_padded(par))
    venv = VecMonitor(ss.concat_vec_envs_v1(venv, 2, base_class="stable_baselines3"))
    assert venv.num_envs == 4
    # Each row acts move (4) + comm (8) and sees one comm slot (8 + 3) per other party.
    slots = 2 if station == "party" else 1
    assert venv.action_space.shape == (12,)
    assert venv.observation_space.shape == (45 + slots * 11,)
    obs = venv.reset()
    assert obs.shape == (4, 45 + slots * 11)
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=128, n_epochs=1, device="cpu")
    model.learn(1024)
    assert model.num_timesteps >= 1024
    episodes = list(model.ep_info_buffer)
    assert episodes and all(np.isfinite(e["r"]) and e["l"] <= 100 for e in episodes)
    acts = model.predict(obs, deterministic=True)[0]
    assert acts.shape == (4, 12)
    venv.close()
