"""CI smoke: each trainer runs a few thousand steps through the CLI, saves, reloads, resumes,
completes one episode, and the reloaded policy acts exactly like the trained one."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from swarmzoo.baselines.learned import make_gmp_learned_controller, make_learned_reassign
from swarmzoo.baselines.learned_actor import TorchActor
from swarmzoo.training import cli
from swarmzoo.training.checkpoints import load_checkpoint
from swarmzoo.training.runs import HYPERPARAMS_PATH, load_hyperparams, train
from swarmzoo.training.team_episode import run_team_episode

SMALL = {
    "controller": {
        "n_envs": 1,
        "checkpoint_every": 512,
        "env": {"scenarios": ["find_target_9x10"], "n_agents": 2, "episode_steps": 120},
        "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 1},
        "bc": {
            "samples": 1500,
            "epochs": 2,
            "dagger": {"rounds": 1, "samples": 200, "epochs": 1, "mission_samples": 200},
        },
    },
    "reassign": {
        "n_envs": 1,
        "checkpoint_every": 256,
        "env": {"scenarios": ["find_target_9x10_random_target"]},
        "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
        "bc": {"samples": 100, "epochs": 2},
    },
}


@pytest.fixture(scope="module")
def small_yaml(tmp_path_factory):
    table = yaml.safe_load(HYPERPARAMS_PATH.read_text())
    for name, over in SMALL.items():
        table[name] = load_hyperparams(name, overrides=over)
    path = tmp_path_factory.mktemp("hp") / "hp.yaml"
    path.write_text(yaml.safe_dump(table))
    return path


def _episode(team, scenario: str, seed: int):
    """One whole episode of ``team``, each party on its own observation (as in evaluation)."""
    ep = run_team_episode(team, scenario, seed)
    return ep.metrics | {"steps": ep.steps, "max_steps": ep.run.brief.max_steps}, ep


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["controller", "reassign"])
def test_trainer_cli_save_reload_resume_episode(policy, small_yaml, tmp_path):
    out = tmp_path / f"{policy}.zip"
    rc = cli.main(
        [
            policy,
            "--timesteps",
            "1024" if policy == "controller" else "256",
            "--run-dir",
            str(tmp_path / "run"),
            "--seed",
            "1",
            "--out",
            str(out),
            "--hyperparams",
            str(small_yaml),
            "--no-progress",
        ]
    )
    assert rc == 0 and out.is_file()
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["command"].startswith(f"swarmzoo-train {policy} --timesteps")
    assert meta["seed"] == 1 and meta["wall_time_s"] > 0 and meta["total_timesteps"] >= 256
    run = tmp_path / "run"
    assert (run / "progress.csv").is_file() and any((run / "tb").iterdir())
    assert list((run / "checkpoints").glob("step_*.zip"))

    # reload: the SB3 model and the plain-torch actor act exactly like the trained model
    hp = load_hyperparams(policy, small_yaml)
    trainer = __import__(f"swarmzoo.training.{policy}_env", fromlist=["make_vec_env"])
    venv = trainer.make_vec_env(hp["env"], 1, 5)
    obs = venv.reset()
    model = load_checkpoint(
        run / "final.zip", hp["algo"], venv.observation_space, venv.action_space
    )
    saved = load_checkpoint(out, hp["algo"], venv.observation_space, venv.action_space)
    kind = "box" if policy == "controller" else "discrete"
    actor = TorchActor.load(
        out, venv.observation_space.shape[0], kind, 4 if kind == "box" else venv.action_space.n
    )
    batch = np.concatenate([obs, venv.observation_space.sample()[None]], axis=0)
    if policy == "reassign":
        masks = np.stack([venv.env_method("action_masks")[0]] * len(batch))
        a_model = model.predict(batch, deterministic=True, action_masks=masks)[0]
        a_saved = saved.predict(batch, deterministic=True, action_masks=masks)[0]
        np.testing.assert_array_equal(actor.act(batch, masks), a_model)
    else:
        a_model = model.predict(batch, deterministic=True)[0]
        a_saved = saved.predict(batch, deterministic=True)[0]
        np.testing.assert_allclose(actor.act(batch), a_model, atol=1e-6)
    np.testing.assert_array_equal(a_model, a_saved)
    venv.close()

    # resume continues the step count
    res = train(
        policy,
        timesteps=64,
        run_dir=tmp_path / "resumed",
        resume=out,
        hyperparams_path=small_yaml,
        progress=False,
        seed=1,
    )
    assert res.model.num_timesteps > meta["total_timesteps"]

    # one full episode with the freshly trained checkpoint as a baseline policy
    if policy == "controller":
        m, _ = _episode(make_gmp_learned_controller(checkpoint=out), "find_target_9x10", 3)
    else:
        m, ep = _episode(make_learned_reassign(checkpoint=out), "find_target_9x10", 3)
        assert ep.station.gmp.decisions >= 1
        assert m["target_found"]  # it hands out points until every one is done
    assert 1 <= m["steps"] <= m["max_steps"] and m["path_length_m"] > 1.0


def test_the_same_run_writes_the_same_file_and_reports_what_it_trained(
    small_yaml, tmp_path, capsys
):
    """Reproducible checkpoint bytes (no wall-clock metadata), the steps actually trained, and
    the warm start's size from the command line."""
    outs = []
    for k, bc in enumerate(["300", "300", "0"]):
        out = tmp_path / f"c{k}.zip"
        rc = cli.main(
            [
                "controller",
                "--timesteps",
                "300",
                "--run-dir",
                str(tmp_path / f"run{k}"),
                "--seed",
                "2",
                "--out",
                str(out),
                "--hyperparams",
                str(small_yaml),
                "--bc-samples",
                bc,
                "--no-progress",
            ]
        )
        assert rc == 0
        outs.append(out)
        printed = capsys.readouterr().out
        meta = json.loads(out.with_suffix(".json").read_text())
        # 300 requested, PPO trains whole rollouts: n_steps 256 x 2 rows = 512 per rollout.
        assert meta["timesteps"] == 300 and meta["trained_timesteps"] == 512
        assert "trained 512 steps" in printed and "requested 300" in printed
        bc_file = tmp_path / f"run{k}" / "bc.json"
        assert bc_file.is_file() == (bc != "0")
        if bc != "0":
            assert meta["hyperparams"]["bc"]["samples"] == 300
    assert outs[0].read_bytes() == outs[1].read_bytes()  # the same command, the same bytes
    assert outs[0].read_bytes() != outs[2].read_bytes()  # no warm start: other weights
    with pytest.raises(SystemExit):
        cli.main(["controller", "--bc-samples", "-1"])
