"""``swarmzoo-faultsweep``: how planners degrade under message loss and drone failures.

    swarmzoo-faultsweep [--seeds 20] [--seed-start 0] [--workers N] [--out DIR]
                        [--policies gmp_paper,...] [--levels loss0,fail1,...] [--max-steps N]

On ``explore_20x30`` each policy runs the same seeds at every fault level:

* ``loss0`` / ``loss30`` / ``loss60`` / ``loss90``: the env's channel drops 0 / 30 / 60 /
  90 % of the messages (override ``comms_loss_prob``; no drone fails);
* ``fail1`` / ``fail2`` / ``fail3``: drones 0, 2 and 4 (the first 1, 2 or 3 of them) fail, each at
  a time drawn from the episode seed in ``[5 s, 15 s]`` (override ``faults``, the format of
  ``explore_20x30_failure``), early enough that most of their regions are still unseen; no
  message loss.

Every cell (policy x level) is one `swarmzoo.eval.runner.run_many` call aggregated by
`swarmzoo.eval.metrics.aggregate`: success with its Wilson 95 % interval, mission time IQM with
its bootstrap interval (successful episodes), mean coverage, mean drones lost, and how many of
the seeds returned a record (an episode that raises is reported in the cell, never dropped
silently). Prints a Markdown table and, with ``--out DIR``, writes ``DIR/fault_sweep.md`` and
``DIR/fault_sweep.json`` (the aggregates and every episode record).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarmzoo.envs.seeding import DEV_SEEDS
from swarmzoo.eval.cli import check_run_args
from swarmzoo.eval.formatting import fmt_iv, json_safe
from swarmzoo.eval.metrics import MEAN_FIELDS, SUCCESS_TIME_FIELDS, aggregate
from swarmzoo.eval.runner import run_many

SCENARIO = "explore_20x30"
POLICIES = ("gmp_paper", "gmp_paper_replan", "auction_minmax_flyby", "learned_reassign")
#: Drones that fail at the ``failN`` levels (the first N), spread along the takeoff row.
FAULT_AGENTS = (0, 2, 4)
FAULT_WINDOW_S = (5.0, 15.0)


def _faults(n: int) -> list[dict[str, Any]]:
    return [{"agent": a, "window_s": list(FAULT_WINDOW_S)} for a in FAULT_AGENTS[:n]]


#: level id -> (label, overrides)
LEVELS: dict[str, tuple[str, dict[str, Any]]] = {
    **{f"loss{p}": (f"{p}% message loss", {"comms_loss_prob": p / 100.0}) for p in (0, 30, 60, 90)},
    **{
        f"fail{n}": (f"{n} drone{'s' if n > 1 else ''} failing", {"faults": _faults(n)})
        for n in (1, 2, 3)
    },
}

#: A cell's metrics after its success rate, by their `swarmzoo.eval.metrics` names, with their
#: number formats: the mission time's IQM over the successes, then means over all episodes.
TIME_METRIC = (SUCCESS_TIME_FIELDS[0], "{:.1f}")
MEAN_METRICS = tuple(
    (f, fmt) for f, fmt in (("coverage", "{:.1%}"), ("drones_lost", "{:.2f}")) if f in MEAN_FIELDS
)


def metric_label(field: str, stat: str = "") -> str:
    """A column label from a metric's name: ``mission_time_s`` -> ``mission time IQM (s)``."""
    name, unit = field, ""
    for suffix in ("_s", "_m"):
        if field.endswith(suffix):
            name, unit = field[: -len(suffix)], f" ({suffix[1:]})"
    return name.replace("_", " ") + (f" {stat}" if stat else "") + unit


COLUMNS = (
    "policy",
    "level",
    "success [95% CI]",
    metric_label(TIME_METRIC[0], "IQM"),
    *(metric_label(f) for f, _ in MEAN_METRICS),
    "records",
)


