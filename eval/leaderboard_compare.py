"""The leaderboard's comparisons: paired per-seed differences, their verdicts, and the ranking.

Every policy runs on the same seeds, so a comparison of policy B with policy A is paired per
seed (`paired_comparison`): the mean over seeds of ``B - A`` in mission time (over the seeds
where both succeeded) and in success (over all of them), each with a percentile-bootstrap 95%
interval over seeds (`swarmzoo.eval.stats`). A verdict (`time_verdict`, `success_verdict`) says
"faster", "slower", "succeeds more/less often" only when that interval excludes zero with at
least `swarmzoo.eval.stats.MIN_PAIRED_SEEDS` paired seeds. Per scenario (`scenario_comparisons`)
every row is compared with `BASELINE`, each learned policy also with its scripted teacher and
its rival (`LEARNED_TEACHERS`, `LEARNED_RIVALS`); against its teacher a learned policy also gets
a non-inferiority verdict (`noninferiority_verdict`, margin `NONINFERIORITY_MARGIN_S`).

The ranking (`sort_key`, `best_policies`) orders rows by success, then by mission-time IQM; it is
a reading order, not a claim that one row beats another. Only rows that `ranks` are ranked and
compared: a reference row (`REFERENCE_LABELS`: the oracle that flies to a published target) is
shown for scale, and a row with a violation (an episode whose success the judge refused,
`swarmzoo.eval.metrics.EpisodeRecord.violation`) is shown as such, never ranked, bold or given a
verdict.
"""

from __future__ import annotations

import math
from typing import Any

from swarmzoo.eval import stats
from swarmzoo.eval.leaderboard_runs import ORACLE, SuiteEntry

#: The reference policy: every other row is compared with it, seed by seed.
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
#: A learned policy is non-inferior to its teacher in mission time when the paired interval of
#: its per-seed difference lies below this margin (s): at most this much slower, at 95%.
NONINFERIORITY_MARGIN_S = 3.0
#: Learned policies without a scripted teacher (end to end): compared with `BASELINE` only.
LEARNED_END_TO_END: tuple[str, ...] = ("mappo_e2e",)
#: What a comparison role means, as the per-scenario tables say it: the baseline, a learned
#: policy's scripted teacher (`LEARNED_TEACHERS`), its rival (`LEARNED_RIVALS`).
ROLE_LABELS = {
    "vs_baseline": "reference",
    "learned_vs_teacher": "teacher",
    "learned_vs_rival": "rival",
}


#: Reference rows: shown beside the lower bound for scale, never ranked nor compared.
REFERENCE_LABELS = {ORACLE: "oracle: flies to the published target"}


def is_reference(row: dict[str, Any]) -> bool:
    """Whether ``row`` is a reference row (`REFERENCE_LABELS`)."""
    return row["policy"] in REFERENCE_LABELS


def episode_notes(row: dict[str, Any], field: str) -> list[tuple[int, str]]:
    """``(seed, reason)`` of the episodes of ``row`` whose ``field`` (``"fault"`` or
    ``"violation"``) is set, in seed order; none for rows written before the field existed."""
    eps = row.get("episodes") or {}
    return [(int(sd), str(v)) for sd, v in zip(eps.get("seed", []), eps.get(field, [])) if v]


def has_violation(row: dict[str, Any]) -> bool:
    """Whether some episode of ``row`` is a violation."""
    return bool(episode_notes(row, "violation"))


def ranks(row: dict[str, Any]) -> bool:
    """Whether ``row`` is ranked and compared: it ran, is no reference and has no violation."""
    return row.get("aggregates") is not None and not is_reference(row) and not has_violation(row)


def violation_rows(rows: list[dict[str, Any]]) -> list[str]:
    """One line per row with a violation: policy, scenario, how many episodes, the first."""
    out = []
    for r in rows:
        notes = episode_notes(r, "violation")
        if notes:
            seed, why = notes[0]
            out.append(
                f"{r['policy']} on {r['scenario']}: {len(notes)} episode(s); seed {seed}: {why}"
            )
    return out


def fault_notes(rows: list[dict[str, Any]]) -> list[str]:
    """``"`policy` seed S: reason"`` for every faulted episode of ``rows`` (rows in order)."""
    return [
        f"`{r['policy']}` seed {sd}: {why}" for r in rows for sd, why in episode_notes(r, "fault")
    ]


def estimate(row: dict[str, Any], *path: str) -> float:
    """``row["aggregates"][path...]`` as a float (NaN when absent or None)."""
    x: Any = row.get("aggregates")
    for p in path:
        if not isinstance(x, dict):
            return math.nan
        x = x.get(p)
    return math.nan if x is None else float(x)


def _iqm(row: dict[str, Any]) -> float:
    t = estimate(row, "mission_time_s", "iqm", "estimate")
    return t if math.isfinite(t) else math.inf


def sort_key(row: dict[str, Any]) -> tuple:
    """Ranked rows first (higher success, then lower mission time IQM, then name); then rows
    with a violation, then errors, then reference rows."""
    if row.get("aggregates") is None:
        return (2, 0.0, math.inf, row["policy"])
    group = 3 if is_reference(row) else 1 if has_violation(row) else 0
    return (group, -estimate(row, "success", "estimate"), _iqm(row), row["policy"])


