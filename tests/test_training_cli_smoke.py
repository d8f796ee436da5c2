"""``swarmzoo-train POLICY --smoke``: every trainer's smoke configuration runs end to end."""

from __future__ import annotations

import json

import pytest
from swarmzoo.training import cli
from swarmzoo.training.runs import TRAINERS
from swarmzoo.training.smoke import SMOKE


def test_every_trainer_has_a_smoke_configuration():
    assert set(SMOKE) == set(TRAINERS)


@pytest.mark.slow
@pytest.mark.parametrize("policy", sorted(SMOKE))
def test_smoke_run_trains_saves_and_says_so_first(policy, tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert cli.main([policy, "--smoke", "--run-dir", str(run_dir), "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"swarmzoo-train {policy}: smoke configuration")
    assert any(line.startswith("final checkpoint:") for line in lines)
    final = next(run_dir.glob("final.*"))
    assert final.stat().st_size > 0
    config = json.loads((run_dir / "config.json").read_text())
    assert config["command"] == f"swarmzoo-train {policy} --smoke --run-dir {run_dir} --no-progress"
