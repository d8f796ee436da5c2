"""Figures written to files (matplotlib, Agg backend): episode map, coverage over time, leaderboard.

* `plot_episode`: a figure like the paper's Fig. 4: the GMP's sampled points coloured by their
  k-means (Voronoi) label, the mission points as X, the takeoff points as triangles, the
  obstacles, the target, and each drone's flown trajectory in its own colour. Data come from an
  `EpisodeTrace` (an observer for `swarmzoo.eval.runner.run_episode`) that keeps the policy's
  ``debug_state()`` and the env's privileged ``snapshot()`` at the end of the episode.
* `plot_coverage`: team coverage against simulated time for one or more traces.
* `plot_leaderboard`: one panel per scenario, a bar per policy: its success rate with its Wilson
  interval, labelled with successes / episodes and the mission-time IQM.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle
from swarmzoo.envs.events import events_of
from swarmzoo.eval.metrics import EpisodeRecord


@dataclass
class EpisodeTrace:
    """Observer that keeps what the figures need (coverage per step, final state, plan)."""

    times: list[float] = field(default_factory=list)
    coverage: list[float] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    plan: dict[str, Any] = field(default_factory=dict)
    snapshot: dict[str, Any] = field(default_factory=dict)
    record: EpisodeRecord | None = None
    label: str = ""
    goal: float | None = None  # the Explore coverage goal (None on Find Target)

    def on_reset(self, env: Any, policy: Any) -> None:
        self.times, self.coverage, self.events = [0.0], [0.0], []
        self.snapshot = env.unwrapped.snapshot()
        self.plan = _debug_state(policy)
        brief = env.unwrapped.brief
        self.goal = float(brief.coverage_goal) if brief.mission == "explore" else None

    def on_step(self, env: Any, policy: Any, infos: dict[str, Any]) -> None:
        if not infos:
            return
        m = env.unwrapped.episode_metrics()  # an observer (judge side), not a policy
        t = float(m["time_s"])
        self.times.append(t)
        self.coverage.append(float(m["coverage"]))
        for agent, info in infos.items():
            for ev in events_of(info):
                self.events.append((t, f"{agent}: {ev}"))

    def on_end(self, env: Any, policy: Any, record: EpisodeRecord) -> None:
        self.snapshot = env.unwrapped.snapshot()
        final = _debug_state(policy)
        if final:
            self.plan = final
        self.record = record
        if not self.label:
            self.label = f"{record.policy} seed {record.seed}"


def _debug_state(policy: Any) -> dict[str, Any]:
    fn = getattr(policy, "debug_state", None)
    if fn is None:
        return {}
    try:
        return dict(fn() or {})
    except Exception:  # noqa: BLE001 - a debugging hook must never break an evaluation
        return {}


def voronoi_cells(points: np.ndarray, zone_size: tuple[float, float]) -> list[np.ndarray]:
    """Voronoi cell of each point clipped to the zone ``[0, W] x [0, H]`` (closed polygons).

    Mirroring the points across the four zone edges makes every original cell bounded and
    exactly the clipped cell (the edges are the bisectors with the mirror images).
    """
    from scipy.spatial import QhullError, Voronoi

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    w, h = float(zone_size[0]), float(zone_size[1])
    if len(pts) == 0:
        return []
    if len(pts) == 1:
        return [np.array([[0, 0], [w, 0], [w, h], [0, h], [0, 0]], dtype=np.float64)]
    mirrors = [
        pts * [-1, 1],
        pts * [1, -1],
        np.column_stack([2 * w - pts[:, 0], pts[:, 1]]),
        np.column_stack([pts[:, 0], 2 * h - pts[:, 1]]),
    ]
    try:
        vor = Voronoi(np.vstack([pts, *mirrors]))
    except QhullError:
        return []
    cells = []
    for i in range(len(pts)):
        region = vor.regions[vor.point_region[i]]
        if not region or -1 in region:
            cells.append(np.zeros((0, 2)))
            continue
        poly = np.clip(vor.vertices[region], [0.0, 0.0], [w, h])
        cells.append(np.vstack([poly, poly[:1]]))
    return cells


def drone_colors(n: int) -> list[tuple[float, float, float, float]]:
    """One distinct colour per drone (tab10, then tab20, then a hue wheel)."""
    if n <= 10:
        cmap = plt.get_cmap("tab10")
        return [cmap(i) for i in range(n)]
    if n <= 20:
        cmap = plt.get_cmap("tab20")
        return [cmap(i) for i in range(n)]
    cmap = plt.get_cmap("hsv")
    return [cmap(i / n) for i in range(n)]


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def draw_episode(ax: Any, trace: EpisodeTrace) -> None:
    """Draw the Fig. 4-style map of one episode on ``ax``."""
    snap, plan = trace.snapshot, trace.plan
    if not snap:
        raise ValueError("draw_episode: the trace has no snapshot (was the episode run?)")
    w, h = snap["zone_size"]
    ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, lw=1.5, color="black"))
    samples = np.asarray(plan.get("samples", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    labels = np.asarray(plan.get("labels", np.zeros(0)), dtype=int).ravel()
    if len(samples) and len(labels) == len(samples):
        ax.scatter(
            samples[:, 0],
            samples[:, 1],
            c=labels % 20,
            cmap="tab20",
            s=4,
            alpha=0.6,
            linewidths=0,
            label="sampled points (k-means label)",
        )
    mp_all = np.asarray(plan.get("mission_points", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    for cell in voronoi_cells(mp_all, (w, h)):
        if len(cell):
            ax.plot(cell[:, 0], cell[:, 1], color="lightgray", lw=0.8, zorder=1)
    for x, y, r in np.asarray(snap["obstacles"], dtype=float).reshape(-1, 3):
        ax.add_patch(Circle((x, y), r, color="dimgray", zorder=3))
    colors = drone_colors(len(snap["agents"]))
    mp = np.asarray(plan.get("mission_points", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    routes = plan.get("routes") or []
    if len(mp):
        owner = np.full(len(mp), -1)
        for i, r in enumerate(routes[: len(colors)]):
            owner[np.asarray(r, dtype=int)] = i
        for i in range(-1, len(colors)):
            sel = owner == i
            if sel.any():
                c = "black" if i < 0 else colors[i]
                ax.scatter(
                    mp[sel, 0], mp[sel, 1], marker="x", s=60, color=c, zorder=5, linewidths=2
                )
    for i, traj in enumerate(snap["trajectories"]):
        traj = np.asarray(traj, dtype=float).reshape(-1, 2)
        if len(traj) > 1:
            ax.plot(
                traj[:, 0], traj[:, 1], color=colors[i], lw=1.4, zorder=4, label=snap["agents"][i]
            )
    tk = np.asarray(snap["takeoff_points"], dtype=float).reshape(-1, 2)
    ax.scatter(
        tk[:, 0], tk[:, 1], marker="^", s=80, c=colors[: len(tk)], edgecolors="black", zorder=6
    )
    target = snap.get("target")
    if target is not None:
        ax.scatter(
            [target[0]],
            [target[1]],
            marker="*",
            s=220,
            color="gold",
            edgecolors="black",
            zorder=7,
            label="target",
        )
    ax.set_xlim(-0.5, w + 0.5)
    ax.set_ylim(-0.5, h + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    rec = trace.record
    if rec is not None:
        t = "n/a" if math.isnan(rec.mission_time_s) else f"{rec.mission_time_s:.1f} s"
        ax.set_title(
            f"{rec.scenario} — {rec.policy}, seed {rec.seed}: "
            f"{'success' if rec.success else 'failed'}, mission time {t}, "
            f"coverage {rec.coverage:.0%}",
            fontsize=9,
        )


def plot_episode(trace: EpisodeTrace, path: str | Path) -> Path:
    """Write the Fig. 4-style map of one episode to ``path`` (PNG/SVG/PDF by suffix)."""
    w, h = trace.snapshot.get("zone_size", (10.0, 10.0))
    scale = 7.0 / max(w, h)
    fig, ax = plt.subplots(figsize=(max(4.0, w * scale + 2.5), max(4.0, h * scale + 0.8)))
    draw_episode(ax, trace)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, markerscale=1.5)
    return _save(fig, path)


def plot_coverage(
    traces: EpisodeTrace | Sequence[EpisodeTrace], path: str | Path, goal: float | None = None
) -> Path:
    """Write team coverage against simulated time (one line per trace) to ``path``."""
    if isinstance(traces, EpisodeTrace):
        traces = [traces]
    if not traces:
        raise ValueError("plot_coverage: no traces")
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for tr in traces:
        ax.plot(tr.times, np.asarray(tr.coverage) * 100.0, lw=1.5, label=tr.label or None)
    if goal is not None:
        ax.axhline(goal * 100.0, color="gray", ls="--", lw=1, label=f"goal {goal:.0%}")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("coverage of free area (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    if any(tr.label for tr in traces) or goal is not None:
        ax.legend(fontsize=7)
    return _save(fig, path)


def _success_bar(row: dict[str, Any] | None) -> tuple[float, float, float, str]:
    """(rate, lo, hi, label) of one leaderboard row: ``"k/n · IQM s"``, ``"0/n fail"``,
    ``"error"`` or ``"not run"`` (the last two draw no bar)."""
    if row is None:
        return 0.0, 0.0, 0.0, "not run"
    if not row.get("aggregates"):
        return 0.0, 0.0, 0.0, "error"
    s = row["aggregates"]["success"]
    n = int(s.get("n") or 0)
    if not n or s.get("estimate") is None:
        return 0.0, 0.0, 0.0, "no episode"
    rate = float(s["estimate"])
    k = round(rate * n)
    lo = float(s["lo"]) if s.get("lo") is not None else rate
    hi = float(s["hi"]) if s.get("hi") is not None else rate
    if k == 0:
        return 0.0, lo, hi, f"0/{n} fail"
    t = ((row["aggregates"].get("mission_time_s") or {}).get("iqm") or {}).get("estimate")
    return rate, lo, hi, f"{k}/{n}" + ("" if t is None else f" · {t:.1f} s")


def plot_leaderboard(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Success rates: one panel per scenario, one bar per policy with its Wilson interval.

    ``rows``: leaderboard rows with ``policy``, ``scenario`` and ``aggregates`` (as written by
    `swarmzoo.eval.leaderboard_runs.build_row`). The bar is the success fraction (0 to 1), so a
    row that succeeds in 20% of its episodes is a fifth of a full one; each bar is labelled with
    its successes / episodes and, where some succeeded, the mission-time IQM of the successes. A
    row with no success is drawn as 0 and labelled "0/n fail"; a row that raised or did not run
    has no bar and says so.
    """
    if not rows:
        raise ValueError("plot_leaderboard: no rows")
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    table = {(r["scenario"], r["policy"]): r for r in rows}
    colors = dict(zip(policies, drone_colors(len(policies))))
    ncol = min(3, len(scenarios))
    nrow = math.ceil(len(scenarios) / ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(4.6 * ncol, 0.3 * len(policies) * nrow + 1.3 * nrow), squeeze=False
    )
    for ax in axes.ravel()[len(scenarios) :]:
        ax.axis("off")
    for ax, sc in zip(axes.ravel(), scenarios):
        bars = [_success_bar(table.get((sc, pol))) for pol in policies]
        ys = np.arange(len(policies))
        vals = np.array([b[0] for b in bars])
        err = np.array([[b[0] - b[1] for b in bars], [b[2] - b[0] for b in bars]])
        ax.barh(ys, vals, color=[colors[p] for p in policies])
        has_iv = [i for i, b in enumerate(bars) if b[3] not in ("error", "not run", "no episode")]
        ax.errorbar(
            vals[has_iv], ys[has_iv], xerr=err[:, has_iv], fmt="none", ecolor="black", capsize=2
        )
        for y, (rate, _lo, hi, label) in zip(ys, bars):
            ax.text(
                max(rate, hi) + 0.02,
                y,
                label,
                va="center",
                fontsize=6.5,
                color="firebrick" if rate == 0.0 else "black",
            )
        ax.set_yticks(ys)
        ax.set_yticklabels(policies, fontsize=7)
        ax.invert_yaxis()
        ax.set_xlim(0.0, 1.5)
        ax.set_xticks([0.0, 0.25, 0.5, 0.75, 1.0])
        ax.set_xticklabels(["0", "25%", "50%", "75%", "100%"], fontsize=7)
        ax.axvline(1.0, color="gray", lw=0.8, ls=":")
        ax.set_title(sc, fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        ax.set_xlabel(
            "success rate (95% Wilson CI); label: successes · mission-time IQM", fontsize=7
        )
    fig.tight_layout()
    return _save(fig, path)