def best_policies(rows: list[dict[str, Any]]) -> set[str]:
    """The best rows of one scenario: the highest success, ties broken by the lower
    mission-time IQM; every row still tied is best. None when no ranked row succeeded."""
    ok = [r for r in rows if ranks(r)]
    ok = [r for r in ok if estimate(r, "success", "estimate") > 0]
    if not ok:
        return set()
    top = min(sort_key(r)[:3] for r in ok)
    return {r["policy"] for r in ok if sort_key(r)[:3] == top}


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


def scenario_comparisons(
    rows: list[dict[str, Any]], baseline: str = BASELINE
) -> list[dict[str, Any]]:
    """The paired comparisons of one scenario's rows (see `paired_comparison`).

    Every row against ``baseline`` (role ``vs_baseline``), in the order of ``rows``; then each
    learned policy (`LEARNED_TEACHERS`) against its scripted teacher and (`LEARNED_RIVALS`)
    against the strongest scripted planner for its job. Rows that are missing, raised, are
    references or hold a violation (`ranks`) are skipped; a pair asked for by several roles is
    compared once, with all its roles.
    """
    ok = {r["policy"]: r for r in rows if ranks(r)}
    wanted: list[tuple[str, str, str]] = [(p, baseline, "vs_baseline") for p in ok]
    wanted += [(p, t, "learned_vs_teacher") for p, t in LEARNED_TEACHERS.items()]
    wanted += [(p, r, "learned_vs_rival") for p, r in LEARNED_RIVALS.items()]
    pairs: dict[tuple[str, str], list[str]] = {}
    for pol, base, role in wanted:
        if pol != base and pol in ok and base in ok:
            pairs.setdefault((pol, base), []).append(role)
    return [paired_comparison(ok[p], ok[b], roles) for (p, b), roles in pairs.items()]


def all_comparisons(
    rows: list[dict[str, Any]], suite: tuple[SuiteEntry, ...]
) -> dict[str, list[dict[str, Any]]]:
    """``scenario -> scenario_comparisons`` for every suite entry (suite order)."""
    return {
        e.scenario: scenario_comparisons([r for r in rows if r["scenario"] == e.scenario])
        for e in suite
    }


def time_verdict(c: dict[str, Any]) -> str:
    """The mission-time verdict of a comparison: a claim only when the paired interval
    excludes zero (with enough paired seeds)."""
    d = c["mission_time_s"]
    if d["n"] == 0:
        return "no seed both succeeded"
    if d["lo"] == d["hi"] == 0.0:
        return "same time on every seed"
    if d["significant"]:
        return "**faster**" if d["estimate"] < 0 else "**slower**"
    if d["n"] < stats.MIN_PAIRED_SEEDS:
        return f"time: too few paired seeds (< {stats.MIN_PAIRED_SEEDS})"
    return "time n.s."


def success_verdict(c: dict[str, Any]) -> str:
    """The success verdict of a comparison (the same rule as `time_verdict`)."""
    d = c["success"]
    if d["lo"] == d["hi"] == 0.0:
        return "same outcome on every seed"
    if d["significant"]:
        return "**succeeds more often**" if d["estimate"] > 0 else "**succeeds less often**"
    if d["n"] < stats.MIN_PAIRED_SEEDS:
        return f"success: too few seeds (< {stats.MIN_PAIRED_SEEDS})"
    return "success n.s."


def time_cell(c: dict[str, Any]) -> str:
    """``"-5.2 [-5.8, -4.7] (20)"``: mean per-seed mission-time difference in s, its interval
    and the seeds both succeeded on."""
    d = c["mission_time_s"]
    if d["n"] == 0:
        return "n/a (0)"
    return f"{d['estimate']:+.1f} [{d['lo']:+.1f}, {d['hi']:+.1f}] ({d['n']})"


def success_cell(c: dict[str, Any]) -> str:
    """``"-10% [-25%, +0%] (20)"``: success-rate difference, its interval and the seeds."""
    d = c["success"]
    return f"{d['estimate']:+.0%} [{d['lo']:+.0%}, {d['hi']:+.0%}] ({d['n']})"


def noninferiority_verdict(c: dict[str, Any]) -> str:
    """Against a teacher: whether the paired mission-time interval's upper end lies below
    `NONINFERIORITY_MARGIN_S` (with enough paired seeds)."""
    d, m = c["mission_time_s"], NONINFERIORITY_MARGIN_S
    if d["n"] < stats.MIN_PAIRED_SEEDS:
        return f"non-inferiority at {m:g} s: too few paired seeds"
    if d["hi"] < m:
        return f"**non-inferior** at {m:g} s (upper end {d['hi']:+.1f} s)"
    return f"non-inferiority at {m:g} s not shown (upper end {d['hi']:+.1f} s)"


def verdict(c: dict[str, Any]) -> str:
    """Both verdicts of a comparison, time first; against a teacher, the non-inferiority one
    too (`noninferiority_verdict`)."""
    out = f"{time_verdict(c)}; {success_verdict(c)}"
    if "learned_vs_teacher" in c.get("roles", ()):
        out += f"; {noninferiority_verdict(c)}"
    return out


def comparison_text(c: dict[str, Any]) -> str:
    """A whole comparison in one table cell: who, why, both differences and the verdict."""
    why = ", ".join(ROLE_LABELS[r] for r in c["roles"])
    return (
        f"vs {c['baseline']} ({why}): Δ time {time_cell(c)} s, Δ success {success_cell(c)}: "
        f"{verdict(c)}"
    )
