"""What isolation costs: the same episodes played with every party in the judge's process and
with every party in its own process (`swarmzoo.eval.party_process`).

Both runs give bit-identical records (checked here); the figure is the per-episode wall-time
ratio and the added time per step. The party server is started (and its policy code imported)
before timing, as a leaderboard worker does once for all its episodes.
"""

from __future__ import annotations

import os
import platform
import statistics
from typing import Any

from swarmzoo.eval.runner import run_episode

POLICY, SCENARIO = "gmp_paper", "explore_20x30"


def run_isolation_bench(
    policy: str = POLICY, scenario: str = SCENARIO, seeds: tuple[int, ...] = (0, 1, 2)
) -> dict[str, Any]:
    """Wall time of each seed's episode in-process and isolated, and their ratio."""
    run_episode(policy, scenario, seeds[0], isolation="process", compute_bound=False, max_steps=2)
    rows = []
    for seed in seeds:
        inline = run_episode(policy, scenario, seed, compute_bound=False)
        isolated = run_episode(policy, scenario, seed, compute_bound=False, isolation="process")
        if inline.identity() != isolated.identity():
            raise RuntimeError(f"seed {seed}: the isolated episode differs from the in-process one")
        rows.append(
            {
                "seed": seed,
                "steps": inline.steps,
                "inline_s": inline.wall_s,
                "process_s": isolated.wall_s,
                "ratio": isolated.wall_s / inline.wall_s,
                "added_ms_per_step": 1000.0 * (isolated.wall_s - inline.wall_s) / inline.steps,
            }
        )
    return {
        "policy": policy,
        "scenario": scenario,
        "cpu": f"{platform.processor() or platform.machine()} ({os.cpu_count()} cores)",
        "rows": rows,
        "median_ratio": statistics.median(r["ratio"] for r in rows),
        "median_added_ms_per_step": statistics.median(r["added_ms_per_step"] for r in rows),
    }


def format_isolation_bench(r: dict[str, Any]) -> str:
    """A markdown table of `run_isolation_bench`'s results."""
    lines = [
        f"Isolation cost: {r['policy']} on {r['scenario']}, {r['cpu']}:",
        "",
        "| seed | steps | in-process s | isolated s | ratio | added ms/step |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for row in r["rows"]:
        lines.append(
            f"| {row['seed']} | {row['steps']} | {row['inline_s']:.2f} | {row['process_s']:.2f} "
            f"| {row['ratio']:.2f} | {row['added_ms_per_step']:.2f} |"
        )
    lines += [
        "",
        (
            f"Median ratio {r['median_ratio']:.2f}, median added time "
            f"{r['median_added_ms_per_step']:.2f} ms per step; the records are bit-identical."
        ),
    ]
    return "\n".join(lines)
