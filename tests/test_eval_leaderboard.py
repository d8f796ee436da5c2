"""A tiny leaderboard: md + json written, rows per policy, bit-identical regeneration."""

import json
import math

import pytest
from swarmzoo.eval import leaderboard as lbm
from swarmzoo.eval.metrics import EpisodeRecord

ARGS = [
    "--seeds",
    "2",
    "--policies",
    "random",
    "gmp_paper",
    "--scenarios",
    "find_target_9x10",
    "--workers",
    "1",
    "--no-progress",
    "--no-chart",
]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    a = tmp_path_factory.mktemp("a")
    b = tmp_path_factory.mktemp("b")
    assert lbm.main(ARGS + ["--out", str(a)]) == 0
    assert lbm.main(ARGS + ["--out", str(b)]) == 0
    return a, b


def test_tiny_leaderboard_is_bit_identical(two_runs):
    a, b = two_runs
    for name in ("leaderboard.md", "leaderboard.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_tiny_leaderboard_content(two_runs):
    a, _ = two_runs
    doc = json.loads((a / "leaderboard.json").read_text())
    assert doc["test_seed_start"] == lbm.TEST_SEED_START == 1_000_000
    rows = {r["policy"]: r for r in doc["rows"]}
    assert set(rows) == {"random", "gmp_paper"}
    for r in rows.values():
        assert r["scenario"] == "find_target_9x10"
        assert r["seeds"] == {"start": 1_000_000, "count": 2}
        assert r["aggregates"]["seeds"] == [1_000_000, 1_000_001]
        assert "plan_cpu_ms" not in r["aggregates"]  # timings live in the timings file
    md = (a / "leaderboard.md").read_text()
    assert "## find_target_9x10" in md and "| gmp_paper |" in md and "| random |" in md
    # gmp_paper outranks random (sorted by success, then time).
    assert md.index("| gmp_paper |") < md.index("| random |")
    assert "Fastest by mission-time IQM: gmp_paper (the baseline)." in md
    assert "overlap" not in md  # claims rest on paired differences, not interval overlap
    for r in rows.values():  # per-episode results, for --render-only's paired comparisons
        eps = r["episodes"]
        assert set(eps) == set(lbm.EPISODE_FIELDS)
        assert eps["seed"] == [1_000_000, 1_000_001]
        assert "plan_cpu_ms" not in eps and "wall_s" not in eps
        assert all(len(v) == 2 for v in eps.values())
    assert rows["gmp_paper"]["episodes"]["success"] == [True, True]
    assert doc["comparisons"] == {"find_target_9x10": []}  # only the baseline and random
    timings = json.loads((a / "leaderboard_timings.json").read_text())
    assert all(t["plan_cpu_ms"] > 0 for t in timings["rows"])


def test_crashing_policy_gets_an_error_row(monkeypatch, tmp_path):
    from swarmzoo.baselines import registry

    def broken(seed=0, **kw):
        raise RuntimeError("cannot build")

    monkeypatch.setitem(registry.POLICIES, "broken_policy", broken)
    suite = (lbm.SuiteEntry("find_target_9x10", "t"),)
    rows, timings = lbm.run_leaderboard(
        ["broken_policy", "random"], suite, 1, workers=1, progress=False, max_steps=20
    )
    assert rows[0]["aggregates"] is None and "cannot build" in rows[0]["error"]
    assert rows[1]["aggregates"]["n_episodes"] == 1
    paths = lbm.write_leaderboard(
        tmp_path, rows, timings, suite, 1, ["broken_policy", "random"], chart=False
    )
    assert "error: 1/1 episodes raised" in paths["md"].read_text()


SEEDS = list(range(1_000_000, 1_000_020))
BASE_T = [20.0 + 0.5 * i for i in range(20)]  # gmp_paper's per-seed mission time


def _rec(policy, seed, t, *, collisions=0, crashed=0, failed=0, scenario="find_target_9x10"):
    ok = t is not None
    return EpisodeRecord(
        policy=policy,
        scenario=scenario,
        seed=seed,
        success=ok,
        mission_time_s=t if ok else math.nan,
        time_to_find_s=t / 2 if ok else math.nan,
        coverage=0.5,
        path_length_m=10.0,
        collisions=collisions,
        plan_cpu_ms=1.0,
        steps=100,
        n_agents=3,
        lower_bound_s=5.0,
        wall_s=0.1,
        drones_lost=crashed + failed,
        drones_crashed=crashed,
        drones_failed=failed,
    )


def _fake_row(policy, times, **kw):
    entry = lbm.SuiteEntry(kw.pop("scenario", "find_target_9x10"), "t")
    recs = [_rec(policy, sd, t, scenario=entry.scenario, **kw) for sd, t in zip(SEEDS, times)]
    row, _ = lbm.build_row(policy, entry, SEEDS, recs)
    return row


def _fake_rows():
    return [
        _fake_row("gmp_paper", BASE_T),
        _fake_row("gmp_minmax", [t - 3.0 for t in BASE_T]),  # 3 s faster on every seed
        # The lowest IQM (5 s faster on most seeds; the IQM trims the 4 slow outliers), yet the
        # paired mean difference is about +0.6 s and not significant; fails on two seeds.
        _fake_row(
            "lawnmower",
            [
                None if i in (3, 4) else (t + 20.0 if i >= 16 else t - 5.0)
                for i, t in enumerate(BASE_T)
            ],
        ),
        _fake_row("learned_reassign", [t + 2.0 for t in BASE_T]),
        _fake_row("learned_reassign_teacher", [t + 2.0 for t in BASE_T]),
        _fake_row("auction_minmax_flyby", [t + 4.0 for t in BASE_T]),
        _fake_row("gmp_learned_controller", [t + 1.0 for t in BASE_T], collisions=1, crashed=1),
    ]


def test_paired_comparisons_from_fake_records():
    rows = _fake_rows()
    comps = {(c["policy"], c["baseline"]): c for c in lbm.scenario_comparisons(rows)}
    assert set(comps) == {
        ("lawnmower", "gmp_paper"),
        ("gmp_minmax", "gmp_paper"),
        ("learned_reassign", "learned_reassign_teacher"),
        ("learned_reassign", "gmp_paper"),
        ("learned_reassign", "auction_minmax_flyby"),
        ("gmp_learned_controller", "gmp_paper"),
    }
    mm = comps[("gmp_minmax", "gmp_paper")]
    assert mm["roles"] == ["best_minmax"] and mm["seeds"] == 20
    t = mm["mission_time_s"]
    assert t["estimate"] == pytest.approx(-3.0) and t["lo"] == pytest.approx(-3.0)
    assert t["hi"] == pytest.approx(-3.0) and t["n"] == 20 and t["significant"]
    lm = comps[("lawnmower", "gmp_paper")]
    assert lm["roles"] == ["fastest"]
    assert lm["mission_time_s"]["n"] == 18 and not lm["mission_time_s"]["significant"]
    assert lm["mission_time_s"]["lo"] < 0 < lm["mission_time_s"]["hi"]
    assert lm["success"]["estimate"] == pytest.approx(-0.1) and lm["success"]["n"] == 20
    lr = comps[("learned_reassign", "learned_reassign_teacher")]
    assert lr["roles"] == ["learned_vs_teacher"]
    assert lr["mission_time_s"]["estimate"] == pytest.approx(0.0)
    assert not lr["mission_time_s"]["significant"]
    rival = comps[("learned_reassign", "auction_minmax_flyby")]
    assert rival["roles"] == ["learned_vs_rival"]
    assert rival["mission_time_s"]["estimate"] == pytest.approx(-2.0)
    assert rival["mission_time_s"]["significant"]
    glc = comps[("gmp_learned_controller", "gmp_paper")]
    assert glc["roles"] == ["learned_vs_teacher", "learned_vs_baseline"]  # teacher == baseline
    assert glc["mission_time_s"]["estimate"] == pytest.approx(1.0)
    assert glc["mission_time_s"]["significant"]

    lines = lbm.compare(rows)
    assert len(lines) == 6 and all("overlap" not in ln for ln in lines)
    fastest = next(ln for ln in lines if ln.startswith("Fastest by mission-time IQM:"))
    assert "lawnmower vs gmp_paper, paired per seed" in fastest
    assert "over the 18 seeds both succeeded on, not significant" in fastest
    assert "faster" not in fastest and "shorter" not in fastest
    assert "success rate -10% [" in fastest
    best_mm = next(ln for ln in lines if ln.startswith("Best min-max planner"))
    assert "mission time gmp_minmax - gmp_paper -3.0 s [-3.0, -3.0] over the 20 seeds" in best_mm
    assert "so gmp_minmax is faster" in best_mm
    assert "(the same outcome on every seed)" in best_mm
    glc_line = next(ln for ln in lines if "gmp_learned_controller vs" in ln)
    assert glc_line.startswith(
        "Learned policy vs its scripted teacher; learned policy vs "
        "gmp_paper: gmp_learned_controller vs gmp_paper"
    )
    assert "so gmp_learned_controller is slower" in glc_line


def test_comparison_edge_cases():
    base = _fake_row("gmp_paper", BASE_T)
    # No seed on which both succeeded.
    none = lbm.paired_comparison(_fake_row("gmp_minmax", [None] * 20), base, ["best_minmax"])
    assert none["mission_time_s"]["n"] == 0
    assert "no seed on which both succeeded" in lbm.comparison_line(none)
    assert "so gmp_minmax succeeds less often" in lbm.comparison_line(none)
    # Too few paired seeds: a constant shift on 3 seeds is not called.
    few = lbm.paired_comparison(
        _fake_row("gmp_minmax", [t - 3 if i < 3 else None for i, t in enumerate(BASE_T)]),
        base,
        ["best_minmax"],
    )
    assert few["mission_time_s"]["n"] == 3 and not few["mission_time_s"]["significant"]
    assert "too few paired seeds to call" in lbm.comparison_line(few)
    # A missing or erroring row is skipped; the baseline missing skips fastest/min-max.
    err = {
        "policy": "gmp_minmax",
        "scenario": "find_target_9x10",
        "aggregates": None,
        "error": "x",
        "seeds": {"start": SEEDS[0], "count": 20},
    }
    assert lbm.scenario_comparisons([base, err]) == []
    assert lbm.scenario_comparisons([_fake_row("gmp_minmax", BASE_T)]) == []
    # Rows from an older leaderboard.json (no per-episode results) cannot be compared.
    old = {k: v for k, v in _fake_row("gmp_minmax", BASE_T).items() if k != "episodes"}
    with pytest.raises(ValueError, match="per-episode"):
        lbm.scenario_comparisons([base, old])


def test_collision_and_drones_lost_columns(tmp_path):
    rows = _fake_rows()
    rows.append(_fake_row("random", BASE_T[:19] + [None], collisions=0, failed=1))
    suite = tuple(e for e in lbm.SUITE if e.scenario == "find_target_9x10")
    timings = [
        {
            "policy": r["policy"],
            "scenario": r["scenario"],
            "plan_cpu_ms": 1.0,
            "episode_wall_s": 0.1,
        }
        for r in rows
    ]
    pols = [r["policy"] for r in rows]
    paths = lbm.write_leaderboard(tmp_path, rows, timings, suite, 20, pols, chart=False)
    md = paths["md"].read_text()
    header = next(ln for ln in md.splitlines() if ln.startswith("| policy |"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    assert cols == list(lbm.COLUMNS)

    def cells(pol):
        line = next(ln for ln in md.splitlines() if ln.startswith(f"| {pol} |"))
        return dict(zip(cols, (c.strip() for c in line.strip("|").split("|"))))

    glc = cells("gmp_learned_controller")
    assert glc["collision episodes [95% CI]"] == "100% [84%, 100%]"
    assert glc["drones lost (crashed, +fault)"] == "1.00"
    rnd = cells("random")
    assert rnd["collision episodes [95% CI]"] == "0% [0%, 16%]"
    assert rnd["drones lost (crashed, +fault)"] == "0.00 (+1.00 fault)"
    assert cells("learned_reassign_teacher")["seeds"] == "20"
    for words in (
        "paired per seed",
        "Wilson",
        "A crashed drone fails the mission",
        "learned_reassign_teacher",
        "scripted teacher",
    ):
        assert words in md.split("## ")[0], words
    doc = json.loads(paths["json"].read_text())
    assert [c["policy"] for c in doc["comparisons"]["find_target_9x10"]] == [
        c["policy"] for c in lbm.scenario_comparisons(rows)
    ]
    # --render-only recomputes the comparisons from the stored episodes: identical files.
    first = {n: (tmp_path / n).read_bytes() for n in ("leaderboard.md", "leaderboard.json")}
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 0
    for n, b in first.items():
        assert (tmp_path / n).read_bytes() == b, n


def test_render_only_refuses_rows_without_episodes(tmp_path, capsys):
    suite = (lbm.SuiteEntry("find_target_9x10", "t"),)
    rows = [_fake_row("gmp_paper", BASE_T), _fake_row("gmp_minmax", BASE_T)]
    lbm.write_leaderboard(tmp_path, rows, [], suite, 20, ["gmp_paper", "gmp_minmax"], chart=False)
    doc = json.loads((tmp_path / "leaderboard.json").read_text())
    for r in doc["rows"]:
        del r["episodes"]
    (tmp_path / "leaderboard.json").write_text(json.dumps(doc))
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 1
    assert "regenerate" in capsys.readouterr().err


def test_cpu_lives_outside_the_reproducible_files(two_runs):
    a, _ = two_runs
    md = (a / "leaderboard.md").read_text()
    assert "CPU" not in md.split("## ")[1]  # no CPU column in the tables
    assert "leaderboard_cpu.md" in md
    timings = json.loads((a / "leaderboard_timings.json").read_text())["rows"]
    cpu_md = (a / "leaderboard_cpu.md").read_text()
    for t in timings:
        row = next(line for line in cpu_md.splitlines() if line.startswith(f"| {t['policy']} |"))
        assert f"{t['plan_cpu_ms']:,.1f}" in row


def test_render_only_reproduces_the_files(two_runs, tmp_path):
    a, _ = two_runs
    for name in ("leaderboard.json", "leaderboard_timings.json"):
        (tmp_path / name).write_bytes((a / name).read_bytes())
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 0
    for name in ("leaderboard.md", "leaderboard.json", "leaderboard_cpu.md"):
        assert (tmp_path / name).read_bytes() == (a / name).read_bytes(), name
    assert lbm.main(["--render-only", "--out", str(tmp_path / "missing")]) == 1


def test_seeds_for_caps_the_large_swarm():
    big = next(e for e in lbm.SUITE if e.scenario == "explore_swarm_64")
    assert len(lbm.seeds_for(big, 20)) == big.max_seeds < 20
    assert all(s >= lbm.TEST_SEED_START for s in lbm.seeds_for(big, 20))
    assert max(lbm.DEV_SEEDS) < lbm.TEST_SEED_START
