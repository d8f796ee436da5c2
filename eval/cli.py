"""``swarmzoo-eval``: run a registered policy on a scenario over a range of seeds.

    swarmzoo-eval --policy gmp_paper --scenario explore_20x30 --seeds 20 [--seed-start 0]
                  [--seed-base N --seed-salt HEX] [--isolation process|inline]
                  [--step-budget S] [--memory-limit MiB]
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

Each party's policy runs in its own process by default (``--isolation process``,
`swarmzoo.eval.party_process`, with ``--step-budget`` and ``--memory-limit`` as its budgets); a
party that breaks them, raises or sends a malformed action fails its episode, and the reason is
printed per episode. ``--isolation inline`` runs them in this process (debugging; a policy's
exception is then raised). Seeds: the documented public ones from ``--seed-start`` (for
development, `swarmzoo.envs.seeding.DEV_SEEDS`), or with ``--seed-base`` and ``--seed-salt``
the secret seeds of `swarmzoo.eval.secret_seeds` (a leaderboard's, to replay its episodes). A
success faster than its lower bound is a violation: printed, and the exit code is 3.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from swarmzoo.baselines.registry import (
    BENCHMARL_PREFIX,
    CHECKPOINT_POLICIES,
    REFERENCE_POLICIES,
    list_policies,
    team_factory,
)
from swarmzoo.envs import list_scenarios
from swarmzoo.envs.scenario_registry import parse_overrides as scenario_overrides
from swarmzoo.envs.seeding import DEV_SEEDS, TEST_SEEDS
from swarmzoo.eval.formatting import fmt_iv, json_safe
from swarmzoo.eval.metrics import EpisodeRecord, aggregate
from swarmzoo.eval.run_options import (
    EXIT_VIOLATION,
    add_isolation_options,
    add_seed_options,
    episode_notes,
    limits_from_args,
    policy_factory_for,
    secret_from_args,
)
from swarmzoo.eval.runner import run_episode, run_many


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
    """Registered policy names (without the reference teams)."""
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
        default=DEV_SEEDS.start,
        help=f"first public seed (default {DEV_SEEDS.start}; development seeds are "
        f"{DEV_SEEDS.start}..{DEV_SEEDS.stop - 1}, the held-out test seeds "
        f"{TEST_SEEDS.start}..{TEST_SEEDS.stop - 1})",
    )
    add_seed_options(p, "(default: the public seeds from --seed-start)")
    add_isolation_options(p)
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

    policies = available_policies() + list(REFERENCE_POLICIES)
    if policy.startswith(BENCHMARL_PREFIX):
        if not Path(policy[len(BENCHMARL_PREFIX) :]).is_dir():
            parser.error(f"policy {policy!r}: no BenchMARL export folder at that path")
    elif policy not in policies:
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
    run: dict[str, Any] | None = None,
) -> EpisodeRecord:
    """Run ``seed`` with the rerun recorder and/or plot trace attached (``run``: the runner's
    ``isolation``, ``limits``, ``secret``; each party still in its own process when isolated)."""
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
        policy_factory=policy_factory_for(policy, scenario, checkpoint),
        **(run or {}),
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
    secret = getattr(args, "secret", None)
    if secret is not None:
        seeds = secret.episode_seeds(args.scenario, args.seeds)
        seed_doc = {"count": args.seeds, **secret.published()}
    else:
        seeds = list(range(args.seed_start, args.seed_start + args.seeds))
        seed_doc = {"start": args.seed_start, "count": args.seeds}
    run = {
        "isolation": getattr(args, "isolation", "inline"),
        "limits": getattr(args, "limits", None),
        "secret": secret,
    }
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
            run,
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
            policy_factory=policy_factory_for(args.policy, args.scenario, args.checkpoint),
            **run,
        )
    records.sort(key=lambda r: r.seed)
    return {
        "policy": args.policy,
        "scenario": args.scenario,
        "overrides": {k: (list(v) if isinstance(v, tuple) else v) for k, v in ov.items()},
        "seeds": seed_doc,
        "isolation": run["isolation"],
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
    args.secret = secret_from_args(parser, args)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_run_args(parser, args)
    register_exports(parser, args.rllib_policy)
    validate_names(parser, args.policy, args.scenario)
    args.override_dict = parse_overrides(parser, args.overrides)
    validate_scenario(parser, args.scenario, args.override_dict)
    args.limits = limits_from_args(parser, args)
    try:
        policy_factory_for(args.policy, args.scenario, None)  # a reference team needs a target
    except ValueError as exc:
        parser.error(str(exc))
    for flag, path in (("--json", args.json), ("--rerun", args.rerun), ("--plot", args.plot)):
        validate_output(parser, flag, path)
    if args.checkpoint is not None:
        validate_checkpoint(parser, args.policy, args.checkpoint)
    try:
        doc = evaluate(args)
    except (RuntimeError, ImportError) as exc:  # e.g. no Ray cluster, a missing extra
        print(f"swarmzoo-eval: error: {exc}", file=sys.stderr)
        return 1
    which = (
        f"seeds {args.seed_start}..{args.seed_start + args.seeds - 1}"
        if args.secret is None
        else f"{args.seeds} secret seeds of base {args.secret.base}"
    )
    print(
        format_summary(
            doc["aggregates"], f"{args.policy} on {args.scenario}, {which} (95% intervals)"
        )
    )
    records = [EpisodeRecord.from_dict(r) for r in doc["records"]]
    for line in episode_notes(records):
        print(line)
    if args.json is not None:
        args.json.write_text(json.dumps(json_safe(doc), indent=1, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    for p in (args.rerun, args.plot):
        if p is not None:
            print(f"wrote {p}")
    refused = [r.seed for r in records if r.violation]
    if refused:
        print(
            f"swarmzoo-eval: {args.policy} on {args.scenario}: violations on seeds "
            f"{', '.join(map(str, refused))} (listed above): the judge refused their success",
            file=sys.stderr,
        )
        return EXIT_VIOLATION
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
