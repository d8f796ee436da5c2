"""Train an end-to-end swarmzoo team with BenchMARL (MAPPO or IPPO) and export it for the
evaluation runner.

    python -m swarmzoo.integrations.benchmarl_train --algorithm mappo \\
        --scenario ladder_1_find_6x6 --frames 200000 --comm-dim 8 --out runs/mappo [key=value ...]

(trailing ``key=value`` pairs are env overrides, values read as YAML: ``max_steps=300``).
`train_benchmarl` builds ``SwarmzooTask.<SCENARIO>.get_task(config={"comm_dim": ..., **env})``
(`swarmzoo.integrations.benchmarl_task`: the drones' group ``uav``, and the station's ``gcs``
when ``comm_dim > 0``), runs BenchMARL's ``Experiment`` for ``frames`` frames with the configs
shipped in ``integrations/benchmarl_conf/`` (BenchMARL's own defaults, sized for a CPU:
``experiment.yaml``, ``mappo.yaml``, ``ippo.yaml``, ``mlp.yaml``, each read with its config
class's ``get_from_yaml(path)``), and writes to ``out``:

* ``actor_uav.pt`` (and ``actor_gcs.pt``): the actors, read in plain torch by
  `swarmzoo.baselines.benchmarl_actor` (`swarmzoo.integrations.benchmarl_export`); the run
  fails unless their deterministic actions equal BenchMARL's own to `EXPORT_TOLERANCE`;
* ``card.json``: algorithm, scenario, comm_dim, env overrides, frames (requested and run),
  wall time, git commit, seed, each group's agents and observation/action sizes, library
  versions and the export check;
* ``progress.csv``: the learning curve (`swarmzoo.integrations.benchmarl_export.ProgressLog`);
* ``benchmarl/``: BenchMARL's own experiment folder (its CSV logger's scalars).

The export is then the policy ``benchmarl:<out>``
(`swarmzoo.baselines.benchmarl_actor.benchmarl_policy_name`) of
``swarmzoo.eval.runner.run_episode``.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.resources
import json
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from swarmzoo.integrations._deps import require

require("benchmarl", "benchmarl")

from benchmarl.algorithms import IppoConfig, MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig
from swarmzoo.baselines.benchmarl_actor import CARD
from swarmzoo.integrations.benchmarl_export import ProgressLog, export_actors, export_error
from swarmzoo.integrations.benchmarl_task import SwarmzooTask

#: The algorithms and their config classes (YAML: ``integrations/benchmarl_conf/<name>.yaml``).
ALGORITHMS = {"mappo": MappoConfig, "ippo": IppoConfig}
#: The largest |exported - BenchMARL| deterministic action component an export may have.
EXPORT_TOLERANCE = 1e-5
PROGRESS = "progress.csv"
_ROOT = Path(__file__).resolve().parents[1]


def config_path(name: str) -> Path:
    """The shipped BenchMARL YAML ``name`` (``experiment``, ``mappo``, ``ippo``, ``mlp``)."""
    path = Path(str(importlib.resources.files("swarmzoo.integrations") / "benchmarl_conf"))
    path = path / f"{name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"BenchMARL config not found: {path}")
    return path


def experiment_config(
    out: Path, frames: int, overrides: dict[str, Any] | None = None
) -> ExperimentConfig:
    """``experiment.yaml`` with ``overrides`` (ExperimentConfig fields), ``frames`` frames
    (``max_n_frames``) and BenchMARL's folder ``out/benchmarl`` (created)."""
    cfg = ExperimentConfig.get_from_yaml(str(config_path("experiment")))
    known = {f.name for f in fields(ExperimentConfig)}
    for key, value in (overrides or {}).items():
        if key not in known:
            raise ValueError(f"experiment: {key!r} is not an ExperimentConfig field")
        setattr(cfg, key, value)
    cfg.max_n_frames, cfg.max_n_iters = int(frames), None
    (out / "benchmarl").mkdir(parents=True, exist_ok=True)
    cfg.save_folder = str(out / "benchmarl")
    return cfg


