"""A tiny leaderboard: md + json written, rows per policy, bit-identical regeneration; the
Markdown's summary matrix, one table per scenario with its paired comparisons, the chart link."""

import json

import numpy as np
import pytest
from fake_records import record
from swarmzoo.envs.seeding import DEV_SEEDS, TEST_SEEDS
from swarmzoo.eval import leaderboard as lbm
from swarmzoo.eval import leaderboard_compare as cmp
from swarmzoo.eval import leaderboard_render as render
from swarmzoo.eval import leaderboard_runs as runs
from swarmzoo.eval import stats
from swarmzoo.eval.metrics import EPISODE_FIELDS
from swarmzoo.eval.secret_seeds import SecretSeeds

SECRET = SecretSeeds(base=7, salt="5a" * 16)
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
    "--seed-base",
    str(SECRET.base),
    "--seed-salt",
    SECRET.salt,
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
    assert "test_seed_start" not in doc
    assert (doc["seed_base"], doc["seed_salt"]) == (SECRET.base, SECRET.salt)
    assert doc["seed_derivation"] == SECRET.published()["derivation"]
    seeds = sorted(SECRET.episode_seeds("find_target_9x10", 2))
    rows = {r["policy"]: r for r in doc["rows"]}
    assert set(rows) == {"random", "gmp_paper"}
    for r in rows.values():
        assert r["scenario"] == "find_target_9x10"
        assert r["seeds"] == {"count": 2}
        assert r["aggregates"]["seeds"] == seeds
        assert "plan_cpu_ms" not in r["aggregates"]  # timings live in the timings file
    md = (a / "leaderboard.md").read_text()
    head = md.split("\n\n")[1]
    assert "secret during the run and are published after it" in head
    assert f"base {SECRET.base}, salt `{SECRET.salt}`" in head
    assert f"`swarmzoo-leaderboard --seed-base {SECRET.base} --seed-salt {SECRET.salt}`" in head
    section = md.split("## find_target_9x10\n")[1]
    assert "| gmp_paper |" in section and "| random |" in section
    # gmp_paper outranks random (sorted by success, then time).
    assert section.index("| gmp_paper |") < section.index("| random |")
    # The summary matrix: a paper reproduction, so gmp_paper is not bold; random a failure.
    summary = md.split("## ")[0]
    assert "`find_target_9x10`<br>paper reproduction (target published)" in summary
    assert "| gmp_paper | 2/2 · " in summary and "| random | 0/2 fail |" in summary
    assert "overlap" not in md  # claims rest on paired differences, not interval overlap
    for r in rows.values():  # per-episode results, for --render-only's paired comparisons
        eps = r["episodes"]
        assert set(eps) == set(EPISODE_FIELDS)
        assert eps["seed"] == seeds
        assert eps["fault"] == ["", ""] and eps["violation"] == ["", ""]
        assert "plan_cpu_ms" not in eps and "wall_s" not in eps
        assert all(len(v) == 2 for v in eps.values())
    assert rows["gmp_paper"]["episodes"]["success"] == [True, True]
    # random against the baseline, on the 2 seeds: no seed both succeeded, too few to call.
    (comp,) = doc["comparisons"]["find_target_9x10"]
    assert (comp["policy"], comp["baseline"], comp["roles"]) == (
        "random",
        "gmp_paper",
        ["vs_baseline"],
    )
    assert comp["mission_time_s"]["n"] == 0 and not comp["success"]["significant"]
    timings = json.loads((a / "leaderboard_timings.json").read_text())
    assert all(t["plan_cpu_ms"] > 0 for t in timings["rows"])


def test_crashing_policy_gets_an_error_row(monkeypatch, tmp_path):
    from swarmzoo.baselines import registry

    def broken(seed=0, **kw):
        raise RuntimeError("cannot build")

    monkeypatch.setitem(registry.POLICIES, "broken_policy", broken)
    suite = (runs.SuiteEntry("find_target_9x10", "t"),)
    rows, timings = runs.run_leaderboard(
        ["broken_policy", "random"], suite, 1, secret=None, workers=1, progress=False, max_steps=20
    )
    assert rows[0]["aggregates"] is None and "cannot build" in rows[0]["error"]
    assert rows[1]["aggregates"]["n_episodes"] == 1
    paths = render.write_leaderboard(
        tmp_path, rows, timings, suite, 1, ["broken_policy", "random"], chart=False
    )
    md = paths["md"].read_text()
    assert "| broken_policy | error: 1/1 episodes raised" in md
    assert "| broken_policy | error |" in md.split("## ")[0]  # the summary matrix says so


