"""Frames per second of BenchMARL MAPPO training on a swarmzoo task against VMAS
``navigation``; ``python -m swarmzoo.integrations.benchmarl_bench --frames N [--json PATH]``.

Both cases run in this process, one after the other, on one torch thread, with the same
experiment config (``integrations/benchmarl_conf/experiment.yaml``: its batch size, vectorised envs
and optimiser steps; no evaluation, no checkpoints), the same MAPPO and MLP configs and the
same episode length (VMAS navigation's ``max_steps``, given to the swarmzoo scenario too):

* swarmzoo: ``--scenario`` (default ``explore_20x30``, 6 drones) with ``comm_dim=8``, so the
  station talks and BenchMARL trains its ``gcs`` group beside the drones' ``uav``;
* VMAS ``navigation`` with as many agents (``--agents``, default 6).

A frame is one step of one world (all its agents); frames/s is the frames BenchMARL ran over
the wall time of ``Experiment.run()`` (collection and training), and the collection and
training seconds are BenchMARL's own timers (its CSV logger). Compare figures from one run.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from swarmzoo.integrations._deps import require

require("benchmarl", "benchmarl")

import torch
from benchmarl.algorithms import MappoConfig
from benchmarl.environments import VmasTask
from benchmarl.experiment import Experiment
from benchmarl.models.mlp import MlpConfig
from swarmzoo.integrations.benchmarl_train import config_path, experiment_config, swarmzoo_task


def _timer(folder: Path, name: str) -> float:
    """The sum of BenchMARL's ``timers/<name>`` scalar over the run (NaN if not logged)."""
    found = list(folder.rglob(f"scalars/timers_{name}.csv"))
    if not found:
        return float("nan")
    with found[0].open(encoding="utf-8") as f:
        return sum(float(row[1]) for row in csv.reader(f) if len(row) > 1)


def run_case(name: str, task: Any, frames: int, folder: Path, seed: int = 0) -> dict[str, Any]:
    """Train MAPPO on ``task`` for ``frames`` frames; its row of the table."""
    folder.mkdir(parents=True, exist_ok=True)
    mlp = MlpConfig.get_from_yaml(str(config_path("mlp")))
    exp = Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(str(config_path("mappo"))),
        model_config=mlp,
        critic_model_config=mlp,
        seed=seed,
        config=experiment_config(folder, frames),
    )
    t0 = time.perf_counter()
    exp.run()
    wall = time.perf_counter() - t0
    return {
        "case": name,
        "groups": {g: len(a) for g, a in exp.group_map.items()},
        "frames": int(exp.total_frames),
        "wall_s": wall,
        "frames_per_s": exp.total_frames / wall,
        "collection_s": _timer(folder, "collection_time"),
        "training_s": _timer(folder, "training_time"),
    }


def bench(
    frames: int, scenario: str = "explore_20x30", agents: int = 6, comm_dim: int = 8, seed: int = 0
) -> list[dict[str, Any]]:
    """The rows of both cases (module docstring)."""
    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
        raise ValueError(f"frames: must be an int >= 1, got {frames!r}")
    if isinstance(agents, bool) or not isinstance(agents, int) or agents < 1:
        raise ValueError(f"agents: must be an int >= 1, got {agents!r}")
    torch.set_num_threads(1)
    vmas = VmasTask.NAVIGATION.get_from_yaml()
    vmas.config["n_agents"] = agents
    horizon = int(vmas.config["max_steps"])
    sz = swarmzoo_task(scenario, comm_dim, {"n_agents": agents, "max_steps": horizon})
    rows = []
    with tempfile.TemporaryDirectory(prefix="benchmarl_bench_") as tmp:
        cases = ((f"swarmzoo {scenario} (comm_dim={comm_dim})", sz), ("vmas navigation", vmas))
        for i, (name, task) in enumerate(cases):
            rows.append(run_case(name, task, frames, Path(tmp) / str(i), seed))
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    head = ("case", "groups", "frames", "wall s", "frames/s", "collect s", "train s")
    body = [
        (
            r["case"],
            " ".join(f"{g}:{n}" for g, n in r["groups"].items()),
            str(r["frames"]),
            f"{r['wall_s']:.1f}",
            f"{r['frames_per_s']:.0f}",
            f"{r['collection_s']:.1f}",
            f"{r['training_s']:.1f}",
        )
        for r in rows
    ]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    lines = ("  ".join(c.ljust(w) for c, w in zip(line, widths)) for line in (head, *body))
    return "\n".join(line.rstrip() for line in lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m swarmzoo.integrations.benchmarl_bench", description=__doc__.splitlines()[0]
    )
    p.add_argument("--frames", type=int, default=20_000, help="frames per case (default 20000)")
    p.add_argument("--scenario", default="explore_20x30", help="swarmzoo scenario id")
    p.add_argument("--agents", type=int, default=6, help="agents of both cases (default 6)")
    p.add_argument("--comm-dim", type=int, default=8, help="swarmzoo comm floats (default 8)")
    p.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = p.parse_args(argv)
    try:
        rows = bench(args.frames, args.scenario, args.agents, args.comm_dim)
    except ValueError as exc:
        p.error(str(exc))
    print(format_table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps({"rows": rows}, indent=1) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
