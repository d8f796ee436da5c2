"""The run options the evaluation commands share: which seeds, how parties run, their budgets.

* ``--seed-base N --seed-salt HEX`` (`add_seed_options`, `secret_from_args`): the secret seeds of
  `swarmzoo.eval.secret_seeds` (both or neither). ``swarmzoo-eval`` without them plays the
  documented public seeds from ``--seed-start`` (development); ``swarmzoo-leaderboard`` without
  them draws a fresh base and salt, and publishes both after the run.
* ``--isolation process|inline``, ``--step-budget S``, ``--memory-limit MiB``
  (`add_isolation_options`, `limits_from_args`): each party's policy in its own process under
  these budgets (`swarmzoo.eval.party_process.Limits`), or all in this process (debugging).
  ``swarmzoo-leaderboard`` always isolates, so it takes only the seeds.
* `policy_factory_for`: a registry policy's factory, or a reference team's with the scenario's
  published target bound in; `episode_notes`: the faults and violations a run prints;
  `EXIT_VIOLATION`: the exit code of a run with a violation.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from swarmzoo.baselines.registry import team_factory
from swarmzoo.eval.metrics import EpisodeRecord
from swarmzoo.eval.party_process import DEFAULT_MEMORY_BYTES, DEFAULT_STEP_S, Limits
from swarmzoo.eval.runner import ISOLATIONS
from swarmzoo.eval.secret_seeds import SecretSeeds

#: The exit code when some episode is a violation (a success the judge refused); the commands
#: write their files first.
EXIT_VIOLATION = 3
#: ``--memory-limit`` default, in MiB (`swarmzoo.eval.party_process.DEFAULT_MEMORY_BYTES`).
DEFAULT_MEMORY_MIB = DEFAULT_MEMORY_BYTES >> 20
#: The least ``--memory-limit`` (`Limits` refuses less).
MIN_MEMORY_MIB = 256


def add_seed_options(p: argparse.ArgumentParser, default: str) -> None:
    """``--seed-base N --seed-salt HEX``: the secret seeds to run on (`secret_from_args`);
    ``default`` says what happens without them."""
    p.add_argument(
        "--seed-base",
        type=int,
        default=None,
        metavar="N",
        help=f"secret seed base, with --seed-salt {default}",
    )
    p.add_argument(
        "--seed-salt", default=None, metavar="HEX", help="secret seed salt (32+ hex digits)"
    )


def secret_from_args(
    parser: argparse.ArgumentParser, args: argparse.Namespace
) -> SecretSeeds | None:
    """The `SecretSeeds` of ``--seed-base`` and ``--seed-salt`` (None when neither is given);
    one without the other, or a bad value, is a usage error."""
    base, salt = getattr(args, "seed_base", None), getattr(args, "seed_salt", None)
    if base is None and salt is None:
        return None
    if base is None or salt is None:
        given, missing = (
            ("--seed-base", "--seed-salt") if salt is None else ("--seed-salt", "--seed-base")
        )
        parser.error(
            f"{given} needs {missing} too: the secret seeds are a base and a salt, both or neither"
        )
    try:
        return SecretSeeds(base, salt)
    except ValueError as exc:
        parser.error(f"--seed-base/--seed-salt: {exc}")


def add_isolation_options(p: argparse.ArgumentParser) -> None:
    """``--isolation``, ``--step-budget`` and ``--memory-limit`` (`limits_from_args`)."""
    p.add_argument(
        "--isolation",
        choices=ISOLATIONS,
        default="process",
        help="process: each party's policy in its own process (default); inline: all in this "
        "process (debugging; a policy's exception is raised)",
    )
    p.add_argument(
        "--step-budget",
        type=float,
        default=DEFAULT_STEP_S,
        metavar="S",
        help=f"isolated runs: wall-clock seconds a party may take per step (default "
        f"{DEFAULT_STEP_S:g}); a party over it fails its episode",
    )
    p.add_argument(
        "--memory-limit",
        type=int,
        default=DEFAULT_MEMORY_MIB,
        metavar="MiB",
        help=f"isolated runs: address-space limit of each party's process (default "
        f"{DEFAULT_MEMORY_MIB} MiB); a party over it fails its episode",
    )


def limits_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Limits:
    """The parties' `Limits` of ``--step-budget`` and ``--memory-limit`` (the reset keeps its
    default budget); a bad value is a usage error naming the option."""
    if not args.step_budget > 0:
        parser.error(f"--step-budget must be > 0 s, got {args.step_budget}")
    if args.memory_limit < MIN_MEMORY_MIB:
        parser.error(f"--memory-limit must be >= {MIN_MEMORY_MIB} MiB, got {args.memory_limit}")
    return Limits(step_s=float(args.step_budget), memory_bytes=int(args.memory_limit) << 20)


def policy_factory_for(policy: str, scenario: str, checkpoint: Path | None) -> Any:
    """The team factory of ``policy`` on ``scenario``: the registry's (with ``checkpoint``), or
    for a reference team the scenario's published target bound in (ValueError where it has
    none: `swarmzoo.eval.leaderboard_runs.team_factory_for`)."""
    from swarmzoo.eval.leaderboard_runs import team_factory_for

    return team_factory_for(policy, scenario) or team_factory(checkpoint)


def episode_notes(records: list[EpisodeRecord]) -> list[str]:
    """One line per episode a party cut short (its fault) or whose success the judge refused
    (its violation)."""
    lines = [f"  fault, seed {r.seed}: {r.fault}" for r in records if r.fault]
    return lines + [f"  violation, seed {r.seed}: {r.violation}" for r in records if r.violation]