SEEDS = list(range(1_000_000, 1_000_020))
BASE_T = [20.0 + 0.5 * i for i in range(20)]  # gmp_paper's per-seed mission time


def _rec(policy, seed, t, *, collisions=0, crashed=0, failed=0, scenario="find_target_9x10"):
    ok = t is not None
    return record(
        policy,
        seed,
        t if ok else None,
        scenario=scenario,
        collisions=collisions,
        crashed=crashed,
        failed=failed,
    )


def _fake_row(policy, times, **kw):
    entry = runs.SuiteEntry(kw.pop("scenario", "find_target_9x10"), "t")
    recs = [_rec(policy, sd, t, scenario=entry.scenario, **kw) for sd, t in zip(SEEDS, times)]
    row, _ = runs.build_row(policy, entry, SEEDS, recs)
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
    comps = {(c["policy"], c["baseline"]): c for c in cmp.scenario_comparisons(rows)}
    others = [r["policy"] for r in rows if r["policy"] != "gmp_paper"]
    assert set(comps) == {(p, "gmp_paper") for p in others} | {
        ("learned_reassign", "learned_reassign_teacher"),
        ("learned_reassign", "auction_minmax_flyby"),
    }
    mm = comps[("gmp_minmax", "gmp_paper")]
    assert mm["roles"] == ["vs_baseline"] and mm["seeds"] == 20
    t = mm["mission_time_s"]
    assert t["estimate"] == pytest.approx(-3.0) and t["lo"] == pytest.approx(-3.0)
    assert t["hi"] == pytest.approx(-3.0) and t["n"] == 20 and t["significant"]
    lm = comps[("lawnmower", "gmp_paper")]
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
    assert glc["roles"] == ["vs_baseline", "learned_vs_teacher"]  # teacher == baseline
    assert glc["mission_time_s"]["estimate"] == pytest.approx(1.0)
    assert glc["mission_time_s"]["significant"]

    # One table for the scenario: every row with its comparison against gmp_paper.
    entry = runs.SuiteEntry("find_target_9x10", "t")
    lines = render.render_scenario(entry, rows, list(comps.values()))
    table = [ln for ln in lines if ln.startswith("| ")]
    assert len(table) == 1 + len(rows)  # header + one line per row
    assert all("overlap" not in ln for ln in lines)

    def cells(pol):
        line = next(ln for ln in table if ln.startswith(f"| {pol} |"))
        return dict(zip(render.COLUMNS, (c.strip() for c in line.strip("|").split("|"))))

    dt, ds, verdict = render.COLUMNS[-4:-1]
    lawn = cells("lawnmower")  # the lowest IQM, yet not significantly faster
    assert lawn["success [95% CI]"].startswith("18/20: 90% [")
    assert lawn[dt].endswith("(18)") and lawn[ds].startswith("-10% [")
    assert "faster" not in lawn[verdict] and "time n.s." in lawn[verdict]
    best_mm = cells("gmp_minmax")
    assert best_mm[dt] == "-3.0 [-3.0, -3.0] (20)"
    assert best_mm[verdict] == "**faster**; same outcome on every seed"
    assert cells("gmp_paper")[verdict] == "reference"
    glc_cells = cells("gmp_learned_controller")
    assert glc_cells[verdict].startswith("**slower**")
    assert glc_cells["vs teacher / rival (paired)"] == "gmp_paper is its teacher: the Δ columns"
    learned = cells("learned_reassign")["vs teacher / rival (paired)"].split("<br>")
    assert learned[0].startswith("vs learned_reassign_teacher (teacher): Δ time +0.0 [")
    assert "time n.s." in learned[0] or "same time on every seed" in learned[0]
    assert learned[1].startswith("vs auction_minmax_flyby (rival): Δ time -2.0 [")
    assert learned[1].endswith("**faster**; same outcome on every seed")


