"""RLlib: multi-agent PPO (new API stack, one shared policy) on a local Ray; the export is a
registry policy that eval's runner plays."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from swarmzoo.baselines.registry import POLICIES, list_policies
from swarmzoo.eval.runner import run_episode
from swarmzoo.integrations.rllib_cli import main as rllib_main
from swarmzoo.integrations.rllib_env import make_env
from swarmzoo.integrations.rllib_policy import MlpActor, register_rllib_policy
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
        # The registry's policy acts with the exported actor on each drone's own observation.
        from swarmzoo.baselines.registry import make_policy
        from swarmzoo.envs import uav_swarm_v1

        env = uav_swarm_v1.parallel_env("find_target_9x10")
        o, i = env.reset(seed=0)
        pol = make_policy(name, seed=0)
        pol.reset(env.brief, o, i)
        acts = pol.act(o, i)
        assert set(acts) == set(o)
        np.testing.assert_allclose(acts["uav_1"], actor(o["uav_1"]), atol=1e-6)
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
