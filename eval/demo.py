"""``python -m swarmzoo.eval.demo --out DIR`` (``make demo``): the paper's experiment in minutes.

Runs ``gmp_paper`` on the three Table I scenarios (``find_target_9x10``, ``find_target_20x20``,
``explore_20x30``) for a few development seeds each, prints each summary table, and writes to
``DIR``: a Fig. 4-style map per scenario (``<scenario>.png``), coverage against time of every
episode (``coverage.png``), one rerun recording (``explore_20x30.rrd``) and ``demo.json`` with
all records and aggregates.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from swarmzoo.eval.cli import format_summary
from swarmzoo.eval.formatting import json_safe
from swarmzoo.eval.metrics import aggregate

TABLE_I = ("find_target_9x10", "find_target_20x20", "explore_20x30")
DEMO_POLICY = "gmp_paper"
RECORDED = "explore_20x30"


def run_demo(
    out: Path,
    seeds: int = 3,
    policy: str = DEMO_POLICY,
    scenarios: tuple[str, ...] = TABLE_I,
    record: str | None = RECORDED,
) -> dict:
    """Run the demo and write its files; returns the JSON document."""
    from swarmzoo.eval import plots
    from swarmzoo.eval.runner import run_episode

    out.mkdir(parents=True, exist_ok=True)
    doc: dict = {"policy": policy, "seeds": list(range(seeds)), "scenarios": {}}
    traces = []
    for sc in scenarios:
        records = []
        for seed in range(seeds):
            trace = plots.EpisodeTrace(label=f"{sc} seed {seed}")
            observers: list = [trace]
            if record == sc and seed == 0:
                from swarmzoo.eval.rerun_log import RerunRecorder

                observers.append(RerunRecorder(out / f"{sc}.rrd"))
            records.append(run_episode(policy, sc, seed, record=observers))
            traces.append(trace)
            if seed == 0:
                plots.plot_episode(trace, out / f"{sc}.png")
        agg = aggregate(records)
        print(format_summary(agg, f"\n{policy} on {sc}, seeds 0..{seeds - 1} (95% intervals)"))
        doc["scenarios"][sc] = {"aggregates": agg, "records": [r.to_dict() for r in records]}
    plots.plot_coverage(traces, out / "coverage.png")
    (out / "demo.json").write_text(json.dumps(json_safe(doc), indent=1) + "\n")
    return doc


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m swarmzoo.eval.demo",
        description="gmp_paper on the Table I scenarios: tables, figures and a rerun recording.",
    )
    p.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder")
    p.add_argument("--seeds", type=int, default=3, help="seeds per scenario (default 3)")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error(f"--seeds must be >= 1, got {args.seeds}")
    t0 = time.perf_counter()
    run_demo(args.out, args.seeds)
    files = sorted(f.name for f in args.out.iterdir())
    print(f"\nwrote {', '.join(files)} to {args.out}/ in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
