"""``swarmzoo-leaderboard``: every registered policy on the benchmark suite, on secret seeds.

    swarmzoo-leaderboard [--seeds N] [--out DIR] [--workers N] [--ray ADDR]
                         [--policies a b ...] [--scenarios x y ...] [--update] [--render-only]
                         [--seed-base N --seed-salt HEX]

Writes ``leaderboard.md``, ``leaderboard.json`` and ``leaderboard.png`` (success rates) to
``--out`` (default ``eval/results/``), plus the machine-dependent timings: ``leaderboard_cpu.md``
(planner CPU time per policy and scenario) and ``leaderboard_timings.json``. ``--render-only``
re-renders every file from the ``leaderboard.json`` and ``leaderboard_timings.json`` already in
``--out``, without running an episode; ``--update`` reruns some rows and keeps the others.

Protocol (docs/design.md, "Evaluation protocol"): policies come from the registry only, and every
party's policy runs in its own process (``isolation="process"``, `swarmzoo.eval.party_process`;
there is no in-process leaderboard: that is ``swarmzoo-eval --isolation inline``, for development).
Seeds are secret: a run draws a base and a salt from the OS's entropy
(`swarmzoo.eval.secret_seeds.SecretSeeds.draw`) unless ``--seed-base`` and ``--seed-salt`` give
them, and every scenario's episode seeds (the same for every policy) and every party's seed derive
from them; the files publish both after the run, with the command that replays it. ``--update``
reuses the base and salt of the leaderboard it updates (one written before secret seeds, on the
public held-out test range `swarmzoo.envs.seeding.TEST_SEEDS`, keeps those). An episode a party
cuts short (`swarmzoo.eval.metrics.EpisodeRecord.fault`) is a failure, listed under its
scenario's table; a row with a violation (a success the judge refused) is shown, never ranked,
and the command then exits with code 3 (`EXIT_VIOLATION`) after writing the files. Scenarios
whose file fixes the paper's target are marked as paper reproductions and get no bold; there the
reference team ``oracle_published_target`` runs beside the lower bound, never ranked.
Every row states its seed count (the large swarm runs fewer seeds, `SUITE`); success and the
collision-episode rate have Wilson intervals, times a bootstrap interval of the IQM over
successful episodes. A policy that fails to construct or crashes on a scenario gets a row saying
so. Every policy runs on the same seeds, so every claim that one policy is faster or succeeds
more often rests on the paired per-seed difference, whose bootstrap interval over seeds must
exclude zero (`swarmzoo.eval.leaderboard_compare`). Each row stores its per-episode results
(``episodes``, column-wise, in seed order, timings left out), so ``--render-only`` recomputes the
comparisons; ``leaderboard.json`` keeps them per scenario under ``comparisons``.

The jobs live in their own modules: the runs and rows in `swarmzoo.eval.leaderboard_runs`, the
paired comparisons, verdicts and ranking in `swarmzoo.eval.leaderboard_compare`, the files in
`swarmzoo.eval.leaderboard_render`; this module holds the suite and the command.

Reproducibility: ``leaderboard.md`` and ``leaderboard.json`` are bit-identical for the same
seeds, policies and code, because they hold no timestamps and no timings at all. Planner CPU
time *is* a timing (it moves with the machine and its load; even a decade bucket flipped for one
row between two runs), so it lives in the companion table ``leaderboard_cpu.md`` and in
``leaderboard_timings.json``, which the main table links.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from swarmzoo.baselines.registry import REFERENCE_POLICIES
from swarmzoo.eval.cli import (
    add_export_option,
    available_policies,
    available_scenarios,
    register_exports,
)
from swarmzoo.eval.leaderboard_compare import violation_rows
from swarmzoo.eval.leaderboard_render import write_leaderboard
from swarmzoo.eval.leaderboard_runs import ISOLATION, SuiteEntry, run_leaderboard, runs_on
from swarmzoo.eval.run_options import EXIT_VIOLATION, add_seed_options, secret_from_args
from swarmzoo.eval.secret_seeds import SecretSeeds

DEFAULT_SEEDS = 20
DEFAULT_OUT = Path("eval/results")

SUITE: tuple[SuiteEntry, ...] = (
    SuiteEntry("ladder_1_find_6x6", "ladder rung 1: one drone, open zone"),
    SuiteEntry("ladder_2_find_9x10", "ladder rung 2: two drones, open zone"),
    SuiteEntry("ladder_3_explore_10x10", "ladder rung 3: three drones, three obstacles"),
    SuiteEntry("find_target_9x10", "Table I, paper target"),
    SuiteEntry("find_target_20x20", "Table I, paper target"),
    SuiteEntry("explore_20x30", "Table I"),
    SuiteEntry("find_target_20x20_random_target", "random target position"),
    SuiteEntry("find_target_20x20_clustered", "clustered takeoff"),
    SuiteEntry("explore_20x30_clustered", "clustered takeoff"),
    SuiteEntry("explore_20x30_failure", "one drone fails mid-mission"),
    SuiteEntry("explore_20x30_lossy", "30% message loss"),
    SuiteEntry("find_target_20x20_harsh_camera", "640 px stream, 60° marker viewing limit"),
    SuiteEntry("explore_swarm_64", "large swarm (64 drones)", max_seeds=5),
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarmzoo-leaderboard",
        description="Every registered policy on the benchmark suite, each party in its own "
        "process, on secret seeds published after the run.",
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=DEFAULT_SEEDS,
        help=f"seeds per row (default {DEFAULT_SEEDS}; large swarms fewer)",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    add_export_option(p)
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--ray", default=None, metavar="auto|ADDR|local", help="run on Ray")
    p.add_argument(
        "--policies", nargs="+", default=None, help="registered policies to include (default: all)"
    )
    p.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        help="suite scenarios to include (default: the whole suite)",
    )
    p.add_argument("--max-steps", type=int, default=None, help="cut episodes at this many steps")
    p.add_argument(
        "--render-only",
        action="store_true",
        help="re-render the files from leaderboard.json and leaderboard_timings.json "
        "already in --out (runs no episode)",
    )
    p.add_argument(
        "--update",
        action="store_true",
        help="run only --policies/--scenarios and replace those rows of the leaderboard "
        "already in --out (same --seeds); every other row is kept as it is",
    )
    p.add_argument("--no-chart", action="store_true", help="skip leaderboard.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_seed_options(
        p,
        "(default: drawn from the OS's entropy; --update reuses the leaderboard's own; the files "
        "publish both after the run)",
    )
    p.add_argument("--isolation", default=ISOLATION, help=argparse.SUPPRESS)
    return p


def published_seeds(doc: dict[str, Any]) -> dict[str, Any] | None:
    """The secret seeds a leaderboard document publishes (`SecretSeeds.published`), or None
    for one on the public test seeds; ValueError when they are not valid seeds."""
    if "seed_base" not in doc:
        return None
    SecretSeeds(doc["seed_base"], doc["seed_salt"])  # checks them
    return {k: doc[f"seed_{k}"] for k in ("base", "salt", "derivation")}


def document_seeds(doc: dict[str, Any]) -> SecretSeeds | None:
    """The `SecretSeeds` a leaderboard document ran on (None: the public test seeds)."""
    seeds = published_seeds(doc)
    return None if seeds is None else SecretSeeds(seeds["base"], seeds["salt"])


def _committed(out: Path, n_seeds: int) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The leaderboard already in ``out`` (for ``--update``); ValueError names the problem."""
    try:
        doc = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
        timings = json.loads((out / "leaderboard_timings.json").read_text())["rows"]
        rows, per_row = doc["rows"], doc["seeds_per_row"]
        published_seeds(doc)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"--update: cannot read the leaderboard in {out}: {exc!r}") from None
    if per_row != n_seeds:
        raise ValueError(
            f"--update: the leaderboard in {out} has {per_row} seeds per row; pass --seeds "
            f"{per_row} (or regenerate it whole)"
        )
    if not isinstance(rows, list) or len(rows) != len(timings):
        raise ValueError(f"--update: {out}: rows and timings do not match")
    return doc, timings