def run_cell(
    policy: str,
    level: str,
    seeds: Sequence[int],
    workers: int | None = None,
    max_steps: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run one policy at one level; the cell's aggregates and records (or its error)."""
    label, ov = LEVELS[level]
    cell: dict[str, Any] = {
        "policy": policy,
        "level": level,
        "label": label,
        "overrides": ov,
        "n_seeds": len(seeds),
    }
    try:
        records = run_many(
            policy,
            SCENARIO,
            seeds,
            workers=workers,
            progress=progress,
            max_steps=max_steps,
            overrides=ov,
        )
    except Exception as exc:  # noqa: BLE001 - a crashing policy is a result of the sweep
        cell.update(error=f"{type(exc).__name__}: {str(exc)[:300]}", records=[], aggregates=None)
        return cell
    cell["records"] = [r.to_dict() for r in records]
    cell["aggregates"] = aggregate(records)
    return cell


def table_rows(cells: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """One row per cell, in `COLUMNS` order."""
    rows = []
    for c in cells:
        agg = c.get("aggregates")
        n_rec = len(c.get("records") or [])
        rec = f"{n_rec}/{c['n_seeds']}"
        if agg is None:
            err = c.get("error", "no records").replace("|", "/")
            n_a = ("n/a",) * (1 + len(MEAN_METRICS))
            rows.append((c["policy"], c["label"], f"error: {err[:80]}", *n_a, rec))
            continue
        succ = agg["success"]
        n_succ = round(succ["estimate"] * succ["n"]) if succ["n"] else 0
        rows.append(
            (
                c["policy"],
                c["label"],
                f"{fmt_iv(succ, '{:.0%}')} ({n_succ}/{succ['n']})",
                fmt_iv(agg[TIME_METRIC[0]]["iqm"], TIME_METRIC[1]),
                *(fmt_iv(agg[f], fmt) for f, fmt in MEAN_METRICS),
                rec,
            )
        )
    return rows


def format_markdown(cells: list[dict[str, Any]], seeds: Sequence[int]) -> str:
    """The sweep as a Markdown table with a one-line header of what was run."""
    lo, hi = min(seeds), max(seeds)
    head = (
        f"Fault sweep on `{SCENARIO}`, seeds {lo}..{hi} ({len(seeds)} per cell; 95% "
        "intervals: Wilson for success, bootstrap otherwise; mission time over successes)."
    )
    lines = [
        head,
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "|".join("---" for _ in COLUMNS) + "|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in table_rows(cells)]
    return "\n".join(lines) + "\n"


def sweep(
    policies: Sequence[str],
    levels: Sequence[str],
    seeds: Sequence[int],
    workers: int | None = None,
    max_steps: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Every (policy, level) cell, policies outer, levels in the given order."""
    return [
        run_cell(p, lv, seeds, workers=workers, max_steps=max_steps, progress=progress)
        for p in policies
        for lv in levels
    ]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarmzoo-faultsweep",
        description=f"Message-loss and drone-failure sweep on {SCENARIO}.",
    )
    p.add_argument("--seeds", type=int, default=20, help="seeds per cell (default 20)")
    p.add_argument(
        "--seed-start",
        type=int,
        default=DEV_SEEDS.start,
        help=f"first seed (default {DEV_SEEDS.start}, the development seeds' first)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the machine's cores)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write fault_sweep.md and fault_sweep.json into this folder",
    )
    p.add_argument(
        "--policies",
        default=",".join(POLICIES),
        help=f"comma-separated policy names (default {','.join(POLICIES)})",
    )
    p.add_argument(
        "--levels",
        default=",".join(LEVELS),
        help=f"comma-separated levels (default {','.join(LEVELS)})",
    )
    p.add_argument("--max-steps", type=int, default=None, help="cut episodes at this many steps")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_run_args(parser, args)
    policies = [s for s in args.policies.split(",") if s]
    levels = [s for s in args.levels.split(",") if s]
    from swarmzoo.eval.cli import available_policies

    known = available_policies()
    bad = [p for p in policies if p not in known]
    if bad or not policies:
        parser.error(f"unknown policies {bad}; valid names: {', '.join(known)}")
    bad = [lv for lv in levels if lv not in LEVELS]
    if bad or not levels:
        parser.error(f"unknown levels {bad}; valid levels: {', '.join(LEVELS)}")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        parser.error(f"--out {args.out} exists and is not a folder")
    seeds = list(range(args.seed_start, args.seed_start + args.seeds))
    cells = sweep(
        policies,
        levels,
        seeds,
        workers=args.workers,
        max_steps=args.max_steps,
        progress=not args.no_progress,
    )
    md = format_markdown(cells, seeds)
    print(md, end="")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        doc = {
            "scenario": SCENARIO,
            "seeds": {"start": args.seed_start, "count": args.seeds},
            "levels": {
                k: {"label": v[0], "overrides": v[1]} for k, v in LEVELS.items() if k in levels
            },
            "cells": cells,
        }
        (args.out / "fault_sweep.md").write_text(md)
        (args.out / "fault_sweep.json").write_text(
            json.dumps(json_safe(doc), indent=1, allow_nan=False) + "\n"
        )
        print(f"wrote {args.out / 'fault_sweep.md'} and {args.out / 'fault_sweep.json'}")
    return 1 if any(c.get("error") for c in cells) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
