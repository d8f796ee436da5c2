"""The committed leaderboard replays: episodes drawn from `eval/results/leaderboard.json` played
again through the runner give back every recorded field, bit for bit. A change that moves an
episode (physics, sensors, channel, a planner, a checkpoint) fails here until the leaderboard is
regenerated with it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from swarmzoo.eval.leaderboard import document_seeds
from swarmzoo.eval.runner import run_episode

LEADERBOARD = Path(__file__).resolve().parents[1] / "eval" / "results" / "leaderboard.json"

#: One row per kind of policy (scripted GMP, auction, coverage sweep, each learned part, the
#: end-to-end actor, random), on scenarios that play in seconds; fault and loss rows included.
ROWS = [
    ("gmp_paper", "find_target_9x10"),
    ("gmp_paper_replan", "explore_20x30_failure"),
    ("auction_minmax_flyby", "find_target_20x20"),
    ("lawnmower", "explore_20x30_lossy"),
    ("gmp_learned_controller", "find_target_9x10"),
    ("learned_reassign", "find_target_9x10"),
    ("mappo_e2e", "find_target_9x10"),
    ("random", "find_target_9x10"),
]


def _board() -> dict:
    return json.loads(LEADERBOARD.read_text())


def _committed() -> dict[tuple[str, str], dict]:
    return {(r["policy"], r["scenario"]): r["episodes"] for r in _board()["rows"]}


def _same(recorded: object, now: object) -> bool:
    if isinstance(now, float):
        recorded = math.nan if recorded is None else float(recorded)
        return recorded == now or (math.isnan(recorded) and math.isnan(now))
    return recorded == now


@pytest.mark.slow
@pytest.mark.parametrize("policy,scenario", ROWS, ids=[f"{p}-{s}" for p, s in ROWS])
def test_committed_episode_replays_bit_for_bit(policy, scenario):
    episodes = _committed()[(policy, scenario)]
    i = len(episodes["seed"]) - 1  # the row's last seed
    secret = document_seeds(_board())  # the party seeds derive from the run's secret, if any
    record = vars(run_episode(policy, scenario, episodes["seed"][i], secret=secret))
    moved = {
        field: (values[i], record[field])
        for field, values in episodes.items()
        if not _same(values[i], record[field])
    }
    assert moved == {}, (
        f"{policy} on {scenario}, seed {episodes['seed'][i]}: recorded vs now {moved}"
    )


def test_the_replayed_rows_are_on_the_leaderboard():
    committed = _committed()
    assert [r for r in ROWS if r not in committed] == []
    assert all(len(committed[r]["seed"]) >= 1 for r in ROWS)
