"""A tiny leaderboard: md + json written, rows per policy, bit-identical regeneration."""

import json

import pytest

from swarmzoo.eval import leaderboard as lbm

ARGS = ["--seeds", "2", "--policies", "random", "gmp_paper", "--scenarios", "find_target_9x10",
        "--workers", "1", "--no-progress", "--no-chart"]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    a = tmp_path_factory.mktemp("a")
    b = tmp_path_factory.mktemp("b")
    assert lbm.main(ARGS + ["--out", str(a)]) == 0
    assert lbm.main(ARGS + ["--out", str(b)]) == 0
    return a, b


def test_tiny_leaderboard_is_bit_identical(two_runs):
    a, b = two_runs
    for name in ("leaderboard.md", "leaderboard.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_tiny_leaderboard_content(two_runs):
    a, _ = two_runs
    doc = json.loads((a / "leaderboard.json").read_text())
    assert doc["test_seed_start"] == lbm.TEST_SEED_START == 1_000_000
    rows = {r["policy"]: r for r in doc["rows"]}
    assert set(rows) == {"random", "gmp_paper"}
    for r in rows.values():
        assert r["scenario"] == "find_target_9x10"
        assert r["seeds"] == {"start": 1_000_000, "count": 2}
        assert r["aggregates"]["seeds"] == [1_000_000, 1_000_001]
        assert "plan_cpu_ms" not in r["aggregates"]  # timings live in the timings file
    md = (a / "leaderboard.md").read_text()
    assert "## find_target_9x10" in md and "| gmp_paper |" in md and "| random |" in md
    # gmp_paper outranks random (sorted by success, then time).
    assert md.index("| gmp_paper |") < md.index("| random |")
    assert "Fastest: gmp_paper." in md
    timings = json.loads((a / "leaderboard_timings.json").read_text())
    assert all(t["plan_cpu_ms"] > 0 for t in timings["rows"])


def test_crashing_policy_gets_an_error_row(monkeypatch, tmp_path):
    from swarmzoo.baselines import registry

    def broken(seed=0, **kw):
        raise RuntimeError("cannot build")

    monkeypatch.setitem(registry.POLICIES, "broken_policy", broken)
    suite = (lbm.SuiteEntry("find_target_9x10", "t"),)
    rows, timings = lbm.run_leaderboard(["broken_policy", "random"], suite, 1, workers=1,
                                        progress=False, max_steps=20)
    assert rows[0]["aggregates"] is None and "cannot build" in rows[0]["error"]
    assert rows[1]["aggregates"]["n_episodes"] == 1
    paths = lbm.write_leaderboard(tmp_path, rows, timings, suite, 1,
                                  ["broken_policy", "random"], chart=False)
    assert "error: 1/1 episodes raised" in paths["md"].read_text()


def test_compare_lines():
    def row(pol, est, lo, hi):
        iv = {"estimate": est, "lo": lo, "hi": hi, "n": 5}
        return {"policy": pol, "aggregates": {"mission_time_s": {"iqm": iv}}}
    rows = [row("gmp_paper", 100.0, 90.0, 110.0), row("gmp_minmax", 60.0, 55.0, 65.0),
            row("lawnmower", 50.0, 45.0, 95.0)]
    fastest, best_mm = lbm.compare(rows)
    assert fastest.startswith("Fastest: lawnmower vs gmp_paper") and "50% shorter" in fastest
    assert "intervals overlap" in fastest
    assert best_mm.startswith("Best min-max planner: gmp_minmax") and "do not overlap" in best_mm


def test_cpu_lives_outside_the_reproducible_files(two_runs):
    a, _ = two_runs
    md = (a / "leaderboard.md").read_text()
    assert "CPU" not in md.split("## ")[1]  # no CPU column in the tables
    assert "leaderboard_cpu.md" in md
    timings = json.loads((a / "leaderboard_timings.json").read_text())["rows"]
    cpu_md = (a / "leaderboard_cpu.md").read_text()
    for t in timings:
        row = next(line for line in cpu_md.splitlines() if line.startswith(f"| {t['policy']} |"))
        assert f"{t['plan_cpu_ms']:,.1f}" in row


def test_render_only_reproduces_the_files(two_runs, tmp_path):
    a, _ = two_runs
    for name in ("leaderboard.json", "leaderboard_timings.json"):
        (tmp_path / name).write_bytes((a / name).read_bytes())
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 0
    for name in ("leaderboard.md", "leaderboard.json", "leaderboard_cpu.md"):
        assert (tmp_path / name).read_bytes() == (a / name).read_bytes(), name
    assert lbm.main(["--render-only", "--out", str(tmp_path / "missing")]) == 1


def test_seeds_for_caps_the_large_swarm():
    big = next(e for e in lbm.SUITE if e.scenario == "explore_swarm_64")
    assert len(lbm.seeds_for(big, 20)) == big.max_seeds < 20
    assert all(s >= lbm.TEST_SEED_START for s in lbm.seeds_for(big, 20))
    assert max(lbm.DEV_SEEDS) < lbm.TEST_SEED_START