def test_comparison_edge_cases():
    base = _fake_row("gmp_paper", BASE_T)
    # No seed on which both succeeded.
    none = cmp.paired_comparison(_fake_row("gmp_minmax", [None] * 20), base, ["vs_baseline"])
    assert none["mission_time_s"]["n"] == 0
    assert cmp.time_cell(none) == "n/a (0)"
    assert cmp.verdict(none) == "no seed both succeeded; **succeeds less often**"
    assert cmp.success_cell(none) == "-100% [-100%, -100%] (20)"
    # Too few paired seeds: a constant shift on 3 seeds is not called.
    few = cmp.paired_comparison(
        _fake_row("gmp_minmax", [t - 3 if i < 3 else None for i, t in enumerate(BASE_T)]),
        base,
        ["vs_baseline"],
    )
    assert few["mission_time_s"]["n"] == 3 and not few["mission_time_s"]["significant"]
    assert cmp.time_verdict(few) == "time: too few paired seeds (< 5)"
    # A missing or erroring row is skipped; the baseline missing skips the baseline pairs.
    err = {
        "policy": "gmp_minmax",
        "scenario": "find_target_9x10",
        "aggregates": None,
        "error": "x",
        "seeds": {"start": SEEDS[0], "count": 20},
    }
    assert cmp.scenario_comparisons([base, err]) == []
    assert cmp.scenario_comparisons([_fake_row("gmp_minmax", BASE_T)]) == []
    # Rows from an older leaderboard.json (no per-episode results) cannot be compared.
    old = {k: v for k, v in _fake_row("gmp_minmax", BASE_T).items() if k != "episodes"}
    with pytest.raises(ValueError, match="per-episode"):
        cmp.scenario_comparisons([base, old])


def test_best_is_the_highest_success_then_the_lower_iqm():
    rows = _fake_rows()
    # lawnmower has the lowest IQM but fails on two seeds: gmp_minmax (20/20, 3 s faster) is best.
    assert cmp.best_policies(rows) == {"gmp_minmax"}
    # Ties on both are all best; no success at all: no best.
    twins = [_fake_row("gmp_paper", BASE_T), _fake_row("gmp_minmax", BASE_T)]
    assert cmp.best_policies(twins) == {"gmp_paper", "gmp_minmax"}
    assert cmp.best_policies([_fake_row("random", [None] * 20)]) == set()


