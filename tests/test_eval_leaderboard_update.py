"""``swarmzoo-leaderboard --update``: rerun some rows, keep the rest, same files as a full run."""

import json
import shutil
from pathlib import Path

import pytest
from swarmzoo.eval import leaderboard as lbm

RESULTS = Path(__file__).resolve().parents[1] / "eval" / "results"


@pytest.fixture
def copy_of_results(tmp_path):
    for name in ("leaderboard.json", "leaderboard_timings.json", "leaderboard.md"):
        shutil.copy(RESULTS / name, tmp_path / name)
    return tmp_path


def _render_committed(out):
    """``--render-only`` of the committed results into ``out``."""
    for name in ("leaderboard.json", "leaderboard_timings.json"):
        shutil.copy(RESULTS / name, out / name)
    assert lbm.main(["--render-only", "--out", str(out), "--no-chart"]) == 0
    return out


#: Per-episode fields and aggregates a row written before faults and violations were recorded
#: lacks, with the value an episode without either has.
NEWER_EPISODE_FIELDS = {"fault": "", "violation": ""}
NEWER_AGGREGATES = {"fault_episodes": 0, "violations": 0}


def _as_committed(row, committed):
    """``row`` with the fields ``committed`` (an older row) lacks dropped, once they hold
    what an episode without a fault or violation holds."""
    row = json.loads(json.dumps(row))
    for key, empty in NEWER_EPISODE_FIELDS.items():
        if key not in committed.get("episodes", {key: 0}):
            assert set(row["episodes"].pop(key, [])) <= {empty}, key
    for key, empty in NEWER_AGGREGATES.items():
        if key not in (committed.get("aggregates") or {key: 0}):
            assert row["aggregates"].pop(key, empty) == empty, key
    return row


def test_update_reruns_one_row_and_reproduces_the_committed_files(copy_of_results, tmp_path):
    """On a leaderboard of the public test seeds (its JSON has no seed base), --update keeps
    those seeds: the rerun row is the committed one."""
    out = copy_of_results
    before = json.loads((out / "leaderboard.json").read_text())
    argv = ["--update", "--policies", "random", "--scenarios", "find_target_9x10"]
    argv += ["--seeds", str(before["seeds_per_row"]), "--out", str(out)]
    assert lbm.main([*argv, "--workers", "1", "--no-chart", "--no-progress"]) == 0
    after = json.loads((out / "leaderboard.json").read_text())
    assert ("seed_base" in after) == ("seed_base" in before)
    # the same code gives the same row, so every file is what the committed results render to
    assert [_as_committed(a, b) for a, b in zip(after["rows"], before["rows"])] == before["rows"]
    ref = tmp_path / "ref"  # out is tmp_path itself
    ref.mkdir()
    _render_committed(ref)
    assert (out / "leaderboard.md").read_text() == (ref / "leaderboard.md").read_text()


def test_committed_files_are_what_the_committed_results_render_to(tmp_path):
    """After a change to the rendering, re-render: ``swarmzoo-leaderboard --render-only``."""
    ref = _render_committed(tmp_path)
    for name in ("leaderboard.json", "leaderboard.md"):
        assert (ref / name).read_text() == (RESULTS / name).read_text(), (
            f"eval/results/{name} is not what the current code renders from leaderboard.json: "
            "re-render it with `swarmzoo-leaderboard --render-only --out eval/results`"
        )


def test_merge_replaces_and_adds_rows_in_suite_and_registry_order():
    suite = lbm.SUITE[:2]
    a, b = suite[0].scenario, suite[1].scenario

    def row(p, s, tag):
        return {"policy": p, "scenario": s, "tag": tag}

    doc = {
        "suite": [{"scenario": e.scenario} for e in suite],
        "rows": [row("gmp_paper", a, 0), row("random", a, 0), row("gmp_paper", b, 0)],
    }
    timings = [{"t": 0}] * 3
    new = [row("random", a, 1), row("mappo_e2e", b, 1)]
    rows, tim, merged_suite, policies = lbm.merge_rows(
        (doc, timings), new, [{"t": 1}] * 2, ["gmp_paper", "mappo_e2e", "random"]
    )
    assert policies == ["gmp_paper", "mappo_e2e", "random"]
    assert [(r["policy"], r["scenario"], r["tag"]) for r in rows] == [
        ("gmp_paper", a, 0),
        ("random", a, 1),
        ("gmp_paper", b, 0),
        ("mappo_e2e", b, 1),
    ]
    assert [t["t"] for t in tim] == [0, 1, 0, 1]
    assert [e.scenario for e in merged_suite] == [a, b]


def test_merge_adds_a_new_scenario_once_whatever_its_row_count():
    a, b = lbm.SUITE[0].scenario, lbm.SUITE[1].scenario
    doc = {"suite": [{"scenario": a}], "rows": [{"policy": "gmp_paper", "scenario": a}]}
    new = [{"policy": p, "scenario": b} for p in ("gmp_paper", "mappo_e2e", "random")]
    rows, tim, merged_suite, _ = lbm.merge_rows(
        (doc, [{}]), new, [{}] * 3, ["gmp_paper", "mappo_e2e", "random"]
    )
    assert [e.scenario for e in merged_suite] == [a, b]
    assert [(r["policy"], r["scenario"]) for r in rows] == [("gmp_paper", a)] + [
        (r["policy"], b) for r in new
    ]
    assert len(tim) == 4


def test_update_refuses_another_seed_count(copy_of_results, capsys):
    with pytest.raises(SystemExit):
        lbm.main(
            ["--update", "--policies", "random", "--seeds", "3", "--out", str(copy_of_results)]
        )
    assert "seeds per row" in capsys.readouterr().err


def test_update_needs_a_leaderboard(tmp_path, capsys):
    with pytest.raises(SystemExit):
        lbm.main(["--update", "--policies", "random", "--out", str(tmp_path)])
    assert "cannot read the leaderboard" in capsys.readouterr().err
