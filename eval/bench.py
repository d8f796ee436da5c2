"""``swarmzoo-bench``: the env throughput bench and, with ``--planners``, the GMP planner bench.

    swarmzoo-bench [--planners] [--quick] [--json PATH]
    swarmzoo-bench --vector [--peers] [--quick] [--json PATH]
    swarmzoo-bench --isolation [--quick] [--json PATH]

The benches live in `swarmzoo.eval.bench_env` (``run_env_bench`` / ``format_env_bench``) and
`swarmzoo.eval.bench_planners` (``run_planner_bench`` / ``format_planner_bench``) and
`swarmzoo.eval.bench_vector` (the batched core; ``--peers`` adds MPE2 and VMAS) and
`swarmzoo.eval.bench_isolation` (what running every party in its own process costs); they are
imported only when run, so a missing one is reported clearly instead of breaking the command.
The SB3 training throughput bench is a command of its own, ``swarmzoo-train-bench``
(`swarmzoo.training.throughput_bench`), since evaluation does not import training.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _load(module: str, *names: str) -> tuple[Callable[..., Any], ...]:
    """The named functions of ``module``; a clear error when the bench is not there."""
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise RuntimeError(f"{module} is not available ({exc}); that bench cannot run") from exc
    missing = [n for n in names if not hasattr(mod, n)]
    if missing:
        raise RuntimeError(f"{module} has no {', '.join(missing)}; that bench cannot run")
    return tuple(getattr(mod, n) for n in names)


#: What ``--train`` says: the training bench is a command of its own.
TRAIN_MOVED = (
    "--train: the SB3 training throughput bench is its own command: swarmzoo-train-bench "
    "[--quick] [--json PATH]"
)


def run(
    planners: bool, quick: bool, vector: bool = False, peers: bool = False, isolation: bool = False
) -> tuple[dict[str, Any], list[str]]:
    """Run the selected benches; returns (results, text blocks)."""
    results: dict[str, Any] = {}
    texts: list[str] = []
    if isolation:
        run_i, fmt_i = _load(
            "swarmzoo.eval.bench_isolation", "run_isolation_bench", "format_isolation_bench"
        )
        i_kw: dict[str, Any] = {"scenario": "find_target_9x10", "seeds": (0,)} if quick else {}
        results["isolation"] = run_i(**i_kw)
        texts.append(fmt_i(results["isolation"]))
        return results, texts
    if vector:
        run_v, fmt_v = _load(
            "swarmzoo.eval.bench_vector", "run_vector_bench", "format_vector_bench"
        )
        v_kw: dict[str, Any] = (
            {"sizes": (1, 16), "seconds": 0.3, "rounds": 1, "swarm": False} if quick else {}
        )
        results["vector"] = run_v(peers=peers, **v_kw)
        texts.append(fmt_v(results["vector"]))
        return results, texts
    run_env, fmt_env = _load("swarmzoo.eval.bench_env", "run_env_bench", "format_env_bench")
    env_kw: dict[str, Any] = {"seconds_per_case": 0.5, "sizes": (6, 64)} if quick else {}
    results["env"] = run_env(**env_kw)
    texts.append(fmt_env(results["env"]))
    if planners:
        run_pl, fmt_pl = _load(
            "swarmzoo.eval.bench_planners", "run_planner_bench", "format_planner_bench"
        )
        pl_kw: dict[str, Any] = {"repeats_small": 3, "repeats_large": 1} if quick else {}
        results["planners"] = run_pl(**pl_kw)
        texts.append(fmt_pl(results["planners"]))
    return results, texts


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="swarmzoo-bench", description="Env throughput bench (and the planner bench)."
    )
    p.add_argument("--planners", action="store_true", help="also run the GMP planner bench")
    p.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    p.add_argument(
        "--vector",
        action="store_true",
        help="bench the batched core (vector_env) instead of the one-world env",
    )
    p.add_argument(
        "--peers",
        action="store_true",
        help="with --vector: also MPE2 simple_spread and VMAS navigation",
    )
    p.add_argument(
        "--isolation",
        action="store_true",
        help="what running every party in its own process costs (gmp_paper on explore_20x30)",
    )
    p.add_argument(
        "--train",
        action="store_true",
        help="moved: the SB3 PPO throughput bench is `swarmzoo-train-bench`",
    )
    p.add_argument("--json", type=Path, default=None, help="write the results to this file")
    args = p.parse_args(argv)
    if args.train:
        p.error(TRAIN_MOVED)
    if args.peers and not args.vector:
        p.error("--peers needs --vector")
    try:
        results, texts = run(args.planners, args.quick, args.vector, args.peers, args.isolation)
    except RuntimeError as exc:
        print(f"swarmzoo-bench: {exc}", file=sys.stderr)
        return 1
    print("\n\n".join(texts))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2, default=str) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
