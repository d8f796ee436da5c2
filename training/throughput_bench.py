"""``swarmzoo-train-bench [--quick] [--json PATH]``: SB3 PPO training throughput, batched adapter
against `ParallelVecEnv`.

Both adapters train the same PPO (same hyperparameters, same worlds) on ``explore_20x30`` with
drones that crash, so rows die and worlds reset: `MaskedPPO` on `BatchedVecEnv` (the batched
core, `swarmzoo.envs.uav_swarm_v2.vector_env`) and plain PPO on `ParallelVecEnv` (one PettingZoo
env per world). The figure is live agent-steps per second of ``learn()`` wall time (simulation,
inference and the gradient updates), and the ratio of the two. The env benches (one-world env,
batched core and its peers, planners) are ``swarmzoo-bench``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

SCENARIO = "explore_20x30"
ADAPTERS = ("BatchedVecEnv + MaskedPPO", "ParallelVecEnv + PPO")


def run_train_bench(
    n_worlds: int = 32, timesteps: int = 24_576, scenario: str = SCENARIO, seed: int = 0
) -> dict[str, Any]:
    """SB3 PPO throughput through the batched adapter (`MaskedPPO` on `BatchedVecEnv`) and
    through `ParallelVecEnv` (plain PPO), same hyperparameters and worlds.

    Both train ``timesteps`` row-steps (``n_worlds`` worlds x ``n`` drones rows) of
    ``scenario`` with drones that crash (``collision_mode="crash"``), so rows die and worlds
    reset, and without the ground station (``station="none"``, as the trainers make their
    worlds: `ParallelVecEnv` shares one policy over parties of one space); ``live
    agent-steps/s`` counts the rows that were live when they acted, per second of ``learn()``
    wall time (simulation, inference and the gradient updates).
    """
    import torch
    from stable_baselines3 import PPO
    from swarmzoo.envs import uav_swarm_v2
    from swarmzoo.training.batched_vec import BatchedVecEnv
    from swarmzoo.training.masked_ppo import MaskedPPO
    from swarmzoo.training.vec_adapter import ParallelVecEnv

    torch.set_num_threads(1)
    hp = {
        "n_steps": 64,
        "batch_size": 1024,
        "n_epochs": 2,
        "learning_rate": 3e-4,
        "device": "cpu",
        "seed": seed,
        "verbose": 0,
    }
    kw: dict[str, Any] = {"max_steps": 600, "station": "none"}  # the learner flies drones only
    out: dict[str, Any] = {
        "n_worlds": n_worlds,
        "timesteps": timesteps,
        "scenario": scenario,
        "hyperparameters": {k: v for k, v in hp.items() if k != "verbose"},
    }
    makers = {
        ADAPTERS[0]: lambda: (
            BatchedVecEnv(uav_swarm_v2.vector_env(scenario, num_envs=n_worlds, **kw)),
            MaskedPPO,
        ),
        ADAPTERS[1]: lambda: (
            ParallelVecEnv([lambda: uav_swarm_v2.parallel_env(scenario, **kw)] * n_worlds),
            PPO,
        ),
    }
    for name, make in makers.items():
        env, algo = make()
        env.seed(10_000 + seed)
        live = [0]
        orig = env.step_wait

        def counted(orig=orig, env=env, live=live) -> Any:
            live[0] += int(np.count_nonzero(env.acted_mask))
            return orig()

        env.step_wait = counted
        model = algo("MlpPolicy", env, **hp)
        t0 = time.perf_counter()
        model.learn(timesteps)
        wall = time.perf_counter() - t0
        out[name] = {
            "rows": env.num_envs,
            "wall_s": wall,
            "row_steps": model.num_timesteps,
            "row_steps_per_s": model.num_timesteps / wall,
            "live_agent_steps_per_s": live[0] / wall,
            "live_fraction": live[0] / max(model.num_timesteps, 1),
        }
        env.close()
    a, b = out[ADAPTERS[0]], out[ADAPTERS[1]]
    out["ratio_live_agent_steps"] = a["live_agent_steps_per_s"] / b["live_agent_steps_per_s"]
    return out


def format_train_bench(r: dict[str, Any]) -> str:
    """A markdown table of `run_train_bench`'s results."""
    lines = [
        (
            f"PPO training throughput on {r['scenario']} ({r['n_worlds']} worlds, "
            f"{r['timesteps']:,} row-steps, hyperparameters {r['hyperparameters']}):"
        ),
        "",
        "| adapter | rows | wall s | row-steps/s | live agent-steps/s | live share |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name in ADAPTERS:
        m = r[name]
        lines.append(
            f"| {name} | {m['rows']} | {m['wall_s']:.1f} | {m['row_steps_per_s']:,.0f} "
            f"| {m['live_agent_steps_per_s']:,.0f} | {m['live_fraction']:.0%} |"
        )
    lines.append("")
    lines.append(f"Ratio of live agent-steps/s: {r['ratio_live_agent_steps']:.2f}x")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="swarmzoo-train-bench",
        description="SB3 PPO training throughput: BatchedVecEnv + MaskedPPO vs ParallelVecEnv.",
    )
    p.add_argument("--quick", action="store_true", help="4 worlds, 1,024 row-steps (smoke test)")
    p.add_argument("--json", type=Path, default=None, help="write the results to this file")
    args = p.parse_args(argv)
    kw: dict[str, Any] = {"n_worlds": 4, "timesteps": 1024} if args.quick else {}
    try:
        results = run_train_bench(**kw)
    except ImportError as exc:  # stable-baselines3 or torch missing
        print(
            f"swarmzoo-train-bench: {exc}; it needs the 'train' extra: "
            "pip install 'swarmzoo[train]'",
            file=sys.stderr,
        )
        return 1
    print(format_train_bench(results))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2, default=str) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
