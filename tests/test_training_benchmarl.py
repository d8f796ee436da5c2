"""BenchMARL-trained end-to-end teams: MAPPO and IPPO train on a swarmzoo task, export actors
that plain torch runs with BenchMARL's own deterministic actions, and play through the
evaluation runner's isolated parties under the policy name ``benchmarl:<folder>``."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from swarmzoo.baselines.benchmarl_actor import (
    CARD,
    BenchmarlActor,
    benchmarl_policy_name,
    make_benchmarl_policy,
)
from swarmzoo.baselines.protocol import Team, action_dim, drone_action
from swarmzoo.baselines.registry import list_policies, make_team
from swarmzoo.eval.learning_curve import read_curve
from swarmzoo.eval.runner import run_episode
from swarmzoo.integrations.benchmarl_export import PROGRESS_COLUMNS, benchmarl_actions
from swarmzoo.integrations.benchmarl_train import main, train_benchmarl, train_experiment
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")

SCENARIO = "ladder_1_find_6x6"
FRAMES = 300
SMALL = {  # 2 iterations of 150 frames: 2 worlds x 75 steps, episodes of 50 steps end in each
    "on_policy_collected_frames_per_batch": 150,
    "on_policy_n_envs_per_worker": 2,
    "on_policy_n_minibatch_iters": 1,
    "on_policy_minibatch_size": 75,
}
_RUNS: dict = {}


def _trained(algorithm: str, tmp_path_factory):
    if algorithm not in _RUNS:
        out = tmp_path_factory.mktemp(algorithm)
        _RUNS[algorithm] = train_experiment(
            algorithm, SCENARIO, FRAMES, 8, out, seed=0, env_config={"max_steps": 50},
            experiment=SMALL,
        )  # fmt: skip
    return _RUNS[algorithm]


@pytest.fixture(scope="module", params=["mappo", "ippo"])
def trained(request, tmp_path_factory):
    return _trained(request.param, tmp_path_factory)


@pytest.fixture(scope="module")
def mappo(tmp_path_factory):
    return _trained("mappo", tmp_path_factory)


def test_export_card_and_learning_curve(trained):
    out, exp = trained.out, trained.experiment
    card = json.loads((out / CARD).read_text())
    assert card == trained.card
    assert card["algorithm"] == exp.algorithm_name and card["scenario"] == SCENARIO
    assert card["frames"] >= FRAMES and card["frames"] == exp.total_frames
    assert card["comm_dim"] == 8 and card["seed"] == 0 and card["wall_s"] > 0
    assert card["env_config"] == {"max_steps": 50}
    assert len(card["git_commit"]) == 40 or card["git_commit"] == "unknown"
    # The drone sees 45 onboard values and the station's comm slot (8 + 3); the station its clock
    # and the drone's slot; the drone acts 4 move + 8 comm floats, the station 8 comm floats.
    assert exp.group_map == {"uav": ["uav_0"], "gcs": ["gcs"]}
    sizes = {g: (v["obs_dim"], v["act_dim"]) for g, v in card["groups"].items()}
    assert sizes == {"uav": (56, 12), "gcs": (12, 8)}
    for g, (obs, act) in sizes.items():
        assert exp.observation_spec[g, "observation"].shape[-1] == obs
        assert exp.action_spec[g, "action"].shape[-1] == act
        assert (out / card["groups"][g]["file"]).is_file()
    assert all(e <= 1e-5 for e in card["export_max_abs_error"].values())
    assert (out / card["benchmarl_folder"]).is_dir()
    # The learning curve: one row per collected batch, in the columns read_curve reads.
    lines = (out / "progress.csv").read_text().splitlines()
    assert tuple(lines[0].split(",")) == PROGRESS_COLUMNS
    rows = read_curve(out / "progress.csv")
    assert len(rows) == len(lines) - 1 == card["iterations"] == 2
    assert [r["steps"] for r in rows] == [150.0, 300.0]
    assert all(r["episodes"] >= 2 for r in rows)  # both worlds end a 50-step episode per batch
    assert all(0 <= r["success"] <= 1 and 0 <= r["coverage"] <= 1 for r in rows)
    assert all(0 < r["time_s"] <= 50 * 0.1 + 1e-6 for r in rows)  # dt 0.1 s, 50 steps at most


def test_exported_actor_acts_as_benchmarl_deterministic_policy(trained):
    exp = trained.experiment
    actors = {g: BenchmarlActor(trained.out / f"actor_{g}.pt") for g in exp.group_map}
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        roll = exp.test_env.rollout(20, policy=exp.policy, break_when_any_done=False)
    gen = torch.Generator().manual_seed(1)
    rand = TensorDict(
        {
            g: TensorDict(
                {"observation": 2.0 * torch.randn(50, 1, actors[g].obs_dim, generator=gen)},
                batch_size=[50, 1],
            )
            for g in exp.group_map
        },
        batch_size=[50],
    )
    for td in (roll, benchmarl_actions(exp, rand)):
        for g, actor in actors.items():
            obs = td.get((g, "observation")).reshape(-1, actor.obs_dim).numpy()
            theirs = td.get((g, "action")).reshape(-1, actor.act_dim).numpy()
            ours = actor.act(obs)
            assert ours.shape == theirs.shape and ours.dtype == np.float32
            np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-5)
            assert np.ptp(theirs, axis=0).max() > 1e-3  # actions vary: not a vacuous match
            assert np.abs(ours).max() <= 1.0
    # BenchMARL's stochastic (training) actions are not the deterministic ones.
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        sampled = exp.policy(rand.clone()).get(("uav", "action")).reshape(-1, 12).numpy()
    assert (
        np.abs(sampled - actors["uav"].act(rand.get(("uav", "observation")).numpy())).max() > 1e-3
    )


def test_the_actor_file_needs_plain_torch_only(mappo, tmp_path):
    path = mappo.out / "actor_uav.pt"
    obs = np.random.default_rng(0).normal(size=(7, 56)).astype(np.float32)
    np.save(tmp_path / "obs.npy", obs)
    code = (
        "import sys, numpy as np\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('benchmarl', 'torchrl', 'tensordict', 'vmas'):\n"
        "            raise ImportError('blocked ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "from swarmzoo.baselines.benchmarl_actor import BenchmarlActor\n"
        "a = BenchmarlActor(sys.argv[1])\n"
        "np.save(sys.argv[3], a.act(np.load(sys.argv[2])))\n"
    )
    args = [sys.executable, "-c", code, str(path), str(tmp_path / "obs.npy"), str(tmp_path / "a")]
    r = subprocess.run(args, capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    td = TensorDict(
        {
            "uav": TensorDict({"observation": torch.from_numpy(obs)[:, None]}, batch_size=[7, 1]),
            "gcs": TensorDict({"observation": torch.zeros(7, 1, 12)}, batch_size=[7, 1]),
        },
        batch_size=[7],
    )
    theirs = benchmarl_actions(mappo.experiment, td).get(("uav", "action"))[:, 0].numpy()
    np.testing.assert_allclose(np.load(tmp_path / "a.npy"), theirs, rtol=0, atol=1e-5)


class _Still:
    """A drone that commands zero velocity (what 'the drones moved' is measured against)."""

    def reset(self, brief, observation, info):
        self.brief = brief

    def act(self, observation, info):
        return drone_action(self.brief, np.zeros(action_dim(self.brief), np.float32))


def still_team(name: str) -> Team:
    return Team(name, lambda agent, seed: _Still(), None, {"comm_dim": 8})


def test_the_runner_plays_the_export_with_isolated_parties(trained):
    name = benchmarl_policy_name(trained.out)
    assert name == "benchmarl:" + str(trained.out.resolve())
    assert not any(p.startswith("benchmarl") for p in list_policies())  # nothing registered
    team = make_team(name)
    assert team.env_options == {"comm_dim": 8} and team.make_station is not None
    rec = run_episode(name, SCENARIO, 3, max_steps=50, isolation="process")
    assert rec.fault == "" and rec.violation == "" and rec.policy == name
    assert rec.steps == 50 or rec.success or rec.drones_lost == 1
    still = run_episode("still", SCENARIO, 3, max_steps=50, policy_factory=still_team)
    assert still.path_length_m == 0.0 and rec.path_length_m > still.path_length_m
    # Deterministic actors on their own observations: inline plays the same episode.
    inline = run_episode(name, SCENARIO, 3, max_steps=50, isolation="inline")
    assert (inline.steps, inline.path_length_m, inline.coverage) == (
        rec.steps,
        rec.path_length_m,
        rec.coverage,
    )


def _copy(run, tmp_path: Path) -> Path:
    dst = tmp_path / "export"
    dst.mkdir()
    for f in ("card.json", "actor_uav.pt", "actor_gcs.pt"):
        shutil.copy(run.out / f, dst / f)
    return dst


def test_bad_exports_are_refused_naming_the_file(mappo, tmp_path):
    with pytest.raises(FileNotFoundError, match="export folder not found"):
        make_benchmarl_policy(path=tmp_path / "nowhere")
    with pytest.raises(ValueError, match="path"):
        make_benchmarl_policy()
    bad = _copy(mappo, tmp_path)
    (bad / "actor_gcs.pt").unlink()
    with pytest.raises(FileNotFoundError, match="actor_gcs.pt"):
        make_team(benchmarl_policy_name(bad))
    shutil.copy(mappo.out / "actor_gcs.pt", bad / "actor_gcs.pt")
    (bad / "actor_uav.pt").write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match=r"actor_uav\.pt: not a BenchMARL actor export"):
        make_team(benchmarl_policy_name(bad))
    payload = torch.load(mappo.out / "actor_uav.pt", weights_only=True)
    payload["layers"][0]["weight"] = payload["layers"][0]["weight"][:, :40]
    torch.save(payload, bad / "actor_uav.pt")
    with pytest.raises(ValueError, match=r"actor_uav\.pt: layer 0: expected float32 weight"):
        make_team(benchmarl_policy_name(bad))
    shutil.copy(mappo.out / "actor_uav.pt", bad / "actor_uav.pt")
    card = json.loads((bad / CARD).read_text())
    card["groups"]["uav"]["obs_dim"] = 60
    (bad / CARD).write_text(json.dumps(card))
    with pytest.raises(ValueError, match=r"actor_uav\.pt: obs_dim 56, but the card says 60"):
        make_team(benchmarl_policy_name(bad))
    (bad / CARD).unlink()
    with pytest.raises(FileNotFoundError, match="card.json"):
        make_team(benchmarl_policy_name(bad))


def test_an_env_of_other_sizes_is_refused_at_reset(mappo):
    name = benchmarl_policy_name(mappo.out)
    # find_target_9x10 has two drones: each sees one more comm slot (67 values, not 56).
    with pytest.raises(ValueError, match=r"actor_uav\.pt.*size 56.*gives the drone 67"):
        run_episode(name, "find_target_9x10", 0, max_steps=5)
    rec = run_episode(name, "find_target_9x10", 0, max_steps=5, isolation="process")
    assert rec.fault and "actor_uav.pt" in rec.fault and not rec.success


def test_bad_training_arguments_are_refused_before_training(tmp_path, capsys):
    out = tmp_path / "cli"
    with pytest.raises(ValueError, match="unknown algorithm 'qmix'"):
        train_benchmarl("qmix", SCENARIO, 100, 8, tmp_path)
    with pytest.raises(ValueError, match="unknown scenario 'ladder_1_find_6x7'.*did you mean"):
        train_benchmarl("mappo", "ladder_1_find_6x7", 100, 8, tmp_path)
    with pytest.raises(ValueError, match="no_such_field"):
        train_benchmarl("mappo", SCENARIO, 100, 8, tmp_path, env_config={"no_such_field": 1})
    with pytest.raises(ValueError, match="experiment: 'batch' is not an ExperimentConfig field"):
        train_benchmarl("mappo", SCENARIO, 100, 8, tmp_path, experiment={"batch": 1})
    with pytest.raises(ValueError, match="frames"):
        train_benchmarl("mappo", SCENARIO, 0, 8, tmp_path)
    with pytest.raises(SystemExit) as e:
        main(["--algorithm", "mappo", "--scenario", "nope", "--frames", "10", "--out", str(out)])
    assert e.value.code == 2 and "unknown scenario 'nope'" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing was written


def test_swarmzoo_eval_takes_an_export_by_its_folder(mappo, tmp_path, capsys):
    from swarmzoo.eval import cli

    out = tmp_path / "res.json"
    args = ["--scenario", SCENARIO, "--seeds", "2", "--max-steps", "30", "--workers", "1"]
    args += ["--no-progress", "--json", str(out)]
    assert cli.main(["--policy", benchmarl_policy_name(mappo.out), *args]) == 0
    doc = json.loads(out.read_text())
    assert doc["isolation"] == "process" and len(doc["records"]) == 2
    assert all(r["steps"] == 30 and not r["fault"] for r in doc["records"])
    with pytest.raises(SystemExit) as exc:
        cli.main(["--policy", f"benchmarl:{tmp_path / 'nowhere'}", *args])
    assert exc.value.code == 2
    assert "no BenchMARL export folder" in capsys.readouterr().err
