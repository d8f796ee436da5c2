"""RLlib: multi-agent PPO (new API stack, one shared policy) on a local Ray; the export is a
registry policy that eval's runner plays."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from swarmzoo.baselines.exported_actor import MlpActor, register_rllib_policy
from swarmzoo.baselines.registry import POLICIES, list_policies
from swarmzoo.eval.runner import run_episode
from swarmzoo.integrations.rllib_cli import main as rllib_main
from swarmzoo.integrations.rllib_env import make_env
from swarmzoo.integrations.rllib_train import RllibRun, train

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def ray_local():
    import ray

    yield
    ray.shutdown()


def test_train_export_register_and_evaluate(ray_local, tmp_path):
    run = RllibRun(
        scenario="find_target_9x10",
        overrides={"max_steps": 100},
        iterations=2,
        env_runners=1,
        train_batch_size=300,
        minibatch_size=150,
        num_epochs=1,
    )
    res = train(run, ray="local", num_cpus=2)
    try:
        assert [h["iteration"] for h in res.history] == [1, 2]
        assert all(h["env_steps"] >= 300 for h in res.history)
        assert all(h["agent_steps"] > h["env_steps"] for h in res.history)  # 2 drones per step
        assert res.history[-1]["episodes"] >= 3  # 100-step episodes ended and reset
        assert res.env_steps_per_s > 0
        path = res.export(tmp_path / "ppo.npz")
        module = res.module()
        obs = np.random.default_rng(0).uniform(-1, 1, (6, 45)).astype(np.float32)
        with torch.no_grad():
            mean = module.forward_inference({"obs": torch.from_numpy(obs)})["action_dist_inputs"][
                :, :4
            ].numpy()
    finally:
        res.stop()
    actor = MlpActor(path)
    assert actor.obs_dim == 45 and actor.act_dim == 4
    np.testing.assert_allclose(actor(obs), np.clip(mean, -1, 1), atol=1e-5)
    name = register_rllib_policy("rllib_ppo_test", path)
    try:
        assert name in list_policies()
        rec = run_episode(name, "find_target_9x10", seed=0, overrides={"max_steps": 60})
        assert rec.policy == name and rec.steps >= 1 and rec.n_agents == 2
        assert rec.steps == 60 or rec.drones_lost == 2
        assert np.isfinite(rec.path_length_m) and 0 <= rec.path_length_m < 60 * 0.1 * 2 * 1.5
        # The registry's team flies each drone with the exported actor on its own observation;
        # its station is silent (the mute station of the default scenario).
        from swarmzoo.baselines.registry import make_team
        from swarmzoo.envs import uav_swarm_v2

        env = uav_swarm_v2.parallel_env("find_target_9x10")
        o, i = env.reset(seed=0)
        team = make_team(name)
        assert team.make_station is None and dict(team.env_options) == {}
        drone = team.party("uav_1", 0)
        drone.reset(env.brief, o["uav_1"], i["uav_1"])
        np.testing.assert_allclose(drone.act(o["uav_1"], i["uav_1"]), actor(o["uav_1"]), atol=1e-6)
    finally:
        POLICIES.pop(name, None)


def test_cli_trains_and_exports(ray_local, tmp_path, capsys, monkeypatch):
    out, hist = tmp_path / "cli.npz", tmp_path / "cli.json"
    rc = rllib_main(
        [
            "--iterations",
            "1",
            "--env-runners",
            "0",
            "--batch",
            "200",
            "--minibatch",
            "100",
            "--epochs",
            "1",
            "--out",
            str(out),
            "--json",
            str(hist),
            "max_steps=50",
        ]
    )
    assert rc == 0 and "exported" in capsys.readouterr().out
    summary = json.loads(hist.read_text())
    assert [h["iteration"] for h in summary["history"]] == [1]
    assert summary["history"][0]["env_steps"] >= 200 and summary["env_steps_per_s"] > 0
    assert MlpActor(out).header["overrides"] == {"max_steps": 50}
    # The export is a registry policy for the evaluation CLIs: swarmzoo-eval runs it by name.
    from swarmzoo.baselines.registry import EXPORTS_ENV, POLICIES
    from swarmzoo.eval.cli import main as eval_main

    monkeypatch.setenv(EXPORTS_ENV, "")  # restored after the test
    monkeypatch.setitem(POLICIES, "rllib_cli", None)  # the registration is undone too
    doc = tmp_path / "eval.json"
    rc = eval_main(
        [
            "--rllib-policy",
            f"rllib_cli={out}",
            "--policy",
            "rllib_cli",
            "--scenario",
            "find_target_9x10",
            "--seeds",
            "2",
            "--max-steps",
            "40",
            "--json",
            str(doc),
            "--no-progress",
        ]
    )
    assert rc == 0 and "rllib_cli" in POLICIES and f"rllib_cli={out}" in os.environ[EXPORTS_ENV]
    records = json.loads(doc.read_text())["records"]
    assert [r["policy"] for r in records] == ["rllib_cli"] * 2
    assert all(r["steps"] == 40 or r["success"] for r in records)
    with pytest.raises(SystemExit):
        eval_main(["--rllib-policy", "no-equals-sign", "--policy", "x", "--scenario", "y"])


def test_env_ends_when_the_swarm_is_done_even_if_mixed():
    env = make_env({"scenario": "find_target_9x10", "max_steps": 30})
    env.reset(seed=3)
    go, stay = np.array([1.0, 0, 1.0, 0], np.float32), np.zeros(4, np.float32)
    steps, term, trunc = 0, {}, {}
    while True:
        acts = {a: (go if a == "uav_0" else stay) for a in env.par_env.agents}
        _obs, _rew, term, trunc, _infos = env.step(acts)
        steps += 1
        if term["__all__"] or trunc["__all__"]:
            break
        assert steps < 31
    assert steps == 30 and trunc["__all__"] and not term["__all__"]


def test_bad_runs_and_files_are_refused(tmp_path):
    with pytest.raises(ValueError, match="minibatch_size"):
        RllibRun(train_batch_size=100, minibatch_size=200)
    with pytest.raises(ValueError, match="env_runners"):
        RllibRun(env_runners=-1)
    with pytest.raises(ValueError, match="no_such_field"):
        RllibRun(overrides={"no_such_field": 1})
    bad = tmp_path / "bad.npz"
    np.savez(bad, header=np.array(json.dumps({"format": "other"})))
    with pytest.raises(ValueError, match="format"):
        MlpActor(bad)
    with pytest.raises(FileNotFoundError):
        MlpActor(tmp_path / "missing.npz")
    with pytest.raises(SystemExit):
        rllib_main(["--out", str(tmp_path / "x.zip")])


def test_the_agents_are_the_drones_and_a_talking_station_sends_zeros():
    env = make_env({"scenario": "find_target_9x10"})
    assert env.par_env.unwrapped.possible_agents == ["uav_0", "uav_1", "gcs"]
    assert sorted(env.possible_agents) == ["uav_0", "uav_1"]  # the mute station is hidden
    obs, _ = env.reset(seed=0)
    assert sorted(obs) == ["uav_0", "uav_1"] and set(env.observation_space) == set(obs)
    env = make_env({"scenario": "find_target_9x10", "comm_dim": 8, "max_steps": 5})
    assert sorted(env.possible_agents) == ["uav_0", "uav_1"]
    assert env.action_space["uav_0"].shape == (12,)
    assert env.observation_space["uav_1"].shape == (45 + 2 * 11,)  # slots: uav_0, gcs
    env.reset(seed=0)
    c = np.linspace(-1, 1, 8, dtype=np.float32)
    obs, rew, term, trunc, _ = env.step(
        {"uav_0": np.r_[np.zeros(4, np.float32), c], "uav_1": np.zeros(12, np.float32)}
    )
    assert sorted(obs) == sorted(rew) == ["uav_0", "uav_1"]
    slots = env.par_env.unwrapped.obs_layout.comm_slots_of(obs["uav_1"])
    np.testing.assert_allclose(slots[0, :8], c, atol=1e-6)
    # The hidden station sent the zero vector: a valid slot from party 2 holding zeros.
    assert slots[1].tolist() == pytest.approx([0.0] * 8 + [2.0, 0.1, 1.0])
    for _ in range(4):
        _, _, term, trunc, _ = env.step({a: np.zeros(12, np.float32) for a in obs})
    assert trunc["__all__"] and not term["__all__"]


def test_train_and_evaluate_with_comm_vectors(ray_local, tmp_path):
    overrides = {"max_steps": 50, "comm_dim": 8}
    run = RllibRun(
        overrides=overrides,
        iterations=1,
        env_runners=0,
        train_batch_size=200,
        minibatch_size=100,
        num_epochs=1,
    )
    res = train(run, ray="local", num_cpus=2)
    try:
        assert res.history[0]["env_steps"] >= 200
        path = res.export(tmp_path / "comm.npz")
    finally:
        res.stop()
    actor = MlpActor(path)
    assert actor.obs_dim == 45 + 2 * 11 and actor.act_dim == 4 + 8
    assert actor.header["overrides"] == overrides
    name = register_rllib_policy("rllib_comm_test", path)
    try:
        from swarmzoo.baselines.registry import make_team
        from swarmzoo.envs import uav_swarm_v2

        team = make_team(name)
        assert dict(team.env_options) == {"comm_dim": 8} and team.make_station is None
        # The runner builds the env with the team's comm_dim: the actor's observations.
        rec = run_episode(name, "find_target_9x10", seed=1, overrides={"max_steps": 50})
        assert rec.steps == 50 or rec.drones_lost == 2
        env = uav_swarm_v2.parallel_env("find_target_9x10", **overrides)
        o, i = env.reset(seed=0)
        drones = {a: team.party(a, 0) for a in env.drones}
        for a, d in drones.items():
            d.reset(env.brief, o[a], i[a])
        acts = {a: d.act(o[a], i[a]) for a, d in drones.items()}
        assert acts["uav_0"].shape == (12,) and (np.abs(acts["uav_0"]) <= 1).all()
        acts["gcs"] = np.zeros(8, np.float32)
        # The actor's comm floats reach the teammate's observation at the next step.
        o2, *_ = env.step(acts)
        np.testing.assert_allclose(
            env.obs_layout.comm_slots_of(o2["uav_1"])[0, :8], acts["uav_0"][4:], atol=1e-6
        )
        # An env the actor was not trained on is refused at reset, naming the overrides.
        env = uav_swarm_v2.parallel_env("find_target_9x10", comm_dim=8, station="none")
        o, i = env.reset(seed=0)
        with pytest.raises(ValueError, match="same overrides"):
            team.party("uav_0", 0).reset(env.brief, o["uav_0"], i["uav_0"])
    finally:
        POLICIES.pop(name, None)