def merge_rows(
    base: tuple[dict[str, Any], list[dict[str, Any]]],
    rows: list[dict[str, Any]],
    timings: list[dict[str, Any]],
    registered: list[str],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], tuple[SuiteEntry, ...], list[str]]:
    """``base``'s rows with the (policy, scenario) rows of ``rows`` replaced or added; rows in
    suite x policy order (the policies sorted as in ``registered``)."""
    doc, old_timings = base
    table = {(r["policy"], r["scenario"]): (r, t) for r, t in zip(doc["rows"], old_timings)}
    table.update({(r["policy"], r["scenario"]): (r, t) for r, t in zip(rows, timings)})
    order = {p: i for i, p in enumerate(registered)}
    policies = sorted({p for p, _ in table}, key=lambda p: (order.get(p, len(order)), p))
    by_name = {e.scenario: e for e in SUITE}
    names = [s["scenario"] for s in doc["suite"]]
    names += [n for n in dict.fromkeys(r["scenario"] for r in rows) if n not in names]
    suite = tuple(by_name.get(n) or SuiteEntry(n, "", None) for n in names)
    keys = [(p, e.scenario) for e in suite for p in policies if (p, e.scenario) in table]
    return (
        [table[k][0] for k in keys],
        [table[k][1] for k in keys],
        tuple(sorted(suite, key=lambda e: names.index(e.scenario))),
        policies,
    )


