"""Figures: files written, real non-empty PNG images."""

import numpy as np
import pytest
from swarmzoo.eval import plots
from swarmzoo.eval.runner import run_episode

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def trace():
    tr = plots.EpisodeTrace()
    run_episode("gmp_paper", "find_target_9x10", 0, record=tr, max_steps=120)
    return tr


def _is_real_png(path, min_side=200):
    import matplotlib.image as mpimg

    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5000
    img = mpimg.imread(path)
    assert img.shape[0] >= min_side and img.shape[1] >= min_side
    # Not a blank canvas: many distinct colours.
    flat = (img[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    assert len(np.unique(flat, axis=0)) > 20


def test_trace_collects_plan_and_coverage(trace):
    assert len(trace.times) == len(trace.coverage) == trace.record.steps + 1
    assert trace.coverage[-1] > 0.0
    assert len(trace.plan["mission_points"]) > 0
    assert len(trace.snapshot["trajectories"]) == 2


def test_episode_and_coverage_figures(tmp_path, trace):
    a = plots.plot_episode(trace, tmp_path / "map.png")
    b = plots.plot_coverage([trace, trace], tmp_path / "sub" / "cov.png", goal=0.95)
    _is_real_png(a)
    _is_real_png(b)


def test_voronoi_cells_tile_the_zone():
    pts = np.random.default_rng(0).uniform([0, 0], [20, 30], size=(12, 2))
    cells = plots.voronoi_cells(pts, (20.0, 30.0))
    area = 0.0
    for c in cells:
        x, y = c[:, 0], c[:, 1]
        area += 0.5 * abs(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))
        assert (c >= -1e-9).all() and (c[:, 0] <= 20 + 1e-9).all() and (c[:, 1] <= 30 + 1e-9).all()
    assert area == pytest.approx(600.0, rel=1e-6)


def test_leaderboard_chart_shows_success_rates(tmp_path):
    from swarmzoo.eval import stats

    def row(pol, sc, k, n=20, iqm=30.0):
        succ = stats.wilson_interval(k, n).to_dict()
        t = {"estimate": iqm if k else None, "lo": None, "hi": None, "n": k}
        return {
            "policy": pol,
            "scenario": sc,
            "aggregates": {"success": succ, "mission_time_s": {"iqm": t, "mean": t}},
        }

    rows = [
        row("a", "s1", 20, iqm=10.0),
        row("b", "s1", 4, iqm=20.0),  # 20%: a fifth of a full bar, labelled as such
        row("a", "s2", 0),  # a failure: drawn as 0, labelled
        {"policy": "b", "scenario": "s2", "aggregates": None, "error": "boom"},
        row("c", "s1", 20),  # c did not run on s2
    ]
    full_lo = rows[0]["aggregates"]["success"]["lo"]
    assert plots._success_bar(rows[0]) == (1.0, full_lo, 1.0, "20/20 · 10.0 s")
    rate, lo, hi, label = plots._success_bar(rows[1])
    assert rate == 0.2 and lo < 0.2 < hi < 1.0 and label == "4/20 · 20.0 s"
    rate, lo, hi, label = plots._success_bar(rows[2])
    assert (rate, lo, label) == (0.0, 0.0, "0/20 fail") and hi > 0
    assert plots._success_bar(rows[3])[3] == "error"
    assert plots._success_bar(None)[3] == "not run"
    _is_real_png(plots.plot_leaderboard(rows, tmp_path / "lb.png"))
    with pytest.raises(ValueError, match="no rows"):
        plots.plot_leaderboard([], tmp_path / "x.png")
