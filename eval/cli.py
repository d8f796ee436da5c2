"""``swarmzoo-eval``: run a registered policy on a scenario over a range of seeds.

    swarmzoo-eval --policy gmp_paper --scenario explore_20x30 --seeds 20 [--seed-start 0]
                  [--json out.json] [--rerun ep.rrd] [--plot ep.png] [--workers N] [--ray auto]
                  [key=value ...]

``--scenario`` is a registered id or the path of a scenario YAML file; trailing ``key=value``
arguments override scenario/env fields as ``uav_swarm_v2.parallel_env(**overrides)`` does
(values are read as YAML scalars or lists: ``n_agents=8 collision_mode=penalty
zone=[25,25]``). A bad file, key or value is a usage error naming it, before any episode runs.

Prints a summary table (success with its Wilson interval, mission time IQM with its bootstrap
interval, time to find, coverage, path length, collisions, planner CPU time, gap to the lower
bound) and optionally writes a JSON file with one record per episode plus the aggregates. The
first seed can also be recorded to a rerun ``.rrd`` file and drawn as a Fig. 4-style map (plus
``<plot>_coverage.png``). Unknown policy or scenario names are a usage error (exit code 2) that
lists the valid names.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from swarmzoo.baselines.registry import CHECKPOINT_POLICIES, list_policies, team_factory
from swarmzoo.envs import list_scenarios
from swarmzoo.envs.scenario_registry import parse_overrides as scenario_overrides
from swarmzoo.eval.formatting import fmt_iv, json_safe
from swarmzoo.eval.metrics import EpisodeRecord, aggregate
from swarmzoo.eval.runner import run_episode, run_many

#: Development seeds (free to use); the leaderboard's held-out test seeds start at 1_000_000.
DEV_SEED_START = 0


def add_export_option(p: argparse.ArgumentParser) -> None:
    """``--rllib-policy NAME=PATH`` (repeatable): evaluate an RLlib export as policy NAME."""
    p.add_argument(
        "--rllib-policy",
        action="append",
        default=[],
        metavar="NAME=PATH",
        help="register an RLlib export (swarmzoo-rllib --out) as policy NAME",
    )


def register_exports(parser: argparse.ArgumentParser, specs: list[str]) -> None:
    """Register each ``NAME=PATH`` of ``--rllib-policy``; a bad spec or file is a usage error."""
    from swarmzoo.baselines.registry import register_export

    for spec in specs:
        name, sep, path = spec.partition("=")
        if not sep or not name.isidentifier() or not path:
            parser.error(f"--rllib-policy: expected NAME=PATH, got {spec!r}")
        try:
            register_export(name, path)
        except (ValueError, OSError, ImportError) as exc:
            parser.error(f"--rllib-policy {spec!r}: {exc}")


def available_policies() -> list[str]:
    """Registered policy names."""
    return list(list_policies())


def available_scenarios() -> list[str]:
    """Registered scenario ids."""
    return list(list_scenarios())


def summary_rows(agg: dict[str, Any]) -> list[tuple[str, str]]:
    """``(metric, value)`` rows of the summary table of one aggregate."""
    succ = agg["success"]
    n_succ = round(succ["estimate"] * succ["n"]) if succ["n"] else 0
    return [
        ("episodes", str(agg["n_episodes"])),
        ("success", f"{fmt_iv(succ, '{:.0%}')}  ({n_succ}/{succ['n']})"),
        ("mission time IQM (s)", fmt_iv(agg["mission_time_s"]["iqm"])),
        ("mission time mean (s)", fmt_iv(agg["mission_time_s"]["mean"])),
        ("time to find IQM (s)", fmt_iv(agg["time_to_find_s"]["iqm"])),
        ("coverage", fmt_iv(agg["coverage"], "{:.1%}")),
        ("path length (m)", fmt_iv(agg["path_length_m"])),
        ("collisions", fmt_iv(agg["collisions"], "{:.2f}")),
        ("collision episodes", fmt_iv(agg.get("collision_episodes"), "{:.0%}")),
        (
            "drones crashed / failed (mean)",
            (
                f"{fmt_iv(agg.get('drones_crashed'), '{:.2f}')} / "
                f"{fmt_iv(agg.get('drones_failed'), '{:.2f}')}"
            ),
        ),
        ("lower bound mean (s)", fmt_iv(agg["lower_bound_s"])),
        ("gap to bound IQM", fmt_iv(agg["gap"]["iqm"], "{:.2f}")),
        ("planner CPU (ms/episode)", f"{agg['plan_cpu_ms']:.1f}"),
    ]


def format_summary(agg: dict[str, Any], title: str = "") -> str:
    """The summary table as aligned text (95% intervals in brackets)."""
    rows = summary_rows(agg)
    width = max(len(k) for k, _ in rows)
    lines = [title] if title else []
    lines += [f"  {k:<{width}}  {v}" for k, v in rows]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarmzoo-eval",
        description="Evaluate a registered policy on a scenario over several seeds.",
    )
    p.add_argument("--policy", required=True, help="registered policy name")
    add_export_option(p)
    p.add_argument("--scenario", required=True, help="scenario id or YAML path")
    p.add_argument("--seeds", type=int, default=10, help="number of seeds (default 10)")
    p.add_argument(
        "--seed-start",
        type=int,
        default=DEV_SEED_START,
        help="first seed (default 0; development seeds are 0..9999)",
    )
    p.add_argument("--json", type=Path, help="write records and aggregates to this JSON file")
    p.add_argument("--rerun", type=Path, help="record the first seed to this .rrd file")
    p.add_argument(
        "--plot", type=Path, help="draw the first seed's map to this PNG (and <name>_coverage.png)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the machine's cores)",
    )
    p.add_argument(
        "--ray",
        default=None,
        metavar="auto|ADDR|local",
        help="run episodes on a Ray cluster ('auto', an address, or 'local')",
    )
    p.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="evaluate this checkpoint of a learned policy (gmp_learned_controller, "
        "learned_reassign, learned_reassign_ppo, mappo_e2e) instead of the shipped one",
    )
    p.add_argument("--max-steps", type=int, default=None, help="cut episodes at this many steps")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "overrides",
        nargs="*",
        metavar="key=value",
        help="scenario/env overrides, e.g. n_agents=8 collision_mode=penalty",
    )
    return p


def parse_overrides(parser: argparse.ArgumentParser, items: list[str]) -> dict[str, Any]:
    """``["n_agents=8", ...]`` -> ``{"n_agents": 8}`` (read by the scenario registry's
    `parse_overrides`); a malformed item is a usage error naming it."""
    try:
        return scenario_overrides(items)
    except ValueError as exc:
        parser.error(str(exc))


def validate_output(parser: argparse.ArgumentParser, flag: str, path: Path | None) -> None:
    """Usage error (exit 2) before any episode runs when ``path`` cannot be written."""
    if path is None:
        return
    if path.is_dir():
        parser.error(f"{flag} {path}: is a directory; give a file path")
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f"{flag} {path}: cannot create the folder {parent}: {exc.strerror}")
    existed = path.exists()
    try:  # probe by opening for append (a permission check alone is always true for root)
        with open(path, "a"):
            pass
    except OSError as exc:
        parser.error(f"{flag} {path}: not writable: {exc.strerror}")
    if not existed:
        path.unlink()


def validate_names(parser: argparse.ArgumentParser, policy: str, scenario: str) -> None:
    """Usage error (exit 2) naming the valid policies/scenarios when a name is unknown."""
    from swarmzoo.envs.validation import did_you_mean

    policies = available_policies()
    if policy not in policies:
        parser.error(
            f"unknown policy {policy!r}{did_you_mean(policy, policies)}; valid policies: "
            f"{', '.join(policies) or '(registry not available)'}"
        )
    scenarios = available_scenarios()
    if scenario not in scenarios and not Path(scenario).is_file():
        parser.error(
            f"unknown scenario {scenario!r}{did_you_mean(scenario, scenarios)}: neither a "
            "registered id nor a file; valid "
            f"scenarios: {', '.join(scenarios) or '(env not available)'}"
        )


def validate_checkpoint(parser: argparse.ArgumentParser, policy: str, path: Path) -> None:
    """Usage error (exit 2) for ``--checkpoint`` on a policy without one, or a bad file."""
    if policy not in CHECKPOINT_POLICIES:
        parser.error(
            f"--checkpoint: {policy} has no learned part; the policies that take one are "
            f"{', '.join(CHECKPOINT_POLICIES)}"
        )
    try:
        team_factory(path)(policy)  # loads and checks the file before any episode runs
    except (ValueError, OSError) as exc:
        parser.error(f"--checkpoint {path}: {exc}")


def validate_scenario(
    parser: argparse.ArgumentParser, scenario: str, overrides: dict[str, Any]
) -> None:
    """Usage error (exit 2) when the scenario file or an override is invalid."""
    from swarmzoo.envs import load_scenario

    try:
        load_scenario(scenario, **overrides)
    except (ValueError, TypeError, OSError) as exc:
        parser.error(f"scenario {scenario!r}: {exc}")


def record_first(
    policy: str,
    scenario: str,
    seed: int,
    rerun: Path | None,
    plot: Path | None,
    max_steps: int | None,
    overrides: dict[str, Any] | None = None,
    checkpoint: Path | None = None,
) -> EpisodeRecord:
    """Run ``seed`` in this process with the rerun recorder and/or plot trace attached."""
    observers: list[Any] = []
    trace = None
    if plot is not None:
        from swarmzoo.eval.plots import EpisodeTrace

        trace = EpisodeTrace()
        observers.append(trace)
    if rerun is not None:
        from swarmzoo.eval.rerun_log import RerunRecorder

        observers.append(RerunRecorder(rerun))
    rec = run_episode(
        policy,
        scenario,
        seed,
        record=observers,
        max_steps=max_steps,
        overrides=overrides,
        policy_factory=team_factory(checkpoint),
    )
    if trace is not None and plot is not None:
        from swarmzoo.eval import plots

        plots.plot_episode(trace, plot)
        plots.plot_coverage(
            trace, plot.with_name(plot.stem + "_coverage" + plot.suffix), trace.goal
        )
    return rec


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """Run the episodes of parsed ``args`` and return the JSON document."""
    seeds = list(range(args.seed_start, args.seed_start + args.seeds))
    ov = dict(getattr(args, "override_dict", None) or {})
    first: EpisodeRecord | None = None
    if args.rerun is not None or args.plot is not None:
        first = record_first(
            args.policy,
            args.scenario,
            seeds[0],
            args.rerun,
            args.plot,
            args.max_steps,
            ov,
            args.checkpoint,
        )
    rest = seeds[1:] if first is not None else seeds
    records = [first] if first is not None else []
    if rest:
        records += run_many(
            args.policy,
            args.scenario,
            rest,
            workers=args.workers,
            ray=args.ray,
            progress=not args.no_progress,
            max_steps=args.max_steps,
            overrides=ov,
            policy_factory=team_factory(args.checkpoint),
        )
    records.sort(key=lambda r: r.seed)
    return {
        "policy": args.policy,
        "scenario": args.scenario,
        "overrides": {k: (list(v) if isinstance(v, tuple) else v) for k, v in ov.items()},
        "seeds": {"start": args.seed_start, "count": args.seeds},
        "checkpoint": None if args.checkpoint is None else str(args.checkpoint),
        "aggregates": aggregate(records),
        "records": [r.to_dict() for r in records],
    }


def check_run_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Usage errors (exit 2) for the run options shared with ``swarmzoo-faultsweep``."""
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    if args.seed_start < 0:
        parser.error(f"--seed-start must be >= 0, got {args.seed_start}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if args.max_steps is not None and args.max_steps < 1:
        parser.error(f"--max-steps must be >= 1, got {args.max_steps}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_run_args(parser, args)
    register_exports(parser, args.rllib_policy)
    validate_names(parser, args.policy, args.scenario)
    args.override_dict = parse_overrides(parser, args.overrides)
    validate_scenario(parser, args.scenario, args.override_dict)
    for flag, path in (("--json", args.json), ("--rerun", args.rerun), ("--plot", args.plot)):
        validate_output(parser, flag, path)
    if args.checkpoint is not None:
        validate_checkpoint(parser, args.policy, args.checkpoint)
    try:
        doc = evaluate(args)
    except (RuntimeError, ImportError) as exc:  # e.g. no Ray cluster, a missing extra
        print(f"swarmzoo-eval: error: {exc}", file=sys.stderr)
        return 1
    print(
        format_summary(
            doc["aggregates"],
            f"{args.policy} on {args.scenario}, seeds {args.seed_start}.."
            f"{args.seed_start + args.seeds - 1} (95% intervals)",
        )
    )
    if args.json is not None:
        args.json.write_text(json.dumps(json_safe(doc), indent=1, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    for p in (args.rerun, args.plot):
        if p is not None:
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
