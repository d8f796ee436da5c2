"""learned_reassign's scorer: zero weights are its teacher, the checkpoint is checked before
use, and the cross-entropy search is reproducible, ranks candidates on shared seeds and trains
through the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from swarmzoo.baselines.learned import REASSIGN_CHECKPOINT, make_learned_reassign
from swarmzoo.baselines.learned_reassign import (
    CANDIDATE,
    DECISION,
    N_CANDIDATES,
    make_chooser,
    reassign_team,
)
from swarmzoo.baselines.reassign_scorer import (
    FORMAT,
    SCORE_FEATURES,
    ScoredChooser,
    load_scorer,
    n_params,
    save_scorer,
    teacher_params,
)
from swarmzoo.training import cli
from swarmzoo.training.reassign_cem import episode_time, run_cem
from swarmzoo.training.runs import HYPERPARAMS_PATH, load_hyperparams, train
from swarmzoo.training.team_episode import run_team_episode

TINY = {
    "missions": {"find_target": "find_target_9x10_random_target"},
    "generations": 2,
    "population": 3,
    "elite": 1,
    "seeds": 2,
    "workers": 1,
}


def _fly(chooser, scenario: str, seed: int):
    inner = make_chooser(chooser)
    seen = []

    def spy(f, m):
        a = inner(f, m)
        seen.append(a)
        return a

    ep = run_team_episode(reassign_team("learned_reassign", chooser=spy), scenario, seed)
    return ep.metrics, seen


@pytest.mark.parametrize("scenario", ["explore_20x30_failure", "find_target_20x20_random_target"])
def test_zero_weights_are_the_teacher_decision_for_decision(scenario):
    a, da = _fly(ScoredChooser(), scenario, 11)
    b, db = _fly("teacher", scenario, 11)
    assert da == db and len(da) > 10
    assert a["success"] and a["time_s"] == b["time_s"] and a["path_length_m"] == b["path_length_m"]


def test_search_episodes_are_the_evaluation_runners_episodes():
    """The search flies each candidate as `swarmzoo.eval.runner` flies the team (same parties,
    seeds, channel): its mission time is the runner's record."""
    from swarmzoo.eval.runner import run_episode

    params = teacher_params("find_target")
    params[SCORE_FEATURES.index("distance")] = -2.0
    team = reassign_team("learned_reassign", chooser=ScoredChooser({"find_target": params}))
    rec = run_episode(
        "learned_reassign",
        "find_target_9x10_random_target",
        12,
        policy_factory=lambda name: team,
        compute_bound=False,
    )
    t = episode_time("find_target_9x10_random_target", "find_target", params.tolist(), 12, 999.0)
    assert rec.success and t == rec.mission_time_s


def test_weights_move_the_choice():
    # one decision vector, two candidates: the teacher's pick is the far one with more unseen
    f = np.zeros(DECISION.size, np.float32)
    c = DECISION.get(f, "candidates").reshape(N_CANDIDATES, CANDIDATE.size)
    for r, (dist, unseen) in enumerate([(0.05, 0.2), (0.3, 0.9)]):
        c[r, CANDIDATE.index("valid")] = 1.0
        c[r, CANDIDATE.index("distance")] = dist
        c[r, CANDIDATE.index("unseen")] = unseen
    mask = np.zeros(2 * N_CANDIDATES, bool)
    mask[[0, 1, N_CANDIDATES, N_CANDIDATES + 1]] = True
    assert ScoredChooser()(f, mask) == N_CANDIDATES + 1  # Find Target: flown through
    near = teacher_params("find_target")
    near[SCORE_FEATURES.index("distance")] = -20.0
    assert ScoredChooser({"find_target": near})(f, mask) == N_CANDIDATES
    f[DECISION.index("explore")] = 1.0  # Explore: 0.9 unseen > 0.85, so it is scanned
    assert ScoredChooser()(f, mask) == 1
    high = teacher_params("explore")
    high[-1] = 0.95
    assert ScoredChooser({"explore": high})(f, mask) == N_CANDIDATES + 1


