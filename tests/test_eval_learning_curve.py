"""The MAPPO learning-curve figure (`swarmzoo.eval.learning_curve`)."""

import json
import math

import pytest
from swarmzoo.eval import learning_curve as lc

HEADER = "time/total_timesteps,time/time_elapsed,mission/episodes,mission/success,"
HEADER += "mission/time_s,mission/coverage,mission/target_found,mission/drones_lost\n"


def test_curve_keeps_rollouts_with_episodes_and_smooths_by_episode_count(tmp_path):
    p = tmp_path / "progress.csv"
    p.write_text(HEADER + "100,6,0,,,,,\n200,12,2,0.0,150,0.5,0.0,0\n300,18,6,1.0,50,0.9,1.0,0\n")
    rows = lc.read_curve(p)
    assert [r["steps"] for r in rows] == [200.0, 300.0]
    assert rows[-1]["minutes"] == pytest.approx(0.3)
    # (2 x 0 + 6 x 1) / 8 episodes
    assert lc.smooth(rows, "success") == [0.0, pytest.approx(0.75)]
    assert lc.smooth(rows, "time_s", window=1) == [150.0, 50.0]


def test_a_file_without_mission_columns_is_named(tmp_path):
    p = tmp_path / "progress.csv"
    p.write_text("time/total_timesteps,time/time_elapsed\n100,1\n")
    with pytest.raises(ValueError, match="no rollout with finished episodes"):
        lc.read_curve(p)


def test_baseline_is_gmp_paper_iqm_from_the_leaderboard():
    doc = json.loads(lc.LEADERBOARD.read_text())
    t = lc.baseline_time(doc, "explore_20x30")
    row = next(
        r for r in doc["rows"] if r["policy"] == "gmp_paper" and r["scenario"] == "explore_20x30"
    )
    assert t == row["aggregates"]["mission_time_s"]["iqm"]["estimate"] and t > 0
    assert math.isnan(lc.baseline_time(doc, "no_such_scenario"))


def test_shipped_curves_plot(tmp_path, capsys):
    out = tmp_path / "curve.png"
    assert lc.main(["--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "explore_20x30:" in text and "find_target_20x20_random_target:" in text
