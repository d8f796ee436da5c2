"""``swarmzoo-train-bench`` (`swarmzoo.training.throughput_bench`): SB3 PPO throughput through
the batched adapter and through `ParallelVecEnv`, on its smallest setting, and its table."""

from __future__ import annotations

import json

import pytest
from swarmzoo.training import throughput_bench as tb


def _adapter(rows, wall, steps, live):
    return {
        "rows": rows,
        "wall_s": wall,
        "row_steps": steps,
        "row_steps_per_s": steps / wall,
        "live_agent_steps_per_s": live / wall,
        "live_fraction": live / steps,
    }


def test_format_reports_both_adapters_and_their_ratio():
    r = {
        "n_worlds": 32,
        "timesteps": 24_576,
        "scenario": "explore_20x30",
        "hyperparameters": {"n_steps": 64},
        tb.ADAPTERS[0]: _adapter(192, 1.0, 34_772, 28_222),
        tb.ADAPTERS[1]: _adapter(192, 2.0, 23_034, 18_820),
        "ratio_live_agent_steps": 28_222 / 9_410,
    }
    text = tb.format_train_bench(r)
    assert text.startswith("PPO training throughput on explore_20x30 (32 worlds, 24,576 row-steps")
    assert "| BatchedVecEnv + MaskedPPO | 192 | 1.0 | 34,772 | 28,222 | 81% |" in text
    assert "| ParallelVecEnv + PPO | 192 | 2.0 | 11,517 | 9,410 | 82% |" in text
    assert text.endswith("Ratio of live agent-steps/s: 3.00x")


@pytest.mark.slow
def test_quick_run_writes_both_adapters(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    path = tmp_path / "train.json"
    assert tb.main(["--quick", "--json", str(path)]) == 0
    res = json.loads(path.read_text())
    assert res["n_worlds"] == 4 and res["timesteps"] == 1024
    for name in tb.ADAPTERS:
        m = res[name]
        assert m["rows"] == 4 * 6 and m["row_steps"] >= 1024
        assert m["live_agent_steps_per_s"] > 0 and 0 < m["live_fraction"] <= 1
    assert res["ratio_live_agent_steps"] > 0
    out = capsys.readouterr().out
    assert "Ratio of live agent-steps/s" in out and f"wrote {path}" in out
