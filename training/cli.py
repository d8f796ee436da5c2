"""``swarmzoo-train POLICY [--smoke] [--timesteps N] [--run-dir DIR] [--resume PATH] [--seed S]
[--out CHECKPOINT] [--hyperparams YAML]`` (POLICY: controller, reassign, reassign_cem,
mappo_explore, mappo_find_target).

Trains one learned policy with the hyperparameters of ``training/hyperparams.yaml`` (see
`swarmzoo.training.runs`) and prints where the run directory and checkpoint went. ``--smoke``
runs the trainer's smoke configuration (`swarmzoo.training.smoke`: well under a minute).
"""

from __future__ import annotations

import argparse
import shlex
import sys

from swarmzoo.training.runs import TRAINERS, cem_option_error, load_hyperparams, train


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmzoo-train", description=__doc__.split("\n\n")[1])
    p.add_argument("policy", choices=sorted(TRAINERS), help="which policy to train")
    p.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="steps to train (default: total_timesteps of the YAML section)",
    )
    p.add_argument("--run-dir", default=None, help="run directory (default runs/<policy>-...)")
    p.add_argument("--resume", default=None, help="checkpoint .zip to continue training from")
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.add_argument("--out", default=None, help="copy the final checkpoint here (+ .json)")
    p.add_argument("--hyperparams", default=None, help="alternative hyperparameter YAML")
    p.add_argument(
        "--bc-samples",
        type=int,
        default=None,
        help="imitation warm-start samples (the YAML's bc.samples; 0 skips the warm start)",
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help="a small run of the same machinery (well under a minute), to check the set-up",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    if args.timesteps is not None and args.timesteps < 1:
        build_parser().error(f"--timesteps must be >= 1, got {args.timesteps}")
    if args.bc_samples is not None and args.bc_samples < 0:
        build_parser().error(f"--bc-samples must be >= 0, got {args.bc_samples}")
    if load_hyperparams(args.policy, args.hyperparams)["algo"] == "cem":
        error = cem_option_error(args.policy, args.timesteps, args.resume, args.bc_samples)
        if error:
            build_parser().error(error)
    command = "swarmzoo-train " + shlex.join(argv)
    overrides = None
    if args.smoke:
        from swarmzoo.training.smoke import SMOKE

        overrides = SMOKE[args.policy]["overrides"]
        if args.timesteps is None:
            args.timesteps = SMOKE[args.policy]["timesteps"]
        print(f"swarmzoo-train {args.policy}: smoke configuration {overrides}", flush=True)
    if args.bc_samples is not None:
        bc = {"bc": None} if args.bc_samples == 0 else {"bc": {"samples": args.bc_samples}}
        overrides = {**(overrides or {}), **bc}
    result = train(
        args.policy,
        args.timesteps,
        args.run_dir,
        args.resume,
        args.seed,
        args.out,
        overrides=overrides,
        hyperparams_path=args.hyperparams,
        progress=not args.no_progress,
        command=command,
    )
    print(f"run directory: {result.run_dir}")
    print(
        f"final checkpoint: {result.final_path}" + (f" (copied to {args.out})" if args.out else "")
    )
    if isinstance(result.model, dict):  # the cross-entropy search: episodes, not steps
        print(f"flew {result.timesteps} episodes in {result.wall_time_s:.1f} s")
    else:
        print(
            f"trained {result.timesteps} steps in {result.wall_time_s:.1f} s (requested "
            f"{result.requested_timesteps}; PPO trains whole rollouts of n_steps x rows)"
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
