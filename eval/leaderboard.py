"""``swarmzoo-leaderboard``: every registered policy on the benchmark suite, held-out test seeds.

    swarmzoo-leaderboard [--seeds N] [--out DIR] [--workers N] [--ray ADDR]
                         [--policies a b ...] [--scenarios x y ...] [--render-only]

Writes ``leaderboard.md``, ``leaderboard.json`` and ``leaderboard.png`` (bar chart) to ``--out``
(default ``eval/results/``), plus the machine-dependent timings: ``leaderboard_cpu.md`` (planner
CPU time per policy and scenario) and ``leaderboard_timings.json``. ``--render-only`` re-renders
every file from the ``leaderboard.json`` and ``leaderboard_timings.json`` already in ``--out``,
without running an episode.

Protocol (docs/design.md, "Evaluation protocol"): policies come from the registry only; seeds are
the held-out **test** range starting at `TEST_SEED_START` (development uses `DEV_SEEDS`); every row
states its seed count (the large swarm runs fewer seeds, `SUITE`); success and the
collision-episode rate have Wilson intervals, times a bootstrap interval of the IQM over
successful episodes. A policy that fails to construct or crashes on a scenario gets a row saying
so. Every policy runs on the same seeds, so every comparison sentence ("faster", "shorter") rests
on the paired per-seed difference (`swarmzoo.eval.stats.paired_difference`): its bootstrap
interval over seeds must exclude zero. Each row stores its per-episode results (``episodes``,
column-wise, in seed order, timings left out), so ``--render-only`` recomputes the comparisons;
``leaderboard.json`` keeps them per scenario under ``comparisons``. Each learned policy is compared
with its scripted teacher (`LEARNED_TEACHERS`, which have their own rows) and with `BASELINE`;
the learned reassignment also with `auction_minmax_flyby` (`LEARNED_RIVALS`).

Reproducibility: ``leaderboard.md`` and ``leaderboard.json`` are bit-identical for the same
seeds, policies and code, because they hold no timestamps and no timings at all. Planner CPU
time *is* a timing (it moves with the machine and its load; even a decade bucket flipped for one
row between two runs), so it lives in the companion table ``leaderboard_cpu.md`` and in
``leaderboard_timings.json``, which the main table links.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmzoo.eval import stats
from swarmzoo.eval.cli import (
    add_export_option,
    available_policies,
    available_scenarios,
    register_exports,
)
from swarmzoo.eval.formatting import fmt_iv, json_safe
from swarmzoo.eval.metrics import FIELD_NAMES, TIMING_FIELDS, EpisodeRecord, aggregate
from swarmzoo.eval.runner import EpisodeError, EpisodeSpec, run_batch

DEV_SEEDS = range(10_000)  # development seeds 0..9999
TEST_SEED_START = 1_000_000
DEFAULT_SEEDS = 20
DEFAULT_OUT = Path("eval/results")
GAP_TARGET = 1.5
BASELINE = "gmp_paper"
#: learned policy -> its scripted teacher (each has its own row; both are compared per seed).
LEARNED_TEACHERS: dict[str, str] = {
    "learned_reassign": "learned_reassign_teacher",
    "learned_reassign_ppo": "learned_reassign_teacher",
    "gmp_learned_controller": "gmp_paper",
}
#: learned policy -> the strongest scripted planner doing the same job (the learned
#: reassignment against the auction that re-plans around lost drones and scans only where needed).
LEARNED_RIVALS: dict[str, str] = {
    "learned_reassign": "auction_minmax_flyby",
    "learned_reassign_ppo": "auction_minmax_flyby",
}
#: Learned policies without a scripted teacher (end to end): compared with `BASELINE` only.
LEARNED_END_TO_END: tuple[str, ...] = ("mappo_e2e",)
TEACHER_NOTES = {"gmp_paper": " (the same GMP, with the scripted controller)"}
#: The per-episode fields a row stores (``row["episodes"]``, one list per field, seed order):
#: everything in an `EpisodeRecord` but the row's policy/scenario and the timings.
EPISODE_FIELDS: tuple[str, ...] = tuple(
    f for f in FIELD_NAMES if f not in ("policy", "scenario", *TIMING_FIELDS)
)
ROLE_LABELS = {
    "fastest": "Fastest by mission-time IQM",
    "best_minmax": "best min-max planner by mission-time IQM",
    "learned_vs_teacher": "learned policy vs its scripted teacher",
    "learned_vs_baseline": f"learned policy vs {BASELINE}",
    "learned_vs_rival": "learned policy vs the strongest scripted planner for its job",
}


@dataclass(frozen=True)
class SuiteEntry:
    """A leaderboard scenario; ``max_seeds`` caps the seed count (large swarms)."""

    scenario: str
    note: str
    max_seeds: int | None = None


SUITE: tuple[SuiteEntry, ...] = (
    SuiteEntry("find_target_9x10", "Table I, paper target"),
    SuiteEntry("find_target_20x20", "Table I, paper target"),
    SuiteEntry("explore_20x30", "Table I"),
    SuiteEntry("find_target_20x20_random_target", "random target position"),
    SuiteEntry("find_target_20x20_clustered", "clustered takeoff"),
    SuiteEntry("explore_20x30_clustered", "clustered takeoff"),
    SuiteEntry("explore_20x30_failure", "one drone fails mid-mission"),
    SuiteEntry("explore_20x30_lossy", "30% message loss"),
    SuiteEntry("find_target_20x20_harsh_camera", "640 px stream, 60° marker viewing limit"),
    SuiteEntry("explore_swarm_64", "large swarm (64 drones)", max_seeds=5),
)

COLUMNS = (
    "policy",
    "success [95% CI]",
    "mission time IQM (s) [CI]",
    "time to find IQM (s) [CI]",
    "coverage",
    "path length (m)",
    "collisions",
    "collision episodes [95% CI]",
    "drones lost (crashed, +fault)",
    "gap to bound (IQM)",
    "seeds",
)


def seeds_for(entry: SuiteEntry, n: int) -> list[int]:
    """The held-out test seeds of a suite entry."""
    count = n if entry.max_seeds is None else min(n, entry.max_seeds)
    return list(range(TEST_SEED_START, TEST_SEED_START + count))


def episodes_columns(records: list[EpisodeRecord]) -> dict[str, list[Any]]:
    """The per-episode results of a row, column-wise in seed order (`EPISODE_FIELDS`)."""
    ordered = sorted(records, key=lambda r: r.seed)
    return {f: [getattr(r, f) for r in ordered] for f in EPISODE_FIELDS}


def build_row(
    policy: str, entry: SuiteEntry, seeds: list[int], results: list[EpisodeRecord | EpisodeError]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(deterministic row, timing row) of one policy on one scenario.

    The deterministic row holds the seeds, the aggregates (`swarmzoo.eval.metrics.aggregate`
    without the CPU timing) and the per-episode results (`episodes_columns`).
    """
    errors = [r for r in results if isinstance(r, EpisodeError)]
    records = [r for r in results if isinstance(r, EpisodeRecord)]
    row: dict[str, Any] = {
        "policy": policy,
        "scenario": entry.scenario,
        "seeds": {"start": seeds[0], "count": len(seeds)},
    }
    timing = {
        "policy": policy,
        "scenario": entry.scenario,
        "plan_cpu_ms": None,
        "episode_wall_s": None,
    }
    if errors:
        first = min(errors, key=lambda e: e.seed)
        row["error"] = (
            f"{len(errors)}/{len(seeds)} episodes raised; seed {first.seed}: {first.message}"
        )
        row["aggregates"] = None
        return row, timing
    agg = aggregate(records)
    cpu = agg.pop("plan_cpu_ms")
    row["aggregates"] = agg
    row["episodes"] = episodes_columns(records)
    timing["plan_cpu_ms"] = cpu
    timing["episode_wall_s"] = sum(r.wall_s for r in records) / len(records)
    return row, timing


