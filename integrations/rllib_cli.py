"""``swarmzoo-rllib``: train multi-agent PPO (one shared policy) on RLlib and export it.

    swarmzoo-rllib --scenario find_target_9x10 --iterations 20 --env-runners 2 --ray local \\
        --out runs/rllib/policy.npz [--json runs/rllib/history.json] [key=value ...]

``--ray auto`` joins a running Ray cluster, ``--ray HOST:6379`` (or ``ray://HOST:10001``) a
given one; ``--env-runners`` sampling actors then spread over its nodes. The exported ``.npz``
is a registry policy: `swarmzoo.integrations.rllib_policy.register_rllib_policy`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmzoo-rllib", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="find_target_9x10", help="scenario id or YAML path")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--env-runners", type=int, default=1, help="RLlib sampling actors")
    p.add_argument("--envs-per-runner", type=int, default=1)
    p.add_argument("--batch", type=int, default=4000, help="env steps per iteration")
    p.add_argument("--minibatch", type=int, default=500)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--ray",
        default="local",
        metavar="local|auto|ADDRESS",
        help="'local' (a light local Ray), 'auto' or a cluster address",
    )
    p.add_argument("--num-cpus", type=int, default=2, help="CPUs of a local Ray")
    p.add_argument("--out", type=Path, required=True, help="exported policy (.npz)")
    p.add_argument("--json", type=Path, help="write the per-iteration history here")
    p.add_argument("overrides", nargs="*", metavar="key=value", help="env overrides")
    return p


def main(argv: list[str] | None = None) -> int:
    from swarmzoo.envs.scenario_registry import parse_overrides
    from swarmzoo.integrations.rllib_train import RllibRun, train

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.out.suffix != ".npz":
        parser.error(f"--out must end in .npz, got {str(args.out)!r}")
    try:
        overrides = parse_overrides(args.overrides)
    except ValueError as e:
        parser.error(str(e))
    try:
        run = RllibRun(
            scenario=args.scenario,
            overrides=overrides,
            iterations=args.iterations,
            env_runners=args.env_runners,
            envs_per_runner=args.envs_per_runner,
            train_batch_size=args.batch,
            minibatch_size=args.minibatch,
            num_epochs=args.epochs,
            seed=args.seed,
        )
    except ValueError as e:
        parser.error(str(e))
    res = train(
        run,
        ray=args.ray,
        num_cpus=args.num_cpus,
        log=lambda row: print(json.dumps(row), flush=True),
    )
    try:
        path = res.export(args.out)
    finally:
        res.stop()
    summary = {"out": str(path), "env_steps_per_s": res.env_steps_per_s, "history": res.history}
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=1))
    print(
        f"exported {path}; {res.env_steps_per_s:.0f} env steps/s sampled "
        f"({run.env_runners} env runners)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
