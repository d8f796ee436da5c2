"""No stale results: a cheap committed leaderboard row recomputed from the current code.

docs/design.md ("Evaluation protocol"): a test recomputes a cheap committed row, so results that the
current code no longer produces cannot stay in ``eval/results/leaderboard.json``. The row is
rebuilt with the leaderboard's own `build_row` from the same seeds (the secret seeds the
leaderboard publishes, or the public test seeds of one written before them) and compared exactly
(every deterministic field: seeds, aggregates, per-episode results; timings are not in the row).
If this fails after a change to the env, planners or evaluation, regenerate the leaderboard:
``swarmzoo-leaderboard --seeds 20 --out eval/results``.
"""

import json
from pathlib import Path

import pytest
from swarmzoo.eval import leaderboard as lbm
from swarmzoo.eval.formatting import json_safe
from swarmzoo.eval.leaderboard_render import dumps_json
from swarmzoo.eval.leaderboard_runs import build_row, seeds_for
from swarmzoo.eval.runner import run_many

COMMITTED = Path(__file__).resolve().parents[1] / "eval" / "results" / "leaderboard.json"
POLICY, SCENARIO = "gmp_paper", "find_target_9x10"
#: What rows written before faults and violations were recorded lack.
NEWER_EPISODE_FIELDS = ("fault", "violation")
NEWER_AGGREGATES = ("fault_episodes", "violations")
REGENERATE = (
    "stale leaderboard: regenerate it with `swarmzoo-leaderboard --seeds 20 --out eval/results`"
)


@pytest.fixture(scope="module")
def committed():
    doc = json.loads(COMMITTED.read_text(encoding="utf-8"))
    row = next(
        (r for r in doc["rows"] if r["policy"] == POLICY and r["scenario"] == SCENARIO), None
    )
    assert row is not None, f"no committed {POLICY} row on {SCENARIO}; {REGENERATE}"
    return doc, row


def _seeds(doc, row):
    """(the row's episode seeds, the document's secret seeds or None)."""
    secret = lbm.document_seeds(doc)
    entry = next(e for e in lbm.SUITE if e.scenario == SCENARIO)
    if secret is not None:
        return seeds_for(entry, row["seeds"]["count"], secret), secret
    start = row["seeds"]["start"]
    return list(range(start, start + row["seeds"]["count"])), None


def test_committed_row_uses_the_current_seeds(committed):
    doc, row = committed
    entry = next(e for e in lbm.SUITE if e.scenario == SCENARIO)
    seeds, secret = _seeds(doc, row)
    assert seeds == seeds_for(entry, doc["seeds_per_row"], secret), REGENERATE
    assert sorted(seeds) == row["aggregates"]["seeds"], REGENERATE
    assert POLICY in doc["policies"]


@pytest.mark.slow
def test_committed_row_is_what_the_current_code_produces(committed):
    doc, row = committed
    entry = next(e for e in lbm.SUITE if e.scenario == SCENARIO)
    seeds, secret = _seeds(doc, row)
    records = run_many(POLICY, SCENARIO, seeds, workers=1, progress=False, secret=secret)
    fresh, _ = build_row(POLICY, entry, seeds, records, secret)
    # Through JSON as the leaderboard writes it (NaN -> null, tuples -> lists).
    fresh = json.loads(dumps_json(json_safe(fresh)))
    assert "error" not in fresh, fresh.get("error")
    assert "episodes" in row, f"the committed row has no per-episode results; {REGENERATE}"
    # A row written before faults and violations were recorded lacks them: it matches a fresh
    # row that has none.
    for field in NEWER_EPISODE_FIELDS:
        if field not in row["episodes"]:
            assert not any(fresh["episodes"].pop(field)), field
    for key in NEWER_AGGREGATES:
        if key not in row["aggregates"]:
            assert fresh["aggregates"].pop(key) == 0, key
    # Field by field first, for a readable failure.
    for field, values in fresh["episodes"].items():
        assert row["episodes"].get(field) == values, f"episodes.{field}: {REGENERATE}"
    for key, value in fresh["aggregates"].items():
        assert row["aggregates"].get(key) == value, f"aggregates.{key}: {REGENERATE}"
    assert row == fresh, REGENERATE
