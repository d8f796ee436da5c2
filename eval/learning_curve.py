"""``python -m swarmzoo.eval.learning_curve``: the MAPPO learning curves against ``gmp_paper``.

Reads the learning curves shipped beside the ``mappo_e2e`` checkpoints
(``baselines/checkpoints/mappo_<mission>_progress.csv``: the ``mission/...`` columns that
`swarmzoo.training.mappo.make_callbacks` logs per rollout) and the committed leaderboard's
``gmp_paper`` rows, and draws, per mission, the training episodes' success rate and mean episode
time against agent steps, with ``gmp_paper``'s mission-time IQM on the same scenario as the
reference line. Training episodes end at the training step limit (the YAML's ``max_steps``
override), so a failing episode's time is that limit.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parents[1]
_CK = ROOT / "baselines" / "checkpoints"
#: The scenario each curve was trained on -> the curve shipped beside its checkpoint.
CURVES = {
    "explore_20x30": _CK / "mappo_explore_progress.csv",
    "find_target_20x20_random_target": _CK / "mappo_find_target_progress.csv",
}
LEADERBOARD = ROOT / "eval" / "results" / "leaderboard.json"
OUT = ROOT / "eval" / "results" / "mappo_learning_curve.png"
WINDOW = 5  # rollouts with finished episodes averaged per point


def read_curve(path: Path) -> list[dict[str, float]]:
    """Rows ``{steps, minutes, episodes, success, time_s, coverage, target_found,
    drones_lost}`` of the rollouts in which episodes finished (the others log no mission
    metrics)."""
    out = []
    with open(path, encoding="utf-8", newline="") as f:
        for r in csv.DictReader(f):
            try:
                n = float(r.get("mission/episodes") or 0)
            except ValueError:
                raise ValueError(
                    f"{path}: mission/episodes {r.get('mission/episodes')!r}"
                ) from None
            if n < 1:
                continue
            out.append(
                {
                    "steps": float(r["time/total_timesteps"]),
                    "minutes": float(r["time/time_elapsed"]) / 60.0,
                    "episodes": n,
                    "success": float(r["mission/success"]),
                    "time_s": float(r["mission/time_s"]),
                    "coverage": float(r["mission/coverage"]),
                    "target_found": float(r["mission/target_found"]),
                    "drones_lost": float(r["mission/drones_lost"]),
                }
            )
    if not out:
        raise ValueError(f"{path}: no rollout with finished episodes (not a mappo learning curve)")
    return out


def smooth(rows: list[dict[str, float]], key: str, window: int = WINDOW) -> list[float]:
    """Episode-weighted running mean of ``key`` over the last ``window`` logged rollouts."""
    vals = []
    for i in range(len(rows)):
        part = rows[max(0, i - window + 1) : i + 1]
        w = sum(p["episodes"] for p in part)
        vals.append(sum(p[key] * p["episodes"] for p in part) / w)
    return vals


def baseline_time(doc: dict[str, Any], scenario: str, policy: str = "gmp_paper") -> float:
    """``policy``'s mission-time IQM on ``scenario`` in a leaderboard JSON (NaN if absent)."""
    for r in doc.get("rows", []):
        if r.get("policy") == policy and r.get("scenario") == scenario and r.get("aggregates"):
            return float(r["aggregates"]["mission_time_s"]["iqm"]["estimate"])
    return math.nan


def plot_learning_curves(
    curves: dict[str, list[dict[str, float]]], baselines: dict[str, float], out: Path
) -> Path:
    """One column per scenario: success rate (top) and mean episode time and coverage (bottom)."""
    fig, axes = plt.subplots(2, len(curves), figsize=(5.5 * len(curves), 6.5), squeeze=False)
    for j, (scenario, rows) in enumerate(curves.items()):
        x = [r["steps"] / 1e6 for r in rows]
        top, bottom = axes[0][j], axes[1][j]
        top.plot(x, smooth(rows, "success"), color="tab:green", label="success rate")
        top.plot(x, smooth(rows, "coverage"), color="tab:purple", label="coverage")
        if scenario.startswith("find_target"):
            top.plot(x, smooth(rows, "target_found"), color="tab:orange", label="target found")
        top.set_ylim(-0.02, 1.02)
        top.set_title(f"mappo_e2e training episodes on\n{scenario}")
        top.legend(loc="lower right")
        bottom.plot(
            x,
            smooth(rows, "time_s"),
            color="tab:blue",
            label="mappo_e2e episode time (limit: fail)",
        )
        t = baselines.get(scenario, math.nan)
        if math.isfinite(t):
            bottom.axhline(
                t, color="tab:red", ls="--", label=f"gmp_paper mission time IQM {t:.0f} s"
            )
        bottom.set_xlabel(f"agent steps (millions; {rows[-1]['minutes']:.0f} min of training)")
        bottom.set_ylabel("s")
        bottom.set_ylim(bottom=0)
        bottom.legend(loc="lower left")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmzoo.eval.learning_curve", description=__doc__)
    p.add_argument("--out", type=Path, default=OUT, help=f"PNG to write (default {OUT.name})")
    p.add_argument("--leaderboard", type=Path, default=LEADERBOARD, help="leaderboard.json")
    args = p.parse_args(argv)
    try:
        curves = {s: read_curve(path) for s, path in CURVES.items()}
        doc = json.loads(args.leaderboard.read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError) as exc:
        print(f"learning_curve: error: {exc}", file=sys.stderr)
        return 1
    base = {s: baseline_time(doc, s) for s in curves}
    path = plot_learning_curves(curves, base, args.out)
    for s, rows in curves.items():
        last = rows[-WINDOW:]
        n = sum(r["episodes"] for r in last)
        succ = sum(r["success"] * r["episodes"] for r in last) / n
        print(
            f"{s}: {rows[-1]['steps'] / 1e6:.1f} M agent steps, {rows[-1]['minutes']:.1f} min; "
            f"last {len(last)} logged rollouts ({n:.0f} episodes): success {succ:.0%}, "
            f"coverage {sum(r['coverage'] * r['episodes'] for r in last) / n:.0%}, "
            f"target found {sum(r['target_found'] * r['episodes'] for r in last) / n:.0%}; "
            f"gmp_paper mission-time IQM {base[s]:.1f} s"
        )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
