"""swarmzoo-eval: name validation, summary, JSON consistent with the records."""

import json
import math

import pytest
from swarmzoo.eval import cli
from swarmzoo.eval.metrics import EpisodeRecord


def test_unknown_policy_is_a_usage_error_listing_valid_names(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--policy", "no_such_policy", "--scenario", "find_target_9x10"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "unknown policy 'no_such_policy'" in err
    assert "gmp_paper" in err and "random" in err
    assert "Traceback" not in err


def test_unknown_scenario_is_a_usage_error_listing_valid_names(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--policy", "random", "--scenario", "moon_base"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'moon_base'" in err and "explore_20x30" in err


def test_a_misspelt_name_gets_the_name_meant(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--policy", "gmp_papr", "--scenario", "find_target_9x10"])
    assert "unknown policy 'gmp_papr' (did you mean 'gmp_paper'?)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["--policy", "random", "--scenario", "find_target_9x1"])
    assert "(did you mean 'find_target_9x10'?)" in capsys.readouterr().err


def test_json_records_and_aggregates(tmp_path, capsys):
    out = tmp_path / "res.json"
    rc = cli.main(
        [
            "--policy",
            "gmp_paper",
            "--scenario",
            "find_target_9x10",
            "--seeds",
            "2",
            "--seed-start",
            "5",
            "--json",
            str(out),
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "success" in text and "mission time IQM" in text and "gap to bound" in text
    doc = json.loads(out.read_text())
    assert set(doc) == {
        "policy",
        "scenario",
        "overrides",
        "seeds",
        "checkpoint",
        "aggregates",
        "records",
    }
    assert doc["checkpoint"] is None
    assert doc["policy"] == "gmp_paper" and doc["scenario"] == "find_target_9x10"
    recs = [EpisodeRecord.from_dict(r) for r in doc["records"]]
    assert [r.seed for r in recs] == [5, 6]
    keys = {
        "policy",
        "scenario",
        "seed",
        "success",
        "mission_time_s",
        "time_to_find_s",
        "coverage",
        "path_length_m",
        "collisions",
        "plan_cpu_ms",
    }
    assert keys <= set(doc["records"][0])
    agg = doc["aggregates"]
    assert agg["n_episodes"] == 2
    assert agg["success"]["estimate"] == pytest.approx(sum(r.success for r in recs) / 2)
    times = [r.mission_time_s for r in recs if r.success]
    if times:
        assert agg["mission_time_s"]["mean"]["estimate"] == pytest.approx(sum(times) / len(times))
    assert agg["coverage"]["estimate"] == pytest.approx(sum(r.coverage for r in recs) / 2)
    assert agg["plan_cpu_ms"] == pytest.approx(sum(r.plan_cpu_ms for r in recs) / 2)
    for r in recs:
        if r.success:
            assert r.mission_time_s >= r.lower_bound_s > 0
        else:
            assert math.isnan(r.mission_time_s)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--seeds", "0"], "--seeds must be >= 1, got 0"),
        (["--seed-start", "-1"], "--seed-start must be >= 0, got -1"),
        (["--workers", "0"], "--workers must be >= 1, got 0"),
        (["--json", "{tmp}"], "is a directory"),
        (["--json", "{tmp}/a_file/out.json"], "cannot create the folder"),
        (["--plot", "{tmp}/a_file/map.png"], "--plot"),
    ],
)
def test_bad_arguments_are_usage_errors_before_any_episode(tmp_path, capsys, extra, message):
    (tmp_path / "a_file").write_text("not a folder")
    argv = ["--policy", "random", "--scenario", "find_target_9x10"]
    argv += [x.replace("{tmp}", str(tmp_path)) for x in extra]
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]  # nothing written


@pytest.mark.parametrize(
    "item, message",
    [
        ("n_agents", "override 'n_agents': expected key=value with a field name as key"),
        ("zone=[1, 2", "override zone='[1, 2': not a YAML value"),
    ],
)
def test_a_malformed_override_is_a_usage_error(capsys, item, message):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--policy", "random", "--scenario", "find_target_9x10", item])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_writable_output_probe_leaves_no_file(tmp_path):
    parser = cli.build_parser()
    target = tmp_path / "sub" / "out.json"
    cli.validate_output(parser, "--json", target)
    assert target.parent.is_dir() and not target.exists()


@pytest.mark.parametrize(
    "policy, file",
    [
        ("gmp_learned_controller", "controller.zip"),
        ("learned_reassign", "reassign_scorer.json"),
        ("learned_reassign_ppo", "reassign.zip"),
        ("mappo_e2e", "mappo_find_target.zip"),
    ],
)
def test_checkpoint_option_evaluates_a_given_file(tmp_path, capsys, policy, file):
    import shutil

    from swarmzoo.baselines.learned import CHECKPOINT_DIR

    own = tmp_path / file  # "your own" checkpoint: a copy somewhere else
    shutil.copy(CHECKPOINT_DIR / file, own)
    out = tmp_path / "res.json"
    argv = ["--policy", policy, "--scenario", "find_target_9x10", "--seeds", "1"]
    argv += ["--max-steps", "30", "--workers", "1", "--no-progress", "--json", str(out)]
    assert cli.main([*argv, "--checkpoint", str(own)]) == 0
    doc = json.loads(out.read_text())
    assert doc["checkpoint"] == str(own) and doc["records"][0]["steps"] == 30
    bad = tmp_path / ("bad" + own.suffix)
    bad.write_text("not a checkpoint")
    with pytest.raises(SystemExit) as exc:
        cli.main([*argv, "--checkpoint", str(bad)])
    assert exc.value.code == 2 and "--checkpoint" in capsys.readouterr().err