def test_collision_and_drones_lost_columns(tmp_path):
    rows = _fake_rows()
    rows.append(_fake_row("random", BASE_T[:19] + [None], collisions=0, failed=1))
    rows.append(_fake_row("mappo_e2e", [None] * 20))  # never succeeds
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
    paths = render.write_leaderboard(tmp_path, rows, timings, suite, 20, pols, chart=False)
    md = paths["md"].read_text()
    header = next(ln for ln in md.splitlines() if ln.startswith("| policy | success"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    assert cols == list(render.COLUMNS)

    section = md.split("## find_target_9x10\n")[1].splitlines()

    def cells(pol):
        line = next(ln for ln in section if ln.startswith(f"| {pol} |"))
        return dict(zip(cols, (c.strip() for c in line.strip("|").split("|"))))

    glc = cells("gmp_learned_controller")
    assert glc["collision episodes [95% CI]"] == "100% [84%, 100%]"
    assert glc["drones lost (crashed, +fault)"] == "1.00"
    rnd = cells("random")
    assert rnd["collision episodes [95% CI]"] == "0% [0%, 16%]"
    assert rnd["drones lost (crashed, +fault)"] == "0.00 (+1.00 fault)"
    assert cells("learned_reassign_teacher")["success [95% CI]"] == "20/20: 100% [84%, 100%]"
    assert cells("random")["success [95% CI]"].startswith("19/20: 95% [")
    assert cells("mappo_e2e")["success [95% CI]"] == "0/20 fail: 0% [0%, 16%]"  # a failure
    assert cells("mappo_e2e")["mission time IQM (s) [CI]"] == "n/a"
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
        c["policy"] for c in cmp.scenario_comparisons(rows)
    ]
    # --render-only recomputes the comparisons from the stored episodes: identical files.
    first = {n: (tmp_path / n).read_bytes() for n in ("leaderboard.md", "leaderboard.json")}
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 0
    for n, b in first.items():
        assert (tmp_path / n).read_bytes() == b, n


RANDOM_TARGET = "find_target_20x20_random_target"  # a Find Target row whose target is drawn


def test_markdown_opens_with_the_summary_and_links_the_chart():
    first = _fake_rows()
    for r in first:
        r["scenario"] = RANDOM_TARGET
    # On explore_20x30 every row flies gmp_paper's times (all tied) but gmp_minmax never succeeds.
    second = [
        _fake_row(r["policy"], [None] * 20 if r["policy"] == "gmp_minmax" else BASE_T)
        for r in first
    ]
    for r in second:
        r["scenario"] = "explore_20x30"
    suite = tuple(e for e in lbm.SUITE if e.scenario in (RANDOM_TARGET, "explore_20x30"))
    suite = tuple(sorted(suite, key=lambda e: e.scenario != RANDOM_TARGET))
    pols = [r["policy"] for r in first] + ["random"]  # random did not run
    md = render.render_markdown(first + second, suite, 20, pols)
    head, *sections = md.split("\n## ")
    lines = head.splitlines()
    assert lines[0] == "# swarmzoo leaderboard"
    assert "Public held-out test seeds from 1,000,000" in head  # no secret seeds given
    assert "paper reproduction" not in head  # neither scenario publishes its target
    # The summary matrix comes first, then the rule under it, then the chart.
    top = lines.index(f"| policy | `{RANDOM_TARGET}` | `explore_20x30` |")
    chart = lines.index("![Success rate of every policy on every scenario](leaderboard.png)")
    assert top <= 5 and top < chart <= top + len(pols) + 6
    assert "highest success rate, ties broken by the lower mission-time IQM" in head
    matrix = {
        ln.split(" | ")[0][2:]: [c.strip() for c in ln.strip("| ").split(" | ")[1:]]
        for ln in lines[top + 2 : top + 2 + len(pols)]
    }
    assert set(matrix) == set(pols)
    iqm = stats.iqm([t - 3.0 for t in BASE_T])
    assert matrix["gmp_minmax"][0] == f"**20/20 · {iqm:.1f} s**"  # the best on the random target
    assert matrix["gmp_minmax"][1] == "0/20 fail"  # a 0% row is a failure, not a time
    assert matrix["lawnmower"][0].startswith("18/20 · ")  # the lowest IQM, but not the best
    assert not matrix["lawnmower"][0].startswith("**")
    assert matrix["random"] == ["not run", "not run"]
    bold = {p for p, c in matrix.items() if c[1].startswith("**")}  # ties: all the tied rows
    assert bold == {r["policy"] for r in second if r["policy"] != "gmp_minmax"}
    # One section and one table per scenario, in suite order.
    assert [sec.split("\n", 1)[0] for sec in sections] == [e.scenario for e in suite]
    for sec in sections:
        headers = [ln for ln in sec.splitlines() if ln.startswith("| policy |")]
        assert headers == ["| " + " | ".join(render.COLUMNS) + " |"]
        assert len([ln for ln in sec.splitlines() if ln.startswith("| ")]) == 1 + len(first)


def test_render_only_refuses_rows_without_episodes(tmp_path, capsys):
    suite = (runs.SuiteEntry("find_target_9x10", "t"),)
    rows = [_fake_row("gmp_paper", BASE_T), _fake_row("gmp_minmax", BASE_T)]
    render.write_leaderboard(
        tmp_path, rows, [], suite, 20, ["gmp_paper", "gmp_minmax"], chart=False
    )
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
    assert len(runs.seeds_for(big, 20)) == big.max_seeds < 20
    assert all(s in TEST_SEEDS for s in runs.seeds_for(big, 20))
    assert max(DEV_SEEDS) < runs.TEST_SEED_START
    secret = runs.seeds_for(big, 20, SECRET)
    assert secret == SECRET.episode_seeds(big.scenario, big.max_seeds)
    assert not any(s in TEST_SEEDS or s in DEV_SEEDS for s in secret)


def test_noninferiority_against_the_teacher():
    teacher = _fake_row("learned_reassign_teacher", BASE_T)

    def against(shift):
        rng = np.random.default_rng(0)
        ts = [t + shift + float(rng.normal(0, 0.5)) for t in BASE_T]
        return cmp.paired_comparison(
            _fake_row("learned_reassign", ts), teacher, ["learned_vs_teacher"]
        )

    near = against(1.0)  # 1 s slower on average: interval well below the 3 s margin
    assert near["mission_time_s"]["hi"] < cmp.NONINFERIORITY_MARGIN_S
    assert cmp.noninferiority_verdict(near).startswith("**non-inferior** at 3 s")
    assert cmp.verdict(near).endswith(cmp.noninferiority_verdict(near))
    far = against(3.2)  # the interval reaches past the margin
    assert far["mission_time_s"]["hi"] >= cmp.NONINFERIORITY_MARGIN_S
    assert cmp.noninferiority_verdict(far).startswith("non-inferiority at 3 s not shown")
    # Only a comparison with the teacher gets the verdict.
    vs_base = cmp.paired_comparison(_fake_row("learned_reassign", BASE_T), teacher, ["vs_baseline"])
    assert "non-inferior" not in cmp.verdict(vs_base)