def swarmzoo_task(scenario: str, comm_dim: int, env_config: dict[str, Any] | None = None):
    """``SwarmzooTask.<SCENARIO>`` with ``comm_dim`` and the env overrides ``env_config``."""
    member = scenario.upper() if isinstance(scenario, str) else ""
    if member not in SwarmzooTask.__members__:
        import difflib

        ids = sorted(m.lower() for m in SwarmzooTask.__members__)
        close = difflib.get_close_matches(str(scenario), ids, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown scenario {scenario!r}{hint}; valid: {', '.join(ids)}")
    env = dict(env_config or {})
    if "comm_dim" in env and env["comm_dim"] != comm_dim:
        raise ValueError(f"env_config sets comm_dim={env['comm_dim']!r}; pass it as comm_dim")
    if "scenario" in env:
        raise ValueError("env_config: 'scenario' is chosen by the scenario argument")
    return SwarmzooTask[member].get_task(config={**env, "comm_dim": comm_dim})


def make_experiment(
    algorithm: str,
    scenario: str,
    frames: int,
    comm_dim: int,
    out: Path,
    seed: int = 0,
    env_config: dict[str, Any] | None = None,
    experiment: dict[str, Any] | None = None,
    callbacks: Sequence[Any] = (),
) -> Experiment:
    """The BenchMARL ``Experiment`` `train_benchmarl` runs (arguments as its own)."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; valid: {', '.join(ALGORITHMS)}")
    for name, v, low in (("frames", frames, 1), ("comm_dim", comm_dim, 0), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise ValueError(f"{name}: must be an int >= {low}, got {v!r}")
    task = swarmzoo_task(scenario, comm_dim, env_config)
    task.get_env_fun(1, True, seed, "cpu")  # a bad env override fails here, naming the field
    mlp = MlpConfig.get_from_yaml(str(config_path("mlp")))
    return Experiment(
        task=task,
        algorithm_config=ALGORITHMS[algorithm].get_from_yaml(str(config_path(algorithm))),
        model_config=mlp,
        critic_model_config=mlp,
        seed=seed,
        config=experiment_config(Path(out), frames, experiment),
        callbacks=list(callbacks),
    )


def git_commit() -> str:
    """``git rev-parse HEAD`` of the source tree, or ``"unknown"``."""
    try:
        r = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=_ROOT,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    head = r.stdout.strip()
    return head if r.returncode == 0 and len(head) == 40 else "unknown"


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


@dataclass
class TrainedRun:
    """A finished `train_experiment`: the experiment (its policy still usable) and the card."""

    experiment: Experiment
    card: dict[str, Any]
    out: Path


def train_experiment(
    algorithm: str,
    scenario: str,
    frames: int,
    comm_dim: int,
    out: str | Path,
    seed: int = 0,
    env_config: dict[str, Any] | None = None,
    experiment: dict[str, Any] | None = None,
) -> TrainedRun:
    """Train ``algorithm`` (``"mappo"`` / ``"ippo"``) on ``scenario`` for ``frames`` frames with
    ``comm_dim`` comm floats per party, write the export into ``out`` (module docstring) and
    return the experiment beside its card. ``env_config``: env overrides; ``experiment``:
    ExperimentConfig fields over ``experiment.yaml``. Unknown names raise ValueError naming
    them."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out: {out} exists and is not a folder")
    progress = ProgressLog(out / PROGRESS)
    exp = make_experiment(
        algorithm, scenario, frames, comm_dim, out, seed, env_config, experiment, [progress]
    )
    t0 = time.perf_counter()
    exp.run()
    wall = time.perf_counter() - t0
    paths = export_actors(exp, out)
    errors = export_error(exp, paths)
    bad = {g: e for g, e in errors.items() if not e <= EXPORT_TOLERANCE}
    if bad:
        raise RuntimeError(
            f"exported actors differ from BenchMARL's deterministic policy by {bad} "
            f"(tolerance {EXPORT_TOLERANCE}): {sorted(paths.values())}"
        )
    groups = {
        g: {
            "agents": list(agents),
            "obs_dim": int(exp.observation_spec[g, "observation"].shape[-1]),
            "act_dim": int(exp.action_spec[g, "action"].shape[-1]),
            "file": paths[g].name,
        }
        for g, agents in exp.group_map.items()
    }
    card = {
        "algorithm": algorithm,
        "scenario": scenario,
        "comm_dim": comm_dim,
        "env_config": dict(env_config or {}),
        "frames_requested": frames,
        "frames": int(exp.total_frames),
        "iterations": int(exp.n_iters_performed),
        "wall_s": round(wall, 3),
        "git_commit": git_commit(),
        "seed": seed,
        "groups": groups,
        "experiment_overrides": dict(experiment or {}),
        "export_max_abs_error": errors,
        "benchmarl_folder": str(Path(exp.folder_name).resolve().relative_to(out.resolve())),
        "progress": PROGRESS,
        "versions": {d: _version(d) for d in ("benchmarl", "torchrl", "tensordict", "torch")},
    }
    (out / CARD).write_text(json.dumps(card, indent=1) + "\n", encoding="utf-8")
    return TrainedRun(exp, card, out)


def train_benchmarl(*args: Any, **kwargs: Any) -> dict[str, Any]:
    """`train_experiment` (same arguments), returning only the card."""
    return train_experiment(*args, **kwargs).card


def _overrides(parser: argparse.ArgumentParser, pairs: list[str]) -> dict[str, Any]:
    import yaml

    out = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.isidentifier():
            parser.error(f"env override: expected key=value, got {pair!r}")
        out[key] = yaml.safe_load(text)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m swarmzoo.integrations.benchmarl_train",
        description="Train MAPPO or IPPO with BenchMARL on a swarmzoo scenario and export it.",
    )
    p.add_argument("--algorithm", required=True, choices=sorted(ALGORITHMS))
    p.add_argument("--scenario", required=True, help="registered scenario id")
    p.add_argument("--frames", type=int, required=True, help="frames to train (max_n_frames)")
    p.add_argument("--comm-dim", type=int, default=0, help="comm floats per party (default 0)")
    p.add_argument("--out", type=Path, required=True, help="export folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    p.add_argument("overrides", nargs="*", metavar="key=value", help="env overrides")
    args = p.parse_args(argv)
    if args.threads is not None:
        if args.threads < 1:
            p.error(f"--threads must be >= 1, got {args.threads}")
        import torch

        torch.set_num_threads(args.threads)
    env = _overrides(p, args.overrides)
    try:
        card = train_benchmarl(
            args.algorithm, args.scenario, args.frames, args.comm_dim, args.out, args.seed, env
        )
    except (ValueError, FileNotFoundError) as exc:
        p.error(str(exc))
    print(
        f"trained {card['algorithm']} on {card['scenario']}: {card['frames']} frames in "
        f"{card['wall_s']:.1f} s; export in {args.out} (policy benchmarl:{args.out.resolve()})"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
