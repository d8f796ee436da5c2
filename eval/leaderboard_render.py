"""The leaderboard's files: ``leaderboard.md``, ``leaderboard.json``, the CPU table and the chart.

``leaderboard.md`` opens with a summary matrix (policy x scenario: successes and mission-time
IQM, the best per scenario in bold, except on the paper reproductions, whose target is published:
`published_target`), links the chart (``leaderboard.png``, success rates,
`swarmzoo.eval.plots.plot_leaderboard`), then gives one table per scenario: each row's
aggregates with their intervals and its paired per-seed comparison with `BASELINE` (and, for a
learned policy, with its teacher and rival), verdicts included
(`swarmzoo.eval.leaderboard_compare`), and under it the episodes a party cut short (faults).
Reference rows (the oracle) and rows with a violation are shown, never ranked. The header says
which seeds ran: the run's secret seeds, published after it (base and salt, and the command that
replays them), or, for a leaderboard written before secret seeds, the public test seeds.
``leaderboard.md`` and ``leaderboard.json`` hold no timing, so they are bit-identical for the same
seeds, policies and code; planner CPU time goes to ``leaderboard_cpu.md`` and
``leaderboard_timings.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from swarmzoo.eval import stats
from swarmzoo.eval.formatting import fmt_iv, json_safe
from swarmzoo.eval.leaderboard_compare import (
    BASELINE,
    LEARNED_END_TO_END,
    LEARNED_RIVALS,
    LEARNED_TEACHERS,
    REFERENCE_LABELS,
    ROLE_LABELS,
    all_comparisons,
    best_policies,
    comparison_text,
    episode_notes,
    estimate,
    fault_notes,
    has_violation,
    is_reference,
    ranks,
    sort_key,
    success_cell,
    time_cell,
    verdict,
)
from swarmzoo.eval.leaderboard_runs import ORACLE, TEST_SEED_START, SuiteEntry, published_target

CHART = "leaderboard.png"
#: The label of a scenario whose file fixes the target where the paper publishes it.
PUBLISHED = "paper reproduction (target published)"
#: The gap to the lower bound a policy should reach (mission time / bound).
GAP_TARGET = 1.5
TEACHER_NOTES = {"gmp_paper": " (the same GMP, with the scripted controller)"}
#: The columns of each scenario's table.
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
    f"Δ mission time vs {BASELINE} (s) [CI] (seeds)",
    f"Δ success vs {BASELINE} [CI] (seeds)",
    f"verdict vs {BASELINE}",
    "vs teacher / rival (paired)",
)


def _successes(row: dict[str, Any]) -> tuple[int, int]:
    """(successful episodes, episodes) of a row that ran."""
    s = row["aggregates"]["success"]
    n = int(s["n"] or 0)
    return (round(s["estimate"] * n) if n else 0), n


def summary_cell(row: dict[str, Any] | None, best: bool) -> str:
    """``"20/20 · 20.6 s"`` (successes, mission-time IQM), ``"0/20 fail"``, ``"error"``,
    ``"violation"``."""
    if row is None:
        return "not run"
    if row.get("aggregates") is None:
        return "error"
    if has_violation(row):
        return "violation"
    k, n = _successes(row)
    if k == 0:
        return f"{k}/{n} fail"
    text = f"{k}/{n} · {estimate(row, 'mission_time_s', 'iqm', 'estimate'):.1f} s"
    return f"**{text}**" if best else text


def render_summary(
    rows: list[dict[str, Any]], suite: tuple[SuiteEntry, ...], policies: list[str]
) -> list[str]:
    """The summary matrix (policy x scenario) and the rule that picks its bold cells (none on
    a paper reproduction, nor for a reference row or a row with a violation)."""
    table = {(r["policy"], r["scenario"]): r for r in rows}
    published = {e.scenario for e in suite if published_target(e.scenario) is not None}
    best = {
        e.scenario: set()
        if e.scenario in published
        else best_policies([r for r in rows if r["scenario"] == e.scenario])
        for e in suite
    }
    heads = [
        f"`{e.scenario}`" + (f"<br>{PUBLISHED}" if e.scenario in published else "") for e in suite
    ]
    lines = ["| policy | " + " | ".join(heads) + " |", "|---|" + "---|" * len(suite)]
    for pol in policies:
        ref = REFERENCE_LABELS.get(pol)
        cells = [
            "—"
            if ref and e.scenario not in published
            else summary_cell(table.get((pol, e.scenario)), pol in best[e.scenario])
            for e in suite
        ]
        name = f"{pol} (reference; {ref})" if ref else pol
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    rule = (
        "Each cell: successful episodes / episodes · mission-time IQM over the successes; "
        '"fail" where no episode succeeded, "error" where the policy raised. **Bold**: the '
        "best per scenario, the highest success rate, ties broken by the lower mission-time "
        "IQM (rows still tied are all bold). Bold ranks; it is no claim that one policy beats "
        "another: that takes the paired per-seed comparison in the scenario's table."
    )
    if published:
        rule += (
            f" Scenarios marked {PUBLISHED} fix the target where the paper gives it, so any "
            "policy may know it: no cell is bold there, since a fast time can come from "
            f"knowing the target rather than from searching; the reference row `{ORACLE}` "
            f"({REFERENCE_LABELS[ORACLE]}) runs there only, for scale, and is never ranked."
        )
    if any(has_violation(r) for r in rows):
        rule += (
            ' "violation": some episode of the row succeeded faster than its lower bound, '
            "which the judge refuses; the row is not ranked, bold or compared."
        )
    return lines + ["", rule]


def _drones_lost(a: dict[str, Any]) -> str:
    """Mean drones crashed per episode, with the mean failed by an injected fault after it."""
    crashed = (a.get("drones_crashed") or {}).get("estimate")
    failed = (a.get("drones_failed") or {}).get("estimate")
    if crashed is None:
        return "n/a"
    return f"{crashed:.2f}" + (f" (+{failed:.2f} fault)" if failed else "")


def _success_iv(row: dict[str, Any]) -> str:
    """``"18/20: 90% [70%, 97%]"``; ``"0/20 fail: 0% [0%, 16%]"`` where none succeeded."""
    k, n = _successes(row)
    return f"{k}/{n}{' fail' if k == 0 else ''}: {fmt_iv(row['aggregates']['success'], '{:.0%}')}"


def table_line(row: dict[str, Any], to_base: dict[str, Any] | None, others: list[str]) -> str:
    """One row of a scenario's table: aggregates, then the paired comparison with `BASELINE`
    (``to_base``) and the text of the row's other comparisons (``others``); a row with a
    violation says so instead, a reference row says what it is."""
    if row.get("aggregates") is None:
        return f"| {row['policy']} | error: {row['error']} |" + " |" * (len(COLUMNS) - 2)
    notes = episode_notes(row, "violation")
    if notes:
        text = f"violation: {len(notes)}/{row['aggregates']['n_episodes']} episodes refused; "
        text += f"seed {notes[0][0]}: {notes[0][1]} (not ranked)"
        return f"| {row['policy']} | {text.replace('|', '/')} |" + " |" * (len(COLUMNS) - 2)
    a = row["aggregates"]
    if is_reference(row):
        base_cells = ["—", "—", f"reference, not ranked: {REFERENCE_LABELS[row['policy']]}"]
    elif row["policy"] == BASELINE:
        base_cells = ["—", "—", "reference"]
    elif to_base is None:
        base_cells = ["n/a", "n/a", "n/a"]
    else:
        base_cells = [time_cell(to_base), success_cell(to_base), verdict(to_base)]
    cells = [
        row["policy"],
        _success_iv(row),
        fmt_iv(a["mission_time_s"]["iqm"]),
        fmt_iv(a["time_to_find_s"]["iqm"]),
        fmt_iv({**a["coverage"], "lo": None}, "{:.1%}"),
        fmt_iv({**a["path_length_m"], "lo": None}, "{:.0f}"),
        fmt_iv({**a["collisions"], "lo": None}, "{:.2f}"),
        fmt_iv(a.get("collision_episodes"), "{:.0%}"),
        _drones_lost(a),
        fmt_iv({**a["gap"]["iqm"], "lo": None}, "{:.2f}"),
        *base_cells,
        "<br>".join(others),
    ]
    return "| " + " | ".join(c.replace("|", "/") for c in cells) + " |"


def scenario_note(mission: str, rows: list[dict[str, Any]]) -> str:
    """Says whether some policy is within `GAP_TARGET` of the bound, and why not if none is."""
    gaps = [(estimate(r, "gap", "iqm", "estimate"), r["policy"]) for r in rows if ranks(r)]
    gaps = [g for g in gaps if math.isfinite(g[0])]
    if not gaps:
        return "No policy succeeded, so no gap to the lower bound."
    best, who = min(gaps)
    if best <= GAP_TARGET:
        return f"Best gap to the lower bound: {who} at {best:.2f}x (within {GAP_TARGET}x)."
    why = (
        "the bound sends the nearest drone straight to the true target, which no brief "
        "gives, and ignores the camera cone and yaw scans"
        if mission == "find_target"
        else "the bound only needs every required cell within camera range of some path (farthest "
        "cell, swath area and a shared tour); it ignores the camera's 84° cone, the yaw "
        "scans and obstacle detours that every real sweep pays"
    )
    return f"Best gap to the lower bound: {who} at {best:.2f}x, above {GAP_TARGET}x because {why}."


def render_scenario(
    entry: SuiteEntry, rows: list[dict[str, Any]], comparisons: list[dict[str, Any]]
) -> list[str]:
    """One scenario's section: its note (a paper reproduction says so; the reference rows'
    times beside the lower bound), its one table (rows by success, then IQM) and its faults."""
    srows = sorted(rows, key=sort_key)
    bounds = [estimate(r, "lower_bound_s", "estimate") for r in srows]
    bounds = [b for b in bounds if math.isfinite(b)]
    bound_txt = f"; mean lower bound {bounds[0]:.1f} s" if bounds else ""
    for r in srows:
        t = estimate(r, "mission_time_s", "iqm", "estimate")
        if is_reference(r) and math.isfinite(t):
            bound_txt += f", {r['policy']} ({REFERENCE_LABELS[r['policy']]}) {t:.1f} s (IQM)"
    mission = "find_target" if entry.scenario.startswith("find_target") else "explore"
    head = f"{PUBLISHED[0].upper()}{PUBLISHED[1:]}. " if published_target(entry.scenario) else ""
    lines = [
        f"## {entry.scenario}",
        f"{head}{entry.note}{bound_txt}. {scenario_note(mission, srows)}",
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "|".join("---" for _ in COLUMNS) + "|",
    ]
    for r in srows:
        mine = [c for c in comparisons if c["policy"] == r["policy"]]
        to_base = next((c for c in mine if c["baseline"] == BASELINE), None)
        others = [comparison_text(c) for c in mine if c is not to_base]
        if to_base is not None and len(to_base["roles"]) > 1:
            roles = " and ".join(ROLE_LABELS[x] for x in to_base["roles"] if x != "vs_baseline")
            others.insert(0, f"{BASELINE} is its {roles}: the Δ columns")
        lines.append(table_line(r, to_base, others))
    faults = fault_notes(srows)
    if faults:
        lines += ["", f"Faults (a party cut the episode short: a failure): {'; '.join(faults)}."]
    return lines


def _how_to_read(policies: list[str]) -> str:
    teachers = "; ".join(
        f"`{t}`{TEACHER_NOTES.get(t, '')} is the teacher of `{learned}`"
        for learned, t in LEARNED_TEACHERS.items()
    )
    return (
        "Success and collision episodes (the fraction of episodes with at least one collision): "
        "rates with Wilson score 95% intervals. A crashed drone fails the mission; a drone lost "
        "to an injected fault does not (the others must finish without it). Drones lost: mean "
        'drones crashed per episode, and after it, as "+x fault", the mean lost to an injected '
        "fault. Times: interquartile mean over the successful episodes with a 95% "
        "percentile-bootstrap interval. Coverage, path length (team total) and collisions: means "
        "over all episodes. Gap: mission time / provable lower bound "
        "(`swarmzoo.eval.lower_bound`), IQM over successful episodes.\n\n"
        f"Comparisons are paired per seed with `{BASELINE}` (the reference row): Δ is the mean "
        "over seeds of the per-seed difference (policy - reference) of mission time, over the "
        "seeds where both succeeded, and of success, over all seeds, each with a 95% "
        "percentile-bootstrap interval over seeds and, in brackets after it, the seeds it "
        "rests on. The verdict says faster, slower, succeeds more or less often only when that "
        f"interval excludes zero, with at least {stats.MIN_PAIRED_SEEDS} paired seeds; n.s.: "
        'the interval contains zero; "same ... on every seed": a zero difference on each seed. '
        f"Each learned policy's scripted teacher has its own row: {teachers}. The last column "
        "compares each learned policy, the same way, with its teacher and with its rival, the "
        "strongest scripted planner for its job: "
        + ", ".join(
            f"`{r}` for `{p}`" for p, r in LEARNED_RIVALS.items() if p in policies and r in policies
        )
        + "."
        + "".join(
            f" `{p}` is learned end to end and has no scripted teacher: it is compared with "
            f"`{BASELINE}` only."
            for p in LEARNED_END_TO_END
            if p in policies
        )
    )


def seeds_text(n_seeds: int, seeds: dict[str, Any] | None) -> str:
    """What the header says of the seeds: the run's secret ones, published after it (``seeds``:
    `swarmzoo.eval.secret_seeds.SecretSeeds.published`), or the public test seeds."""
    if seeds is None:
        return (
            f"Public held-out test seeds from {TEST_SEED_START:,}, up to {n_seeds} per row "
            "(each row's count is in its success column); every policy runs on the same seeds."
        )
    return (
        "Every party's policy ran in its own process (`swarmzoo.eval.party_process`). The "
        "seeds were secret during the run and are published after it: base "
        f"{seeds['base']}, salt `{seeds['salt']}` (each episode's seed and each party's "
        "derived from them by HMAC-SHA256, `swarmzoo.eval.secret_seeds`), up to "
        f"{n_seeds} per row (each row's count is in its success column); every policy runs on "
        "the same seeds. Replay: `swarmzoo-leaderboard --seed-base "
        f"{seeds['base']} --seed-salt {seeds['salt']}`."
    )


def render_markdown(
    rows: list[dict[str, Any]],
    suite: tuple[SuiteEntry, ...],
    n_seeds: int,
    policies: list[str],
    comparisons: dict[str, list[dict[str, Any]]] | None = None,
    seeds: dict[str, Any] | None = None,
) -> str:
    """``leaderboard.md``: summary matrix, chart link, how to read, one table per scenario;
    ``seeds``: the run's published secret seeds (None: the public test seeds)."""
    if comparisons is None:
        comparisons = all_comparisons(rows, suite)
    lines = [
        "# swarmzoo leaderboard",
        "",
        (
            "Generated by `swarmzoo-leaderboard` from the policy registry; do not edit by hand. "
            f"{seeds_text(n_seeds, seeds)} Planner CPU time depends on the machine, so it is in "
            "[`leaderboard_cpu.md`](leaderboard_cpu.md)."
        ),
        "",
        *render_summary(rows, suite, policies),
        "",
        f"![Success rate of every policy on every scenario]({CHART})",
        "",
        _how_to_read(policies),
    ]
    for entry in suite:
        srows = [r for r in rows if r["scenario"] == entry.scenario]
        lines += ["", *render_scenario(entry, srows, comparisons.get(entry.scenario, []))]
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
    seeds: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write the md/json/png files and the machine-dependent CPU table and timings; ``seeds``:
    the run's published secret seeds (``seed_base``, ``seed_salt``, ``seed_derivation`` in the
    JSON), None for the public test seeds (``test_seed_start``)."""
    out.mkdir(parents=True, exist_ok=True)
    comparisons = all_comparisons(rows, suite)
    seed_keys = (
        {"test_seed_start": TEST_SEED_START}
        if seeds is None
        else {f"seed_{k}": v for k, v in seeds.items()}
    )
    doc = {
        "generator": "swarmzoo-leaderboard",
        **seed_keys,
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
        render_markdown(rows, suite, n_seeds, policies, comparisons, seeds), encoding="utf-8"
    )
    paths["cpu"].write_text(render_cpu_markdown(timings, suite, policies), encoding="utf-8")
    paths["json"].write_text(dumps_json(json_safe(doc)) + "\n", encoding="utf-8")
    paths["timings"].write_text(json.dumps(json_safe({"rows": timings}), indent=1) + "\n")
    if chart:
        from swarmzoo.eval.plots import plot_leaderboard

        shown = [r for r in rows if not is_reference(r)]
        if any(r.get("aggregates") for r in shown):
            paths["png"] = plot_leaderboard(shown, out / CHART)
    return paths
