"""Smoke tests of ``make demo`` (`swarmzoo.eval.demo`) and ``swarmzoo-bench``
(`swarmzoo.eval.bench`), on their smallest settings: the files, tables and JSON they write."""

from __future__ import annotations

import functools
import json

import pytest
from swarmzoo.eval import bench, demo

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
    # RSS growth: 0 when earlier tests already grew the heap the worlds reuse
    assert res["vector"]["memory_bytes_per_world"] >= 0 and res["vector"]["memory_worlds"] == 16


def test_bench_rejects_peers_without_vector(capsys):
    with pytest.raises(SystemExit):
        bench.main(["--peers"])
    assert "--peers and --train need --vector" in capsys.readouterr().err
