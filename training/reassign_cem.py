"""Train the reassignment scorer (`swarmzoo.baselines.reassign_scorer`) by the cross-entropy method.

Per mission kind (the YAML's ``reassign.cem.missions``: a training scenario for Explore and one
for Find Target), a diagonal Gaussian over the scorer's parameters starts at the teacher's
(all-zero weights, Explore scan threshold 0.85). Each generation draws ``population`` parameter
vectors (the first is the current mean), flies every one of them on the *same* ``seeds`` fresh
training seeds (common random numbers: the candidates are compared on identical layouts,
targets and faults, so the per-seed spread of mission times, far larger than the differences
between candidates, cancels out of the ranking), and refits the mean and spread to the
``elite`` lowest mean mission times (a failed episode counts ``penalty_s``). The result is the
last generation's mean.

Why a search beside PPO (`learned_reassign_ppo`): that chooser (50k decisions, 35 minutes)
gained on some Explore rows and not with a drone failing on the test seeds, because the mission
time's spread over seeds (about ±10 s) swamps the return of a single decision; the paired
comparisons of the cross-entropy method do not see that spread. On the random Find Target
neither gains: there a change of one decision reshuffles the whole search order, so even paired
differences spread by about 12 s.

Everything is drawn from the run seed (generation ``g`` of mission ``m`` uses
``[seed, m, g]``), episodes are independent and collected in order, so the same seed gives the
same parameters however many worker processes ran them.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import platform
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.reassign_scorer import MISSIONS, N_WEIGHTS, n_params, teacher_params
from swarmzoo.envs.seeding import draw_train_seed

#: Keys of the ``reassign.cem`` section.
CEM_KEYS = (
    "missions",
    "generations",
    "population",
    "elite",
    "seeds",
    "sigma",
    "sigma_threshold",
    "sigma_min",
    "penalty_s",
    "workers",
)


def episode_time(scenario: str, mission: str, params: list[float], seed: int, penalty_s: float):
    """Mission time of one episode of the ``learned_reassign`` team (`reassign_team`: the
    station's `ReassignStation` with the scorer ``params`` on ``mission``, the teacher's
    elsewhere; the scripted AMPs on the drones), flown by
    `swarmzoo.training.team_episode.run_team_episode` as the evaluation runner flies it;
    ``penalty_s`` if it fails."""
    from swarmzoo.baselines.learned_reassign import reassign_team
    from swarmzoo.baselines.reassign_scorer import ScoredChooser
    from swarmzoo.training.team_episode import run_team_episode

    team = reassign_team("learned_reassign", chooser=ScoredChooser({mission: params}))
    m = run_team_episode(team, scenario, int(seed)).metrics
    return float(m["time_s"]) if m["success"] else float(penalty_s)


def _evaluate(jobs: list[tuple], pool: ProcessPoolExecutor | None) -> list[float]:
    if pool is None:
        return [episode_time(*j) for j in jobs]
    return list(pool.map(episode_time, *zip(*jobs), chunksize=1))


def run_cem(
    seed: int,
    missions: dict[str, str],
    generations: int = 8,
    population: int = 10,
    elite: int = 3,
    seeds: int = 12,
    sigma: float = 1.0,
    sigma_threshold: float = 0.05,
    sigma_min: float = 0.05,
    penalty_s: float = 300.0,
    workers: int | None = None,
    on_generation: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[dict[str, np.ndarray], list[dict[str, Any]]]:
    """The cross-entropy search of the module docstring. Returns ``({mission: params}, log)``
    (one log entry per generation and mission: the mean's and the best candidate's mean
    mission time, the spread)."""
    unknown = sorted(set(missions) - set(MISSIONS))
    if unknown or not missions:
        raise ValueError(
            f"reassign_cem.cem.missions: give a scenario for any of {list(MISSIONS)}, got "
            f"{sorted(missions)}"
        )
    if not (population >= 2 and 1 <= elite <= population and seeds >= 1 and generations >= 0):
        raise ValueError(
            "reassign_cem.cem: need population >= 2, 1 <= elite <= population, seeds >= 1 and "
            f"generations >= 0 (got {population}, {elite}, {seeds}, {generations})"
        )
    workers = int(workers or min(2, os.cpu_count() or 1))
    spawn = mp.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=spawn) if workers > 1 else nullcontext() as pool:
        out: dict[str, np.ndarray] = {}
        log: list[dict[str, Any]] = []
        for mi, mission in enumerate(MISSIONS):
            if mission not in missions:
                continue
            scenario = missions[mission]
            mean = teacher_params(mission)
            std = np.full(n_params(mission), float(sigma))
            std[N_WEIGHTS:] = float(sigma_threshold)
            for g in range(int(generations)):
                t0 = time.time()
                rng = np.random.default_rng([int(seed), mi, g])
                ep_seeds = [draw_train_seed(rng) for _ in range(int(seeds))]
                cands = mean + std * rng.standard_normal((int(population), len(mean)))
                cands[0] = mean
                cands[:, N_WEIGHTS:] = np.clip(cands[:, N_WEIGHTS:], 0.0, 1.01)
                # the teacher on the same seeds (last row, logged only): the generation's yardstick
                cands = np.vstack([cands, teacher_params(mission)])
                jobs = [
                    (scenario, mission, [float(x) for x in c], s, float(penalty_s))
                    for c in cands
                    for s in ep_seeds
                ]
                times = np.asarray(_evaluate(jobs, pool)).reshape(len(cands), len(ep_seeds))
                fit, teacher_fit = times[:-1].mean(axis=1), float(times[-1].mean())
                cands = cands[:-1]
                order = np.argsort(fit, kind="stable")
                el = cands[order[: int(elite)]]
                mean = el.mean(axis=0)
                std = np.maximum(el.std(axis=0), float(sigma_min))
                entry = {
                    "mission": mission,
                    "scenario": scenario,
                    "generation": g,
                    "mean_candidate_time_s": float(fit[0]),
                    "best_time_s": float(fit[order[0]]),
                    "teacher_time_s": teacher_fit,
                    "population_time_s": float(fit.mean()),
                    "failures": int(np.sum(times[:-1] >= float(penalty_s))),
                    "params": [float(x) for x in mean],
                    "sigma": [float(x) for x in std],
                    "wall_s": round(time.time() - t0, 1),
                }
                log.append(entry)
                if on_generation is not None:
                    on_generation(entry)
            out[mission] = mean
        for mission in MISSIONS:
            out.setdefault(mission, teacher_params(mission))
        return out, log


def train(
    hp: dict[str, Any],
    seed: int,
    run_dir: Path,
    out: str | Path | None,
    command: str,
    versions: dict[str, str],
) -> tuple[dict[str, np.ndarray], Path, float, int]:
    """``swarmzoo-train reassign_cem``: `run_cem` with the section's ``cem`` settings; writes
    ``run_dir/generations.jsonl`` (one line per generation) and ``run_dir/final.json`` (the
    scorer checkpoint, `swarmzoo.baselines.reassign_scorer.save_scorer`), copied to ``out``.
    Returns ``(params, final path, wall seconds, episodes flown)``. The checkpoint holds no
    wall-clock time: the same command writes the same bytes (the timings are in the run
    directory's ``timings.json``)."""
    from swarmzoo.baselines.reassign_scorer import save_scorer

    cfg = dict(hp["cem"])
    unknown = sorted(set(cfg) - set(CEM_KEYS))
    if unknown:
        raise ValueError(f"reassign_cem.cem: unknown keys {unknown}; allowed {list(CEM_KEYS)}")
    t0 = time.perf_counter()
    lines = run_dir / "generations.jsonl"
    lines.write_text("")

    def on_generation(entry: dict[str, Any]) -> None:
        with lines.open("a") as f:
            f.write(json.dumps(entry) + "\n")

    params, log = run_cem(int(seed), on_generation=on_generation, **cfg)
    wall = time.perf_counter() - t0
    per_gen = int(cfg.get("population", 10)) + 1  # + the teacher's yardstick row
    episodes = sum(per_gen * int(cfg.get("seeds", 12)) for _ in log)
    for e in log:
        e.pop("wall_s", None)
    meta = {
        "command": command,
        "policy": "reassign_cem",
        "seed": int(seed),
        "episodes": episodes,
        "hyperparams": hp,
        "versions": versions,
        "generations": log,
    }
    final = run_dir / "final.json"
    save_scorer(final, params, meta)
    (run_dir / "timings.json").write_text(
        json.dumps(
            {
                "wall_time_s": round(wall, 1),
                "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            },
            indent=2,
        )
    )
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(final.read_bytes())
    return params, final, wall, episodes
