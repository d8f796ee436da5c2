"""Training runs: hyperparameters, a run directory per run, checkpoints, resume.

A run directory (default ``runs/<policy>-<YYYYmmdd-HHMMSS>-s<seed>/``) holds

* ``config.json``: the resolved hyperparameters, seed, timesteps, command and versions;
* ``tb/``: TensorBoard event files (SB3's logger, ``tensorboard`` format);
* ``progress.csv``: the same scalars as CSV (learning curves without TensorBoard);
* ``checkpoints/step_<N>.zip``: every ``checkpoint_every`` steps; ``final.zip`` at the end;
* ``bc.json``: the imitation warm start's losses, when the section has ``bc`` (the trainer's
  ``pretrain`` runs before PPO; its wall time is included in the reported wall time).

``--resume PATH`` loads a checkpoint (validated, see `swarmzoo.training.checkpoints`), attaches
a fresh env and continues counting steps (``reset_num_timesteps=False``). ``--out PATH`` copies
the final checkpoint there and writes ``PATH`` with ``.json`` suffix: the exact command,
timesteps, wall time, seed and hyperparameters (the provenance of a shipped checkpoint); a
trainer with ``SHIP_PROGRESS`` (MAPPO) also copies ``progress.csv`` there as
``<stem>_progress.csv``, its learning curve.

Seeding: the algorithm's ``seed`` is SB3's, which seeds Python's, NumPy's and torch's global
generators (SB3 has no other way to seed network initialisation and action sampling); the envs
get their seeds through ``VecEnv.seed`` and their own Generators.
"""

from __future__ import annotations

import copy
import importlib
import json
import platform
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from swarmzoo.training.checkpoints import algo_class, load_checkpoint, save_checkpoint

HYPERPARAMS_PATH = Path(__file__).resolve().parent / "hyperparams.yaml"
TRAINERS = {
    "controller": "swarmzoo.training.controller_env",
    "reassign": "swarmzoo.training.reassign_env",
    "reassign_cem": "swarmzoo.training.reassign_cem",
    "mappo_explore": "swarmzoo.training.mappo",
    "mappo_find_target": "swarmzoo.training.mappo",
}
_SECTIONS = ("algo", "total_timesteps", "checkpoint_every", "n_envs", "env", "ppo", "policy_kwargs")
_OPTIONAL = ("bc",)
#: Sections of a non-SB3 algorithm (the cross-entropy search of `swarmzoo.training.reassign_cem`).
_CEM_SECTIONS = ("algo", "cem")