def run_leaderboard(
    policies: list[str],
    suite: tuple[SuiteEntry, ...],
    n_seeds: int,
    *,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = True,
    max_steps: int | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run every policy on every suite entry (one shared pool); rows in suite x policy order."""
    specs: list[EpisodeSpec] = []
    for entry in suite:
        for pol in policies:
            specs += [
                EpisodeSpec(pol, entry.scenario, s, max_steps=max_steps)
                for s in seeds_for(entry, n_seeds)
            ]
    results = run_batch(
        specs, workers=workers, ray=ray, progress=progress, desc="leaderboard", errors="return"
    )
    by_key: dict[tuple[str, str], list[Any]] = {}
    for spec, res in zip(specs, results):
        by_key.setdefault((spec.policy, spec.scenario), []).append(res)
    rows, timings = [], []
    for entry in suite:
        for pol in policies:
            row, timing = build_row(
                pol, entry, seeds_for(entry, n_seeds), by_key[(pol, entry.scenario)]
            )
            rows.append(row)
            timings.append(timing)
    return rows, timings


def _est(row: dict[str, Any], *path: str) -> float:
    x: Any = row.get("aggregates")
    for p in path:
        if not isinstance(x, dict):
            return math.nan
        x = x.get(p)
    return math.nan if x is None else float(x)


def _sort_key(row: dict[str, Any]) -> tuple:
    """Errors last; then higher success, then lower mission time IQM, then name."""
    if row.get("aggregates") is None:
        return (1, 0.0, math.inf, row["policy"])
    t = _est(row, "mission_time_s", "iqm", "estimate")
    return (
        0,
        -_est(row, "success", "estimate"),
        t if math.isfinite(t) else math.inf,
        row["policy"],
    )


def _drones_lost(a: dict[str, Any]) -> str:
    """Mean drones crashed per episode, with the mean failed by an injected fault after it."""
    crashed = (a.get("drones_crashed") or {}).get("estimate")
    failed = (a.get("drones_failed") or {}).get("estimate")
    if crashed is None:
        return "n/a"
    return f"{crashed:.2f}" + (f" (+{failed:.2f} fault)" if failed else "")


def _table_line(row: dict[str, Any]) -> str:
    n = row["seeds"]["count"]
    if row.get("aggregates") is None:
        return (
            f"| {row['policy']} | error: {row['error']} |" + " |" * (len(COLUMNS) - 3) + f" {n} |"
        )
    a = row["aggregates"]
    cells = [
        row["policy"],
        fmt_iv(a["success"], "{:.0%}"),
        fmt_iv(a["mission_time_s"]["iqm"]),
        fmt_iv(a["time_to_find_s"]["iqm"]),
        fmt_iv({**a["coverage"], "lo": None}, "{:.1%}"),
        fmt_iv({**a["path_length_m"], "lo": None}, "{:.0f}"),
        fmt_iv({**a["collisions"], "lo": None}, "{:.2f}"),
        fmt_iv(a.get("collision_episodes"), "{:.0%}"),
        _drones_lost(a),
        fmt_iv({**a["gap"]["iqm"], "lo": None}, "{:.2f}"),
        str(n),
    ]
    return "| " + " | ".join(c.replace("|", "/") for c in cells) + " |"


def scenario_note(mission: str, rows: list[dict[str, Any]]) -> str:
    """Says whether some policy is within `GAP_TARGET` of the bound, and why not if none is."""
    gaps = [(_est(r, "gap", "iqm", "estimate"), r["policy"]) for r in rows]
    gaps = [g for g in gaps if math.isfinite(g[0])]
    if not gaps:
        return "No policy succeeded, so no gap to the lower bound."
    best, who = min(gaps)
    if best <= GAP_TARGET:
        return f"Best gap to the lower bound: {who} at {best:.2f}x (within {GAP_TARGET}x)."
    why = (
        "the bound sends the nearest drone straight to the true target, which no policy "
        "knows, and ignores the camera cone and yaw scans"
        if mission == "find_target"
        else "the bound only needs every required cell within camera range of some path (farthest "
        "cell, swath area and a shared tour); it ignores the camera's 84° cone, the yaw "
        "scans and obstacle detours that every real sweep pays"
    )
    return f"Best gap to the lower bound: {who} at {best:.2f}x, above {GAP_TARGET}x because {why}."


def _per_seed(row: dict[str, Any], field: str) -> dict[int, float]:
    """``seed -> value`` of one per-episode field of a row (``None`` -> NaN)."""
    eps = row.get("episodes")
    if eps is None:
        raise ValueError(
            f"row {row['policy']!r} on {row.get('scenario')!r} has no per-episode "
            "results ('episodes'); it was written by an older "
            "swarmzoo-leaderboard: regenerate the leaderboard"
        )
    return {
        int(sd): (math.nan if v is None else float(v)) for sd, v in zip(eps["seed"], eps[field])
    }


def paired_comparison(
    x_row: dict[str, Any], base_row: dict[str, Any], roles: list[str]
) -> dict[str, Any]:
    """Paired per-seed comparison of ``x_row``'s policy (B) with ``base_row``'s (A).

    Over the seeds both rows ran: ``mission_time_s`` is the mean of ``B - A`` over the seeds
    where both succeeded, ``success`` the difference of the success rates over all of them, each
    with a percentile-bootstrap 95% interval over seeds (`swarmzoo.eval.stats`, seed 0).
    """
    tx, tb = _per_seed(x_row, "mission_time_s"), _per_seed(base_row, "mission_time_s")
    sx, sb = _per_seed(x_row, "success"), _per_seed(base_row, "success")
    common = sorted(set(tx) & set(tb))
    time_d = stats.paired_difference([tb[k] for k in common], [tx[k] for k in common], seed=0)
    succ_d = stats.paired_success_difference(
        [sb[k] > 0.5 for k in common], [sx[k] > 0.5 for k in common], seed=0
    )
    return {
        "roles": list(roles),
        "policy": x_row["policy"],
        "baseline": base_row["policy"],
        "seeds": len(common),
        "mission_time_s": time_d.to_dict(),
        "success": succ_d.to_dict(),
    }


def _by_iqm(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    def t(r: dict[str, Any]) -> float:
        return _est(r, "mission_time_s", "iqm", "estimate")

    ok = [r for r in rows if math.isfinite(t(r))]
    return min(ok, key=lambda r: (t(r), r["policy"])) if ok else None


def scenario_comparisons(
    rows: list[dict[str, Any]], baseline: str = BASELINE
) -> list[dict[str, Any]]:
    """The paired comparisons of one scenario's rows (see `paired_comparison`).

    The fastest policy (lowest mission-time IQM) and the fastest min-max planner against
    ``baseline``; each learned policy (`LEARNED_TEACHERS`) against its scripted teacher and
    against ``baseline``, and (`LEARNED_RIVALS`) against the strongest scripted planner for its
    job. Rows that are missing or raised are skipped; a pair asked for by several
    roles is compared once, with all its roles.
    """
    ok = {r["policy"]: r for r in rows if r.get("aggregates") is not None}
    wanted: list[tuple[str, str, str]] = []  # (policy, baseline, role)
    if baseline in ok:
        best = _by_iqm(list(ok.values()))
        if best is not None:
            wanted.append((best["policy"], baseline, "fastest"))
        best_mm = _by_iqm([r for r in ok.values() if "minmax" in r["policy"]])
        if best_mm is not None:
            wanted.append((best_mm["policy"], baseline, "best_minmax"))
    for learned, teacher in LEARNED_TEACHERS.items():
        wanted.append((learned, teacher, "learned_vs_teacher"))
        wanted.append((learned, baseline, "learned_vs_baseline"))
    for learned, rival in LEARNED_RIVALS.items():
        wanted.append((learned, rival, "learned_vs_rival"))
    for learned in LEARNED_END_TO_END:
        wanted.append((learned, baseline, "learned_vs_baseline"))
    pairs: dict[tuple[str, str], list[str]] = {}
    for pol, base, role in wanted:
        if pol != base and pol in ok and base in ok:
            pairs.setdefault((pol, base), []).append(role)
    return [paired_comparison(ok[p], ok[b], roles) for (p, b), roles in pairs.items()]


def _verdict_time(c: dict[str, Any]) -> str:
    d = c["mission_time_s"]
    x = c["policy"]
    if d["n"] == 0:
        return "no seed on which both succeeded, so no mission-time comparison"
    head = (
        f"mission time {x} - {c['baseline']} {d['estimate']:+.1f} s "
        f"[{d['lo']:+.1f}, {d['hi']:+.1f}] over the {d['n']} seeds both succeeded on"
    )
    if d["lo"] == d["hi"] == 0.0:
        return head + " (the same mission time on every seed)"
    if d["significant"]:
        return head + (
            f", so {x} is faster (shorter missions)"
            if d["estimate"] < 0
            else f", so {x} is slower (longer missions)"
        )
    if d["n"] < stats.MIN_PAIRED_SEEDS:
        return head + f", too few paired seeds to call (fewer than {stats.MIN_PAIRED_SEEDS})"
    return head + ", not significant (the interval contains zero)"


def _verdict_success(c: dict[str, Any]) -> str:
    d = c["success"]
    x = c["policy"]
    head = f"success rate {d['estimate']:+.0%} [{d['lo']:+.0%}, {d['hi']:+.0%}] over {d['n']} seeds"
    if d["lo"] == d["hi"] == 0.0:
        return head + " (the same outcome on every seed)"
    if d["significant"]:
        return head + (
            f", so {x} succeeds more often"
            if d["estimate"] > 0
            else f", so {x} succeeds less often"
        )
    if d["n"] < stats.MIN_PAIRED_SEEDS:
        return head + f", too few seeds to call (fewer than {stats.MIN_PAIRED_SEEDS})"
    return head + ", not significant"


def comparison_line(c: dict[str, Any]) -> str:
    """One markdown sentence of a paired comparison (`paired_comparison`)."""
    roles = "; ".join(ROLE_LABELS[r] for r in c["roles"])
    roles = roles[0].upper() + roles[1:]
    return (
        f"{roles}: {c['policy']} vs {c['baseline']}, paired per seed: "
        f"{_verdict_time(c)}; {_verdict_success(c)}."
    )


def compare(
    rows: list[dict[str, Any]],
    baseline: str = BASELINE,
    comparisons: list[dict[str, Any]] | None = None,
) -> list[str]:
    """The comparison sentences of one scenario (`scenario_comparisons`)."""
    if comparisons is None:
        comparisons = scenario_comparisons(rows, baseline)
    out = []
    ok = [r for r in rows if r.get("aggregates") is not None]
    best = _by_iqm(ok)
    if best is not None and best["policy"] == baseline:
        out.append(f"Fastest by mission-time IQM: {baseline} (the baseline).")
    out += [comparison_line(c) for c in comparisons]
    return out


def all_comparisons(
    rows: list[dict[str, Any]], suite: tuple[SuiteEntry, ...]
) -> dict[str, list[dict[str, Any]]]:
    """``scenario -> scenario_comparisons`` for every suite entry (suite order)."""
    return {
        e.scenario: scenario_comparisons([r for r in rows if r["scenario"] == e.scenario])
        for e in suite
    }


def render_markdown(
    rows: list[dict[str, Any]],
    suite: tuple[SuiteEntry, ...],
    n_seeds: int,
    policies: list[str],
    comparisons: dict[str, list[dict[str, Any]]] | None = None,
) -> str:
    if comparisons is None:
        comparisons = all_comparisons(rows, suite)
    teachers = "; ".join(
        f"`{t}`{TEACHER_NOTES.get(t, '')} is the teacher of `{learned}`"
        for learned, t in LEARNED_TEACHERS.items()
    )
    lines = [
        "# swarmzoo leaderboard",
        "",
        "Generated by `swarmzoo-leaderboard` from the policy registry; do not edit by hand.",
        (
            f"Held-out test seeds start at {TEST_SEED_START:,}; up to {n_seeds} seeds per row "
            "(the seed count of each row is in its last column). Every policy runs on the same "
            "seeds."
        ),
        (
            "Success and collision episodes (the fraction of episodes with at least one "
            "collision): rates with Wilson score 95% intervals. A crashed drone fails the mission; "
            "a drone lost to an injected fault does not (the others must finish without it). "
            'Drones lost: mean drones crashed per episode, and after it, as "+x fault", the mean '
            "lost to an injected fault. Times: interquartile mean over the successful episodes "
            "with a 95% percentile-bootstrap interval. Coverage, path length (team total) and "
            "collisions: means over all episodes. Gap: mission time / provable lower bound "
            "(`swarmzoo.eval.lower_bound`), IQM over successful episodes. Planner CPU time (process "
            "CPU time inside the policy per episode) depends on the machine, so it is in the "
            "companion table [`leaderboard_cpu.md`](leaderboard_cpu.md), not here."
        ),
        (
            "Comparisons are paired per seed: the mean over seeds of the per-seed difference "
            "(policy - baseline) of mission time, over the seeds where both succeeded, and of "
            "success, over all seeds, each with a 95% percentile-bootstrap interval over seeds. A "
            "policy is called faster (or slower) only when that interval excludes zero, with at "
            f"least {stats.MIN_PAIRED_SEEDS} paired seeds; otherwise the difference is reported as "
            f"not significant. Per scenario: the fastest policy and the best min-max planner vs "
            f"`{BASELINE}`, and each learned policy vs its scripted teacher and vs `{BASELINE}`."
        ),
        f"Each learned policy's scripted teacher has its own row: {teachers}."
        + "".join(
            f" `{p}` is learned end to end and has no scripted teacher: it is compared with "
            f"`{BASELINE}` only."
            for p in LEARNED_END_TO_END
            if p in policies
        )
        + "".join(
            f" `{p}` is also compared with `{r}`, the strongest scripted planner for its job."
            for p, r in LEARNED_RIVALS.items()
            if p in policies and r in policies
        ),
        "",
        f"Policies: {', '.join(policies)}.",
    ]
    header = "| " + " | ".join(COLUMNS) + " |"
    sep = "|" + "|".join("---" for _ in COLUMNS) + "|"
    for entry in suite:
        srows = sorted((r for r in rows if r["scenario"] == entry.scenario), key=_sort_key)
        bounds = [_est(r, "lower_bound_s", "estimate") for r in srows]
        bounds = [b for b in bounds if math.isfinite(b)]
        bound_txt = f"; mean lower bound {bounds[0]:.1f} s" if bounds else ""
        lines += ["", f"## {entry.scenario}", "", f"{entry.note}{bound_txt}.", "", header, sep]
        lines += [_table_line(r) for r in srows]
        mission = "find_target" if entry.scenario.startswith("find_target") else "explore"
        lines += ["", scenario_note(mission, srows)]
        for line in compare(srows, comparisons=comparisons.get(entry.scenario, [])):
            lines += ["", line]
    return "\n".join(lines) + "\n"


def render_cpu_markdown(
    timings: list[dict[str, Any]], suite: tuple[SuiteEntry, ...], policies: list[str]
) -> str:
    """The planner-CPU companion table: mean CPU ms per episode, policy x scenario."""
    tmap = {(t["policy"], t["scenario"]): t.get("plan_cpu_ms") for t in timings}
    lines = [
        "# swarmzoo leaderboard: planner CPU time",
        "",
        (
            "Mean process CPU time spent inside the policy (`reset` + every `act`) per episode, "
            "in ms, from the run that produced [`leaderboard.md`](leaderboard.md). A timing: it "
            "depends on the machine and its load, so this table is not bit-reproducible."
        ),
        "",
        "| policy | " + " | ".join(f"`{e.scenario}`" for e in suite) + " |",
        "|---|" + "---|" * len(suite),
    ]
    for pol in policies:
        cells = []
        for e in suite:
            ms = tmap.get((pol, e.scenario))
            cells.append("error" if ms is None else f"{ms:,.1f}")
        lines.append(f"| {pol} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def dumps_json(x: Any, indent: int = 1, _level: int = 0) -> str:
    """``json.dumps(x, indent=1)``, except that a list of scalars stays on one line.

    Keeps the per-episode columns (``episodes``) one line each. Standard JSON, no NaN.
    """
    pad, inner = " " * (indent * _level), " " * (indent * (_level + 1))
    if isinstance(x, dict):
        if not x:
            return "{}"
        items = [
            f"{inner}{json.dumps(str(k), ensure_ascii=False)}: {dumps_json(v, indent, _level + 1)}"
            for k, v in x.items()
        ]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(x, (list, tuple)):
        if all(not isinstance(v, (dict, list, tuple)) for v in x):
            return json.dumps(list(x), allow_nan=False, ensure_ascii=False)
        items = [inner + dumps_json(v, indent, _level + 1) for v in x]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(x, allow_nan=False, ensure_ascii=False)


def write_leaderboard(
    out: Path,
    rows: list[dict[str, Any]],
    timings: list[dict[str, Any]],
    suite: tuple[SuiteEntry, ...],
    n_seeds: int,
    policies: list[str],
    chart: bool = True,
) -> dict[str, Path]:
    """Write the md/json/png files and the machine-dependent CPU table and timings."""
    out.mkdir(parents=True, exist_ok=True)
    comparisons = all_comparisons(rows, suite)
    doc = {
        "generator": "swarmzoo-leaderboard",
        "test_seed_start": TEST_SEED_START,
        "seeds_per_row": n_seeds,
        "suite": [
            {"scenario": e.scenario, "note": e.note, "max_seeds": e.max_seeds} for e in suite
        ],
        "policies": policies,
        "rows": rows,
        "comparisons": comparisons,
    }
    paths = {
        "md": out / "leaderboard.md",
        "json": out / "leaderboard.json",
        "cpu": out / "leaderboard_cpu.md",
        "timings": out / "leaderboard_timings.json",
    }
    paths["md"].write_text(
        render_markdown(rows, suite, n_seeds, policies, comparisons), encoding="utf-8"
    )
    paths["cpu"].write_text(render_cpu_markdown(timings, suite, policies), encoding="utf-8")
    paths["json"].write_text(dumps_json(json_safe(doc)) + "\n", encoding="utf-8")
    paths["timings"].write_text(json.dumps(json_safe({"rows": timings}), indent=1) + "\n")
    if chart:
        from swarmzoo.eval.plots import plot_leaderboard

        ok = [r for r in rows if r.get("aggregates")]
        if ok:
            paths["png"] = plot_leaderboard(rows, out / "leaderboard.png")
    return paths


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarmzoo-leaderboard",
        description="Every registered policy on the benchmark suite over the held-out test seeds.",
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=DEFAULT_SEEDS,
        help=f"seeds per row (default {DEFAULT_SEEDS}; large swarms fewer)",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    add_export_option(p)
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--ray", default=None, metavar="auto|ADDR|local", help="run on Ray")
    p.add_argument(
        "--policies", nargs="+", default=None, help="registered policies to include (default: all)"
    )
    p.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        help="suite scenarios to include (default: the whole suite)",
    )
    p.add_argument("--max-steps", type=int, default=None, help="cut episodes at this many steps")
    p.add_argument(
        "--render-only",
        action="store_true",
        help="re-render the files from leaderboard.json and leaderboard_timings.json "
        "already in --out (runs no episode)",
    )
    p.add_argument(
        "--update",
        action="store_true",
        help="run only --policies/--scenarios and replace those rows of the leaderboard "
        "already in --out (same --seeds); every other row is kept as it is",
    )
    p.add_argument("--no-chart", action="store_true", help="skip leaderboard.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _committed(out: Path, n_seeds: int) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The leaderboard already in ``out`` (for ``--update``); ValueError names the problem."""
    try:
        doc = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
        timings = json.loads((out / "leaderboard_timings.json").read_text())["rows"]
        rows, per_row = doc["rows"], doc["seeds_per_row"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"--update: cannot read the leaderboard in {out}: {exc!r}") from None
    if per_row != n_seeds:
        raise ValueError(
            f"--update: the leaderboard in {out} has {per_row} seeds per row; pass --seeds "
            f"{per_row} (or regenerate it whole)"
        )
    if not isinstance(rows, list) or len(rows) != len(timings):
        raise ValueError(f"--update: {out}: rows and timings do not match")
    return doc, timings


def merge_rows(
    base: tuple[dict[str, Any], list[dict[str, Any]]],
    rows: list[dict[str, Any]],
    timings: list[dict[str, Any]],
    registered: list[str],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], tuple[SuiteEntry, ...], list[str]]:
    """``base``'s rows with the (policy, scenario) rows of ``rows`` replaced or added; rows in
    suite x policy order (the policies sorted as in ``registered``)."""
    doc, old_timings = base
    table = {(r["policy"], r["scenario"]): (r, t) for r, t in zip(doc["rows"], old_timings)}
    table.update({(r["policy"], r["scenario"]): (r, t) for r, t in zip(rows, timings)})
    order = {p: i for i, p in enumerate(registered)}
    policies = sorted({p for p, _ in table}, key=lambda p: (order.get(p, len(order)), p))
    by_name = {e.scenario: e for e in SUITE}
    names = [s["scenario"] for s in doc["suite"]]
    names += [r["scenario"] for r in rows if r["scenario"] not in names]
    suite = tuple(by_name.get(n) or SuiteEntry(n, "", None) for n in names)
    keys = [(p, e.scenario) for e in suite for p in policies if (p, e.scenario) in table]
    return (
        [table[k][0] for k in keys],
        [table[k][1] for k in keys],
        tuple(sorted(suite, key=lambda e: names.index(e.scenario))),
        policies,
    )


