"""``swarmzoo-faultsweep`` end to end on one seed and two levels: the table and the JSON."""

from __future__ import annotations

import json

import pytest
from swarmzoo.eval import fault_sweep as fs


def test_columns_name_the_metrics_of_the_records():
    from swarmzoo.eval.metrics import FIELD_NAMES

    assert fs.COLUMNS == (
        "policy",
        "level",
        "success [95% CI]",
        "mission time IQM (s)",
        "coverage",
        "drones lost",
        "records",
    )
    assert {f for f, _ in (fs.TIME_METRIC, *fs.MEAN_METRICS)} <= set(FIELD_NAMES)
    assert fs.build_parser().get_default("seed_start") == 0


def test_levels_and_overrides():
    assert list(fs.LEVELS) == ["loss0", "loss30", "loss60", "loss90", "fail1", "fail2", "fail3"]
    assert fs.LEVELS["loss60"][1] == {"comms_loss_prob": 0.6}
    assert [f["agent"] for f in fs.LEVELS["fail3"][1]["faults"]] == [0, 2, 4]
    from swarmzoo.envs import load_scenario

    for _, ov in fs.LEVELS.values():
        load_scenario(fs.SCENARIO, **ov)


@pytest.mark.slow
def test_sweep_one_seed_two_levels(tmp_path, capsys):
    out = tmp_path / "sweep"
    rc = fs.main(
        [
            "--seeds",
            "1",
            "--workers",
            "1",
            "--levels",
            "loss30,fail2",
            "--policies",
            "gmp_paper,auction_minmax_flyby",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    md = (out / "fault_sweep.md").read_text()
    assert md in capsys.readouterr().out
    lines = [ln for ln in md.splitlines() if ln.startswith("| ")]
    assert lines[0].split(" | ")[1:3] == ["level", "success [95% CI]"]
    rows = [ln.strip("| ").split(" | ") for ln in lines[1:]]
    assert [(r[0], r[1]) for r in rows] == [
        ("gmp_paper", "30% message loss"),
        ("gmp_paper", "2 drones failing"),
        ("auction_minmax_flyby", "30% message loss"),
        ("auction_minmax_flyby", "2 drones failing"),
    ]
    for r in rows:
        assert r[2].endswith("(0/1)") or r[2].endswith("(1/1)")
        assert r[6] == "1/1"  # no lost record
    assert rows[1][5].startswith("2.00") and rows[0][5].startswith("0.00")
    doc = json.loads((out / "fault_sweep.json").read_text())
    assert doc["scenario"] == "explore_20x30" and len(doc["cells"]) == 4
    assert doc["cells"][1]["records"][0]["drones_failed"] == 2


def test_bad_arguments_are_usage_errors():
    for argv in (["--levels", "loss42"], ["--policies", "nope"], ["--seeds", "0"]):
        with pytest.raises(SystemExit) as e:
            fs.main(argv)
        assert e.value.code == 2
