"""BenchMARL: a tiny MAPPO experiment on a swarmzoo task, with BenchMARL's own runner."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
from benchmarl.algorithms import IppoConfig, MappoConfig, MasacConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig
from swarmzoo.integrations.benchmarl_task import SwarmzooTask

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


def tiny_config(folder: Path) -> ExperimentConfig:
    cfg = ExperimentConfig.get_from_yaml()
    cfg.save_folder = str(folder)
    cfg.loggers = ["csv"]
    cfg.render = False
    cfg.sampling_device = cfg.train_device = cfg.buffer_device = "cpu"
    cfg.max_n_iters, cfg.max_n_frames = 2, None
    cfg.on_policy_collected_frames_per_batch = 200
    cfg.on_policy_n_envs_per_worker = 2
    cfg.on_policy_n_minibatch_iters = 1
    cfg.on_policy_minibatch_size = 100
    cfg.off_policy_collected_frames_per_batch = 100
    cfg.off_policy_n_envs_per_worker = 1
    cfg.off_policy_n_optimizer_steps = 2
    cfg.off_policy_train_batch_size = 50
    cfg.off_policy_init_random_frames = 0
    cfg.off_policy_memory_size = 1000
    cfg.evaluation, cfg.evaluation_interval, cfg.evaluation_episodes = True, 200, 1
    cfg.checkpoint_interval, cfg.checkpoint_at_end = 0, False
    return cfg


def scalars(folder: Path, name: str) -> list[float]:
    (path,) = folder.rglob(f"scalars/{name}.csv")
    with path.open() as f:
        return [float(row[1]) for row in csv.reader(f)]


def experiment(algorithm, folder: Path, batched: bool = True, **config) -> Experiment:
    config = {"max_steps": 100, "batched": batched, **config}
    task = SwarmzooTask.FIND_TARGET_9X10.get_task(config=config)
    return Experiment(
        task=task,
        algorithm_config=algorithm.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=tiny_config(folder),
    )


@pytest.mark.parametrize("batched", [True, False], ids=["native", "pettingzoo_wrapper"])
def test_mappo_runs_end_to_end_with_the_global_state(tmp_path, batched):
    exp = experiment(MappoConfig, tmp_path, batched)
    assert exp.test_env.batch_size == ((1,) if batched else ())
    # MAPPO's centralised critic reads the env's global state().
    assert exp.state_spec is not None and exp.state_spec["state"].shape[-1] == 29
    assert exp.group_map == {"uav": ["uav_0", "uav_1"]}
    exp.run()
    assert exp.n_iters_performed == 2 and exp.total_frames == 400
    assert scalars(tmp_path, "counters_total_frames")[-1] == 400
    returns = scalars(tmp_path, "collection_reward_episode_reward_mean")
    assert returns and all(math.isfinite(r) for r in returns)
    evals = scalars(tmp_path, "eval_reward_episode_len_mean")
    # BenchMARL evaluates at the first and the last iteration: one episode each, <= the limit.
    assert len(evals) == 2 and all(0 < x <= 100 for x in evals)
    assert all(math.isfinite(x) for x in scalars(tmp_path, "train_uav_loss_critic"))
    assert scalars(tmp_path, "collection_info_success_rate")  # swarmzoo's own log_info


@pytest.mark.parametrize("batched", [True, False], ids=["native", "pettingzoo_wrapper"])
def test_mappo_trains_the_talking_station_as_its_own_group(tmp_path, batched):
    exp = experiment(MappoConfig, tmp_path, batched, comm_dim=8)
    assert exp.group_map == {"uav": ["uav_0", "uav_1"], "gcs": ["gcs"]}
    # A drone sees 45 onboard values plus one comm slot (8 + sender, age, valid) per other
    # party (uav_1 or uav_0, and gcs); the station its clock plus a slot per drone.
    obs, act = exp.observation_spec, exp.action_spec
    assert obs["uav", "observation"].shape == (2, 45 + 2 * 11)
    assert obs["gcs", "observation"].shape == (1, 1 + 2 * 11)
    assert act["uav", "action"].shape == (2, 4 + 8) and act["gcs", "action"].shape == (1, 8)
    assert exp.state_spec["state"].shape[-1] == 29
    exp.run()
    assert exp.n_iters_performed == 2 and exp.total_frames == 400
    for group in ("uav", "gcs"):
        losses = scalars(tmp_path, f"train_{group}_loss_objective")
        assert len(losses) == 2 and all(math.isfinite(x) for x in losses)
        returns = scalars(tmp_path, f"collection_{group}_reward_episode_reward_mean")
        assert returns and all(math.isfinite(r) for r in returns)
    # The station ends its episodes with the drones (100-step limit: 4 ends in 400 frames).
    assert scalars(tmp_path, "collection_gcs_info_episode_end")


def test_station_none_hides_the_station_and_mute_stations_are_left_out(tmp_path):
    exp = experiment(IppoConfig, tmp_path, comm_dim=8, station="none")
    assert exp.group_map == {"uav": ["uav_0", "uav_1"]}
    assert exp.observation_spec["uav", "observation"].shape == (2, 45 + 11)  # only the mate
    assert exp.action_spec["uav", "action"].shape == (2, 12)
    exp.config.max_n_iters, exp.config.evaluation = 1, False
    exp.run()
    assert exp.total_frames == 200
    # The default scenario's station is mute (comm_dim=0): no gcs group.
    for batched in (True, False):
        env = SwarmzooTask.FIND_TARGET_9X10.get_task(config={"batched": batched}).get_env_fun(
            1, True, 0, "cpu"
        )()
        assert env.group_map == {"uav": ["uav_0", "uav_1"]}
        assert "gcs" not in env.full_action_spec


@pytest.mark.parametrize("algorithm", [IppoConfig, MasacConfig])
def test_ippo_and_masac_build_and_train_one_iteration(tmp_path, algorithm):
    exp = experiment(algorithm, tmp_path)
    exp.config.max_n_iters = 1
    exp.config.evaluation = False
    exp.run()
    assert exp.n_iters_performed == 1 and exp.total_frames > 0


def test_bad_config_and_discrete_algorithms_are_refused():
    task = SwarmzooTask.FIND_TARGET_9X10.get_task(config={"no_such_field": 1})
    with pytest.raises(ValueError, match="no_such_field"):
        task.get_env_fun(1, True, 0, "cpu")
    task = SwarmzooTask.FIND_TARGET_9X10.get_task(config={})
    with pytest.raises(ValueError, match="continuous actions only"):
        task.get_env_fun(1, False, 0, "cpu")
    with pytest.raises(ValueError, match="batched"):
        SwarmzooTask.FIND_TARGET_9X10.get_task(config={"batched": "yes"}).get_env_fun(
            1, True, 0, "cpu"
        )
    assert SwarmzooTask.EXPLORE_20X30.get_task().config == {}