def _render_only(out: Path, no_chart: bool) -> int:
    """Re-render every file from the results already in ``out``."""
    try:
        doc = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
        timings = json.loads((out / "leaderboard_timings.json").read_text())["rows"]
        by_name = {e.scenario: e for e in SUITE}
        suite = tuple(
            by_name.get(s["scenario"]) or SuiteEntry(s["scenario"], s["note"], s["max_seeds"])
            for s in doc["suite"]
        )
        paths = write_leaderboard(
            out,
            doc["rows"],
            timings,
            suite,
            doc["seeds_per_row"],
            doc["policies"],
            chart=not no_chart,
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"swarmzoo-leaderboard: error: cannot re-render from {out}: {exc!r}", file=sys.stderr)
        return 1
    for p in paths.values():
        print(f"wrote {p}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    register_exports(parser, args.rllib_policy)
    registered = available_policies()
    if not registered:
        parser.error("the policy registry (swarmzoo.baselines.registry) is not available")
    policies = registered if args.policies is None else list(args.policies)
    unknown = [p for p in policies if p not in registered]
    if unknown:
        parser.error(f"unknown policies {unknown}; valid policies: {', '.join(registered)}")
    suite = SUITE
    if args.scenarios is not None:
        names = [e.scenario for e in SUITE]
        bad = [s for s in args.scenarios if s not in names]
        if bad:
            parser.error(f"unknown suite scenarios {bad}; the suite is: {', '.join(names)}")
        suite = tuple(e for e in SUITE if e.scenario in args.scenarios)
    missing = [e.scenario for e in suite if e.scenario not in available_scenarios()]
    if missing:
        parser.error(f"scenarios {missing} are not registered in swarmzoo.envs")
    if args.render_only:
        return _render_only(args.out, args.no_chart)
    base = None
    if args.update:
        try:
            base = _committed(args.out, args.seeds)
        except ValueError as exc:
            parser.error(str(exc))
    t0 = time.perf_counter()
    try:
        rows, timings = run_leaderboard(
            policies,
            suite,
            args.seeds,
            workers=args.workers,
            ray=args.ray,
            progress=not args.no_progress,
            max_steps=args.max_steps,
        )
    except (RuntimeError, ImportError) as exc:  # e.g. no Ray cluster, a missing extra
        print(f"swarmzoo-leaderboard: error: {exc}", file=sys.stderr)
        return 1
    n_run = len(rows)
    if base is not None:
        rows, timings, suite, policies = merge_rows(base, rows, timings, registered)
    paths = write_leaderboard(
        args.out, rows, timings, suite, args.seeds, policies, chart=not args.no_chart
    )
    for p in paths.values():
        print(f"wrote {p}")
    print(f"{n_run} rows in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