def test_malformed_checkpoints_are_named_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        load_scorer(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_scorer(bad)
    bad.write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="expected format"):
        load_scorer(bad)
    good = {m: teacher_params(m) for m in ("explore", "find_target")}
    save_scorer(bad, good, {})
    doc = json.loads(bad.read_text())
    for broken, msg in [
        ({**doc, "features": ["distance"]}, "features"),
        ({**doc, "params": {**doc["params"], "explore": [0.0] * 3}}, "needs 9 finite"),
        ({**doc, "params": {**doc["params"], "find_target": [float("nan")] * 8}}, "finite"),
    ]:
        bad.write_text(json.dumps(broken))
        with pytest.raises(ValueError, match=msg):
            load_scorer(bad)
    bad.write_text(json.dumps(doc))
    assert load_scorer(bad).params["explore"].tolist() == teacher_params("explore").tolist()


def test_search_is_reproducible_ranks_on_shared_seeds_and_checks_its_settings():
    a, log_a = run_cem(3, **TINY)
    b, log_b = run_cem(3, **{**TINY, "workers": 2})
    assert a["find_target"].tolist() == b["find_target"].tolist()
    strip = [{k: v for k, v in e.items() if k != "wall_s"} for e in log_a]
    assert strip == [{k: v for k, v in e.items() if k != "wall_s"} for e in log_b]
    assert [e["generation"] for e in log_a] == [0, 1]
    # generation 0's first candidate is the teacher itself, on the same seeds as the yardstick
    assert log_a[0]["mean_candidate_time_s"] == log_a[0]["teacher_time_s"]
    assert a["explore"].tolist() == teacher_params("explore").tolist()  # not searched
    c, _ = run_cem(4, **TINY)
    assert c["find_target"].tolist() != a["find_target"].tolist()
    with pytest.raises(ValueError, match="missions"):
        run_cem(3, missions={"patrol": "explore_20x30"})
    with pytest.raises(ValueError, match="elite"):
        run_cem(3, **{**TINY, "elite": 5})


def test_cli_trains_a_checkpoint_that_flies_and_rejects_step_options(tmp_path, capsys):
    table = yaml.safe_load(HYPERPARAMS_PATH.read_text())
    table["reassign_cem"] = {"algo": "cem", "cem": TINY}
    hp = tmp_path / "hp.yaml"
    hp.write_text(yaml.safe_dump(table))
    outs = []
    out = tmp_path / "s0.json"
    for _ in range(2):  # the same command twice
        argv = ["reassign_cem", "--hyperparams", str(hp), "--run-dir", str(tmp_path / "r")]
        assert cli.main([*argv, "--seed", "3", "--out", str(out)]) == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]  # no wall-clock time in the checkpoint
    printed = capsys.readouterr().out
    assert "flew 16 episodes" in printed  # 2 generations x (3 candidates + teacher) x 2 seeds
    doc = json.loads(outs[0])
    assert doc["format"] == FORMAT and doc["command"].startswith("swarmzoo-train reassign_cem")
    ep = run_team_episode(
        make_learned_reassign(checkpoint=tmp_path / "s0.json"), "find_target_9x10", 3
    )
    assert ep.metrics["target_found"] and ep.station.gmp.decisions >= 1
    with pytest.raises(ValueError, match="--timesteps does not apply"):
        train("reassign_cem", timesteps=100, hyperparams_path=hp, run_dir=tmp_path / "x")
    with pytest.raises(SystemExit):
        cli.main(["reassign_cem", "--hyperparams", str(hp), "--resume", "x.zip"])
    assert "--resume does not apply" in capsys.readouterr().err
    with pytest.raises(ValueError, match="missing \\['cem'\\]"):
        bad = dict(table, reassign_cem={"algo": "cem"})
        hp.write_text(yaml.safe_dump(bad))
        load_hyperparams("reassign_cem", hp)


def test_shipped_scorer_is_learned_and_says_how():
    doc = json.loads(REASSIGN_CHECKPOINT.read_text())
    assert doc["command"].startswith("swarmzoo-train reassign_cem")
    ch = load_scorer(REASSIGN_CHECKPOINT)
    for m in ("explore", "find_target"):
        assert len(ch.params[m]) == n_params(m)
        assert ch.params[m].tolist() != teacher_params(m).tolist()  # the search moved it
    gens = doc["generations"]
    assert {e["mission"] for e in gens} == {"explore", "find_target"}
    assert all(np.isfinite(e["teacher_time_s"]) for e in gens)