def _merge(base: dict[str, Any], over: dict[str, Any], where: str) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if k not in out:
            raise ValueError(
                f"hyperparameter override {where}{k!r}: unknown key; allowed: {sorted(out)}"
            )
        if isinstance(v, dict) and isinstance(out[k], dict) and k != "net_arch":
            out[k] = _merge(out[k], v, f"{where}{k}.")
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_hyperparams(
    policy: str, path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The hyperparameters of ``policy`` from the YAML file, with ``overrides`` merged in."""
    if policy not in TRAINERS:
        raise ValueError(f"policy {policy!r} is not one of {sorted(TRAINERS)}")
    p = Path(path) if path is not None else HYPERPARAMS_PATH
    with open(p, encoding="utf-8") as f:
        table = yaml.safe_load(f)
    if not isinstance(table, dict) or policy not in table:
        raise ValueError(f"hyperparameter file {p}: no section {policy!r}")
    hp = table[policy]
    required, optional = (_CEM_SECTIONS, ()) if hp.get("algo") == "cem" else (_SECTIONS, _OPTIONAL)
    missing = [s for s in required if s not in hp]
    unknown = [s for s in hp if s not in required + optional]
    if missing or unknown:
        raise ValueError(
            f"hyperparameter file {p}, section {policy!r}: missing {missing}, "
            f"unknown {unknown}; sections are {list(required + optional)}"
        )
    return _merge(hp, overrides or {}, "") if overrides else copy.deepcopy(hp)


def make_run_dir(
    policy: str, seed: int, run_dir: str | Path | None = None, root: str | Path = "runs"
) -> Path:
    """Create (or reuse) the run directory and its ``checkpoints`` folder."""
    if run_dir is None:
        run_dir = Path(root) / f"{policy}-{time.strftime('%Y%m%d-%H%M%S')}-s{seed}"
    path = Path(run_dir)
    (path / "checkpoints").mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class TrainResult:
    """What `train` produced."""

    model: Any
    run_dir: Path
    final_path: Path
    wall_time_s: float
    timesteps: int  # the steps this run trained (PPO trains whole rollouts: >= the request)
    requested_timesteps: int


def _versions() -> dict[str, str]:
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
    }


def _callback(run_dir: Path, every: int, total: int, progress: bool):
    from stable_baselines3.common.callbacks import BaseCallback

    class RunCallback(BaseCallback):
        """Checkpoints every ``every`` steps and a tqdm progress bar."""

        def _on_training_start(self) -> None:
            self._next = (self.model.num_timesteps // every + 1) * every
            self._bar = None
            if progress:
                from tqdm import tqdm

                self._bar = tqdm(
                    total=total, unit="step", desc=run_dir.name, file=sys.stderr, mininterval=5.0
                )
            self._start = self.model.num_timesteps

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if self._bar is not None:
                self._bar.update(min(n - self._start, total) - self._bar.n)
            if n >= self._next:
                save_checkpoint(self.model, run_dir / "checkpoints" / f"step_{n}.zip")
                self._next = (n // every + 1) * every
            return True

        def _on_training_end(self) -> None:
            if self._bar is not None:
                self._bar.close()

    return RunCallback()


def train(
    policy: str,
    timesteps: int | None = None,
    run_dir: str | Path | None = None,
    resume: str | Path | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    hyperparams_path: str | Path | None = None,
    progress: bool = True,
    command: str | None = None,
) -> TrainResult:
    """Train ``policy`` (``controller`` or ``reassign``); see the module docstring."""
    from stable_baselines3.common.logger import CSVOutputFormat, Logger, TensorBoardOutputFormat

    hp = load_hyperparams(policy, hyperparams_path, overrides)
    if hp["algo"] == "cem":
        return _train_cem(policy, hp, timesteps, run_dir, resume, seed, out, overrides, command)
    steps = int(timesteps if timesteps is not None else hp["total_timesteps"])
    if steps < 0 or (steps == 0 and not hp.get("bc")):
        raise ValueError(f"timesteps must be >= 1 (0 only with a bc warm start), got {steps}")
    rdir = make_run_dir(policy, seed, run_dir)
    config = {
        "policy": policy,
        "seed": seed,
        "timesteps": steps,
        "resume": str(resume or ""),
        "command": command or "",
        "hyperparams": hp,
        "versions": _versions(),
    }
    (rdir / "config.json").write_text(json.dumps(config, indent=2))
    trainer = importlib.import_module(TRAINERS[policy])
    venv = trainer.make_vec_env(hp["env"], int(hp["n_envs"]), seed)
    if resume is not None:
        model = load_checkpoint(
            resume, hp["algo"], venv.observation_space, venv.action_space, env=venv
        )
    else:
        cls = algo_class(hp["algo"])
        policy_cls, policy_kwargs = "MlpPolicy", hp["policy_kwargs"]
        if hasattr(trainer, "policy_spec"):  # a trainer with its own policy class (mappo)
            policy_cls, policy_kwargs = trainer.policy_spec(venv, policy_kwargs)
        model = cls(
            policy_cls,
            venv,
            seed=seed,
            device="cpu",
            verbose=0,
            policy_kwargs=policy_kwargs,
            **hp["ppo"],
        )
    bc_stats = None
    if resume is None and hp.get("bc"):
        t_bc = time.perf_counter()
        bc_stats = trainer.pretrain(model, hp["env"], seed, **hp["bc"])
        bc_stats["wall_time_s"] = round(time.perf_counter() - t_bc, 1)
        (rdir / "bc.json").write_text(json.dumps(bc_stats, indent=2))
    model.set_logger(
        Logger(
            str(rdir),
            [
                CSVOutputFormat(str(rdir / "progress.csv")),
                TensorBoardOutputFormat(str(rdir / "tb")),
            ],
        )
    )
    t0 = time.perf_counter() - (bc_stats or {}).get("wall_time_s", 0.0)
    from stable_baselines3.common.callbacks import CallbackList

    callbacks = [_callback(rdir, int(hp["checkpoint_every"]), steps, progress)]
    if hasattr(trainer, "make_callbacks"):
        callbacks += trainer.make_callbacks(rdir)
    start = 0 if resume is None else int(model.num_timesteps)
    if steps > 0:  # 0: the imitation warm start alone (no PPO)
        model.learn(steps, callback=CallbackList(callbacks), reset_num_timesteps=resume is None)
    wall = time.perf_counter() - t0
    trained = int(model.num_timesteps) - start
    final = save_checkpoint(model, rdir / "final.zip")
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(final, out)
        meta = {
            "command": command or "",
            "policy": policy,
            "timesteps": steps,
            "trained_timesteps": trained,
            "total_timesteps": int(model.num_timesteps),
            "wall_time_s": round(wall, 1),
            "seed": seed,
            "resumed_from": str(resume or ""),
            "hyperparams": hp,
            "versions": _versions(),
            "machine": f"{platform.machine()}, {_cpu_count()} cores",
        }
        out.with_suffix(".json").write_text(json.dumps(meta, indent=2))
        if getattr(trainer, "SHIP_PROGRESS", False) and (rdir / "progress.csv").exists():
            # the learning curve travels with the checkpoint (swarmzoo.eval.learning_curve)
            shutil.copyfile(rdir / "progress.csv", progress_path(out))
    venv.close()
    return TrainResult(model, rdir, final, wall, trained, steps)


def cem_option_error(policy: str, timesteps: Any, resume: Any, bc_samples: Any) -> str | None:
    """Why ``--timesteps``/``--resume``/``--bc-samples`` do not apply to the cross-entropy search
    ``policy`` (``None`` when none of them was given): they are errors, never ignored."""
    given = [
        flag
        for flag, v in (
            ("--timesteps", timesteps),
            ("--resume", resume),
            ("--bc-samples", bc_samples),
        )
        if v is not None
    ]
    if not given:
        return None
    return (
        f"{policy} trains by the cross-entropy method: {', '.join(given)} does not apply "
        f"(set generations, population and seeds in the YAML's {policy}.cem)"
    )


def _train_cem(policy, hp, timesteps, run_dir, resume, seed, out, overrides, command):
    """The cross-entropy search (`swarmzoo.training.reassign_cem.train`)."""
    bc = True if "bc" in (overrides or {}) else None  # a warm start does not apply
    error = cem_option_error(policy, timesteps, resume, bc)
    if error:
        raise ValueError(error)
    rdir = make_run_dir(policy, seed, run_dir)
    config = {"policy": policy, "seed": seed, "command": command or "", "hyperparams": hp}
    (rdir / "config.json").write_text(json.dumps(config, indent=2))
    trainer = importlib.import_module(TRAINERS[policy])
    params, final, wall, episodes = trainer.train(hp, seed, rdir, out, command or "", _versions())
    return TrainResult(params, rdir, final, wall, episodes, episodes)


def progress_path(checkpoint: str | Path) -> Path:
    """Where a shipped checkpoint's learning curve (its run's ``progress.csv``) is copied."""
    checkpoint = Path(checkpoint)
    return checkpoint.with_name(checkpoint.stem + "_progress.csv")


def _cpu_count() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
