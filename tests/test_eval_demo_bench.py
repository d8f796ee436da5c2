"""Smoke tests of ``make demo`` (`swarmzoo.eval.demo`) and ``swarmzoo-bench``
(`swarmzoo.eval.bench`), on their smallest settings: the files, tables and JSON they write."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest
from swarmzoo.eval import bench, bench_env, bench_vector, demo

PNG = b"\x89PNG\r\n\x1a\n"
SMALL = "find_target_9x10"  # the smallest Table I scenario: 2 drones, ~20 s missions


def _small_demo(out, seeds=1):
    return demo.run_demo(out, seeds, scenarios=(SMALL,), record=SMALL)


@pytest.mark.slow
def test_demo_writes_its_figures_recording_and_json(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    pytest.importorskip("rerun")
    out = tmp_path / "demo_out"
    doc = _small_demo(out)
    assert sorted(f.name for f in out.iterdir()) == [
        "coverage.png",
        "demo.json",
        f"{SMALL}.png",
        f"{SMALL}.rrd",
    ]
    for name in ("coverage.png", f"{SMALL}.png"):
        assert (out / name).read_bytes()[:8] == PNG
    assert (out / f"{SMALL}.rrd").stat().st_size > 1000
    saved = json.loads((out / "demo.json").read_text())
    assert saved["policy"] == demo.DEMO_POLICY == doc["policy"] and saved["seeds"] == [0]
    assert list(saved["scenarios"]) == [SMALL]
    sc = saved["scenarios"][SMALL]
    assert sc["aggregates"]["n_episodes"] == 1 and len(sc["records"]) == 1
    assert sc["aggregates"]["success"]["estimate"] == 1.0  # gmp_paper solves seed 0
    text = capsys.readouterr().out
    assert f"{demo.DEMO_POLICY} on {SMALL}, seeds 0..0" in text
    assert "success" in text and "mission time IQM (s)" in text


@pytest.mark.slow
def test_demo_cli_reports_the_files_it_wrote(tmp_path, capsys, monkeypatch):
    pytest.importorskip("matplotlib")
    pytest.importorskip("rerun")
    # The CLI on the full Table I takes minutes; the same CLI over one scenario does not.
    monkeypatch.setattr(
        demo, "run_demo", functools.partial(demo.run_demo, scenarios=(SMALL,), record=None)
    )
    out = tmp_path / "cli_out"
    assert demo.main(["--out", str(out), "--seeds", "1"]) == 0
    assert sorted(f.name for f in out.iterdir()) == ["coverage.png", "demo.json", f"{SMALL}.png"]
    assert f"wrote coverage.png, demo.json, {SMALL}.png to {out}/" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        demo.main(["--out", str(out), "--seeds", "0"])


def _rates_positive(case: dict) -> None:
    assert case["env_steps_per_s"] > 0 and case["agent_steps_per_s"] > 0, case


@pytest.mark.slow
def test_bench_quick_writes_env_rates(tmp_path, capsys):
    path = tmp_path / "out" / "bench.json"
    assert bench.main(["--quick", "--json", str(path)]) == 0
    res = json.loads(path.read_text())
    assert list(res) == ["env"]
    env = res["env"]
    assert {"machine", "cases", "scaling", "targets"} <= set(env)
    assert {"find_target_9x10", "find_target_20x20", "explore_20x30"} <= set(env["cases"])
    for case in env["cases"].values():
        _rates_positive(case)
        assert case["n_agents"] >= 2 and case["steps"] > 0
    assert env["scaling"]["ratio_largest_vs_6"] > 0
    assert f"wrote {path}" in capsys.readouterr().out


@pytest.mark.slow
def test_bench_vector_quick_writes_batched_rates(tmp_path):
    path = tmp_path / "vector.json"
    assert bench.main(["--vector", "--quick", "--json", str(path)]) == 0
    res = json.loads(path.read_text())
    assert list(res) == ["vector"]
    cases = res["vector"]["cases"]
    assert {"swarmzoo vector B=1", "swarmzoo vector B=16"} <= set(cases)
    for case in cases.values():
        _rates_positive(case)
    assert cases["swarmzoo vector B=16"]["num_envs"] == 16
    # The channel on (comm_dim=8, the station acting every step), in the same run.
    comm = cases["swarmzoo vector B=16 comm_dim=8"]
    assert comm["num_envs"] == 16 and comm["agent_steps_per_s"] == pytest.approx(
        6 * comm["env_steps_per_s"]
    )
    assert {
        "swarmzoo parallel_env (PettingZoo)",
        "swarmzoo parallel_env comm_dim=8 (PettingZoo)",
    } <= set(cases)
    # agent-steps count the 6 drones, not the station
    pz = cases["swarmzoo parallel_env (PettingZoo)"]
    assert pz["agent_steps_per_s"] == pytest.approx(6 * pz["env_steps_per_s"])
    # RSS growth: 0 when earlier tests already grew the heap the worlds reuse
    assert res["vector"]["memory_bytes_per_world"] >= 0 and res["vector"]["memory_worlds"] == 16
    assert res["vector"]["targets"]["vector_comm_vs_vmas_ok"] is None  # no peers measured


def test_bench_case_drives_every_party_with_its_own_action_size():
    from swarmzoo.envs import uav_swarm_v2

    for kw, sizes in (({}, (4, 0)), ({"comm_dim": 2}, (6, 2))):
        env = uav_swarm_v2.parallel_env("find_target_9x10", **kw)
        pool = bench_env.action_pool(env, 2, np.random.default_rng(0))
        assert {a: v.shape for a, v in pool[1].items()} == {
            "uav_0": (sizes[0],),
            "uav_1": (sizes[0],),
            "gcs": (sizes[1],),
        }
    # comm_dim=2: drones act with 6 values, the station with 2; packets: larger outboxes.
    for kw in ({"comm_dim": 2}, {"comm_dim": 2, "packets": True, "comms_slots": 1}):
        c = bench_env.bench_case("find_target_9x10", kw, seconds=0.05)
        assert c["n_agents"] == 2 and c["steps"] > 0
        assert c["agent_steps_per_s"] == pytest.approx(2 * c["env_steps_per_s"])
    step, B = bench_vector._vector_case("find_target_9x10", 2, comm_dim=3)
    assert B == 2 and step() == 4


def test_format_vector_bench_reports_the_channel_side_by_side_with_vmas():
    def case(env_sps, B=1024, per=6):
        return {"num_envs": B, "env_steps_per_s": env_sps, "agent_steps_per_s": per * env_sps}

    names = ["swarmzoo vector B=1024", "swarmzoo vector B=1024 comm_dim=8"]
    vmas = "VMAS navigation N=6 envs=1024"
    r = {
        "cpu": "test cpu",
        "rounds": 1,
        "seconds_per_round": 0.1,
        "cases": {names[0]: case(20000.0), names[1]: case(15000.0), vmas: case(10000.0)},
        "memory_bytes_per_world": 1024.0,
        "memory_worlds": 1024,
        "missing_peers": [],
        "ratios": {"vector B=1024 comm_dim=8 / VMAS (agent-steps)": 1.5},
        "side_by_side": {"num_envs": 1024, "cases": [*names, vmas], "vs": vmas},
        "targets": {
            "parallel_env_vs_mpe2": 4.0,
            "parallel_env_vs_mpe2_ok": None,
            "vector_comm_vs_vmas": 1.2,
            "vector_comm_vs_vmas_ok": True,
        },
    }
    text = bench_vector.format_vector_bench(r)
    assert "Side by side at 1,024 envs" in text
    assert "| swarmzoo vector B=1024 comm_dim=8 | 15,000 | 90,000 | 1.50x |" in text
    assert f"| {vmas} | 10,000 | 60,000 | 1.00x |" in text
    assert "Target vector comm_dim=8 / VMAS agent-steps/s >= 1.2x: ok" in text
    assert "MPE2 env-steps/s" not in text  # not measured: no verdict


def test_bench_isolation_quick_times_both_ways_on_identical_records(tmp_path, capsys):
    out = tmp_path / "iso.json"
    assert bench.main(["--isolation", "--quick", "--json", str(out)]) == 0
    r = json.loads(out.read_text())["isolation"]
    (row,) = r["rows"]
    assert r["scenario"] == "find_target_9x10" and row["steps"] > 50
    assert row["inline_s"] > 0 and row["process_s"] > 0
    assert row["ratio"] == pytest.approx(row["process_s"] / row["inline_s"])
    assert "Median ratio" in capsys.readouterr().out


def test_bench_rejects_peers_without_vector(capsys):
    with pytest.raises(SystemExit):
        bench.main(["--peers"])
    assert "--peers needs --vector" in capsys.readouterr().err


def test_bench_train_points_at_the_training_bench(capsys):
    for argv in (["--train"], ["--vector", "--train"]):
        with pytest.raises(SystemExit) as exc:
            bench.main(argv)
        assert exc.value.code == 2
        assert "swarmzoo-train-bench" in capsys.readouterr().err
    assert not hasattr(bench_vector, "run_train_bench")  # eval does not import training
