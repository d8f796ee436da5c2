"""The GMP planning bench: structure of the result and of its table (timings are not asserted:
the shared test machine is too noisy for a 20 ms bound; `make bench` reports them)."""

import pytest
from swarmzoo.eval.bench_planners import SIZES, bench_brief, format_planner_bench, run_planner_bench


def test_small_bench_result_and_table():
    r = run_planner_bench(repeats_small=3, sizes=("small",))
    assert set(r) == {"small"}
    s = r["small"]
    assert s["n_agents"] == 6 and s["n_points"] == 100 and s["runs"] == 3
    assert s["ok"] == (s["median_s"] < s["target_s"]) and s["min_s"] <= s["median_s"]
    assert set(s["steps_s"]) == {"sample", "kmeans", "mission_points", "routes", "missions"}
    assert sum(s["steps_s"].values()) <= s["median_s"] * 3
    table = format_planner_bench(r)
    assert "small" in table and "100" in table and "ms" in table


def test_bench_brief_keeps_obstacles_off_takeoff_rows():
    b = bench_brief(**SIZES["large"])
    assert b.n_agents == 1000 and b.n_mission_points == 10_000
    assert b.obstacles[:, 1].min() > b.takeoff_points[:, 1].max()


def test_unknown_size_raises():
    with pytest.raises(ValueError, match="huge"):
        run_planner_bench(sizes=("huge",))
