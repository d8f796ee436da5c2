"""swarmzoo-eval: name validation, summary, JSON consistent with the records; isolation, budgets,
secret seeds, faults and violations."""

import json
import math

import pytest
from swarmzoo.eval import cli
from swarmzoo.eval.metrics import EpisodeRecord
from swarmzoo.eval.party_process import DEFAULT_MEMORY_BYTES, DEFAULT_STEP_S
from swarmzoo.eval.secret_seeds import SecretSeeds

TINY = ["--scenario", "find_target_9x10", "--seeds", "1", "--max-steps", "20", "--workers", "1"]
TINY += ["--no-progress"]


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
        "isolation",
        "checkpoint",
        "aggregates",
        "records",
    }
    assert doc["isolation"] == "process"  # the default: each party in its own process
    assert doc["seeds"] == {"start": 5, "count": 2}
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
        (["--seed-base", "4"], "--seed-base needs --seed-salt too"),
        (["--seed-salt", "ab" * 16], "--seed-salt needs --seed-base too"),
        (["--seed-base", "4", "--seed-salt", "xyz"], "hex"),
        (["--isolation", "thread"], "invalid choice"),
        (["--step-budget", "0", "--json", "{tmp}/out/x.json"], "--step-budget must be > 0 s"),
        (["--memory-limit", "100", "--json", "{tmp}/out/x.json"], "--memory-limit must be >= 256"),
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


def test_help_documents_the_isolation_defaults():
    text = " ".join(cli.build_parser().format_help().split())
    assert (
        f"default {DEFAULT_STEP_S:g})" in text
        and f"default {DEFAULT_MEMORY_BYTES >> 20} MiB" in text
    )
    assert "--isolation {process,inline}" in text and "--seed-salt HEX" in text


def test_secret_seeds_and_inline_isolation(tmp_path, capsys):
    secret = SecretSeeds(base=21, salt="7e" * 16)
    out = tmp_path / "res.json"
    argv = ["--policy", "random", *TINY, "--json", str(out), "--isolation", "inline"]
    assert cli.main([*argv, "--seed-base", "21", "--seed-salt", secret.salt]) == 0
    assert "1 secret seeds of base 21" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["isolation"] == "inline"
    assert doc["seeds"] == {"count": 1, **secret.published()}
    assert [r["seed"] for r in doc["records"]] == secret.episode_seeds("find_target_9x10", 1)


def _faked(policy, seeds, fault="", violation=""):
    return [
        EpisodeRecord(
            policy=policy,
            scenario="find_target_9x10",
            seed=s,
            success=False,
            mission_time_s=math.nan,
            time_to_find_s=math.nan,
            coverage=0.1,
            path_length_m=1.0,
            collisions=0,
            plan_cpu_ms=1.0,
            steps=3,
            n_agents=2,
            fault=fault if i == 0 else "",
            violation=violation if i == 1 else "",
        )
        for i, s in enumerate(sorted(seeds))
    ]


def test_a_fault_is_printed_per_episode_and_a_violation_exits_3(monkeypatch, capsys):
    fault = "uav_0: sent an action that is not finite (NaN or inf)"
    monkeypatch.setattr(cli, "run_many", lambda p, sc, seeds, **kw: _faked(p, seeds, fault))
    argv = ["--policy", "random", *TINY[:2], "--seeds", "2", "--no-progress"]
    assert cli.main(argv) == 0
    assert f"fault, seed 0: {fault}" in capsys.readouterr().out
    why = "success at 1.00 s, below the episode's lower bound of 5.00 s"
    monkeypatch.setattr(cli, "run_many", lambda p, sc, seeds, **kw: _faked(p, seeds, "", why))
    assert cli.main(argv) == cli.EXIT_VIOLATION == 3
    captured = capsys.readouterr()
    assert f"violation, seed 1: {why}" in captured.out
    assert "violations on seeds 1" in captured.err


def test_the_oracle_runs_where_the_target_is_published(capsys):
    argv = ["--policy", "oracle_published_target", "--seeds", "1", "--no-progress"]
    assert cli.main([*argv, "--scenario", "find_target_9x10", "--workers", "1"]) == 0
    assert "(1/1)" in capsys.readouterr().out  # it succeeded
    with pytest.raises(SystemExit) as exc:
        cli.main([*argv, "--scenario", "find_target_20x20_random_target"])
    assert exc.value.code == 2 and "publishes no target" in capsys.readouterr().err