def _render_only(out: Path, no_chart: bool) -> int:
    """Re-render every file from the results already in ``out``."""
    try:
        doc = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
        timings = json.loads((out / "leaderboard_timings.json").read_text())["rows"]
        by_name = {e.scenario: e for e in SUITE}
        suite = tuple(
            by_name.get(s["scenario"]) or SuiteEntry(s["scenario"], s["note"], s["max_seeds"])
            for s in doc["suite"]
        )
        paths = write_leaderboard(
            out,
            doc["rows"],
            timings,
            suite,
            doc["seeds_per_row"],
            doc["policies"],
            chart=not no_chart,
            seeds=published_seeds(doc),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"swarmzoo-leaderboard: error: cannot re-render from {out}: {exc!r}", file=sys.stderr)
        return 1
    for p in paths.values():
        print(f"wrote {p}")
    return _violations(doc["rows"])


def _violations(rows: list[dict[str, Any]]) -> int:
    """`EXIT_VIOLATION`, naming the rows on stderr, when some row holds a violation; else 0."""
    bad = violation_rows(rows)
    if not bad:
        return 0
    print(
        "swarmzoo-leaderboard: violations (rows shown, not ranked): " + "; ".join(bad),
        file=sys.stderr,
    )
    return EXIT_VIOLATION


def _update_seeds(
    parser: argparse.ArgumentParser, out: Path, doc: dict[str, Any], given: SecretSeeds | None
) -> SecretSeeds | None:
    """The seeds ``--update`` runs on: those of the leaderboard it updates."""
    have = document_seeds(doc)
    if have is None and given is not None:
        parser.error(
            f"--update: the leaderboard in {out} ran on the public test seeds (written before "
            "secret seeds), and --update keeps them: drop --seed-base/--seed-salt, or regenerate "
            "it whole"
        )
    if have is not None and given is not None and given != have:
        parser.error(
            f"--update: the leaderboard in {out} ran on --seed-base {have.base} --seed-salt "
            f"{have.salt}, and --update reuses them: drop --seed-base/--seed-salt"
        )
    return have


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    if args.isolation != ISOLATION:
        parser.error(
            f"--isolation {args.isolation}: the leaderboard runs every party in its own process, "
            "always; an in-process run is for swarmzoo-eval --isolation inline (development)"
        )
    given = secret_from_args(parser, args)
    register_exports(parser, args.rllib_policy)
    registered = available_policies()
    if not registered:
        parser.error("the policy registry (swarmzoo.baselines.registry) is not available")
    registered += list(REFERENCE_POLICIES)
    policies = registered if args.policies is None else list(args.policies)
    unknown = [p for p in policies if p not in registered]
    if unknown:
        parser.error(f"unknown policies {unknown}; valid policies: {', '.join(registered)}")
    suite = SUITE
    if args.scenarios is not None:
        names = [e.scenario for e in SUITE]
        bad = [s for s in args.scenarios if s not in names]
        if bad:
            parser.error(f"unknown suite scenarios {bad}; the suite is: {', '.join(names)}")
        suite = tuple(e for e in SUITE if e.scenario in args.scenarios)
    missing = [e.scenario for e in suite if e.scenario not in available_scenarios()]
    if missing:
        parser.error(f"scenarios {missing} are not registered in swarmzoo.envs")
    if not any(runs_on(p, e.scenario) for p in policies for e in suite):
        parser.error(
            f"{', '.join(policies)}: runs only on scenarios whose target is published, and none "
            "of the chosen scenarios publishes one"
        )
    if args.render_only:
        if given is not None:
            parser.error(
                "--render-only renders the seeds its leaderboard.json records: drop "
                "--seed-base/--seed-salt"
            )
        return _render_only(args.out, args.no_chart)
    base = None
    if args.update:
        try:
            base = _committed(args.out, args.seeds)
        except ValueError as exc:
            parser.error(str(exc))
        secret = _update_seeds(parser, args.out, base[0], given)
    else:
        secret = given or SecretSeeds.draw()
    t0 = time.perf_counter()
    try:
        rows, timings = run_leaderboard(
            policies,
            suite,
            args.seeds,
            secret=secret,
            workers=args.workers,
            ray=args.ray,
            progress=not args.no_progress,
            max_steps=args.max_steps,
        )
    except (RuntimeError, ImportError) as exc:  # e.g. no Ray cluster, a missing extra
        print(f"swarmzoo-leaderboard: error: {exc}", file=sys.stderr)
        return 1
    n_run = len(rows)
    if base is not None:
        rows, timings, suite, policies = merge_rows(base, rows, timings, registered)
    seeds = None if secret is None else secret.published()
    paths = write_leaderboard(
        args.out, rows, timings, suite, args.seeds, policies, chart=not args.no_chart, seeds=seeds
    )
    for p in paths.values():
        print(f"wrote {p}")
    print(f"{n_run} rows in {time.perf_counter() - t0:.0f} s")
    return _violations(rows)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
