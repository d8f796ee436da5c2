"""The leaderboard's protocol: isolated runs only, secret seeds recorded and reused by
``--update``, faults listed, violations and the oracle shown but never ranked, exit code 3."""

from __future__ import annotations

import json

import pytest
from fake_records import record
from swarmzoo.eval import leaderboard as lbm
from swarmzoo.eval import leaderboard_compare as cmp
from swarmzoo.eval import leaderboard_render as render
from swarmzoo.eval import leaderboard_runs as runs
from swarmzoo.eval.formatting import json_safe
from swarmzoo.eval.secret_seeds import SecretSeeds

SCENARIO = "find_target_9x10"  # publishes its target
OPEN = "find_target_20x20_random_target"  # draws its target per seed
SECRET = SecretSeeds(base=11, salt="c3" * 16)
TINY = ["--seeds", "2", "--max-steps", "30", "--workers", "1", "--no-progress", "--no-chart"]
SEED_ARGS = ["--seed-base", str(SECRET.base), "--seed-salt", SECRET.salt]


def _rec(policy, seed, t, scenario=SCENARIO, fault="", violation=""):
    return record(policy, seed, t, scenario=scenario, fault=fault, violation=violation, n_agents=2)


SEEDS = SECRET.episode_seeds(SCENARIO, 6)


def _row(policy, times, scenario=SCENARIO, **notes):
    """A row of 6 episodes; ``notes``: ``{"fault": {i: reason}}`` or ``{"violation": ...}``."""
    seeds = SECRET.episode_seeds(scenario, 6)
    recs = [
        _rec(policy, sd, t, scenario, **{k: v.get(i, "") for k, v in notes.items()})
        for i, (sd, t) in enumerate(zip(seeds, times))
    ]
    row, _ = runs.build_row(policy, runs.SuiteEntry(scenario, "t"), seeds, recs, SECRET)
    return json.loads(render.dumps_json(json_safe(row)))


def _timings(rows):
    return [{"policy": r["policy"], "scenario": r["scenario"], "plan_cpu_ms": 1.0} for r in rows]


def _matrix(md):
    head = md.split("\n## ")[0].splitlines()
    top = next(i for i, ln in enumerate(head) if ln.startswith("| policy |"))
    out = {}
    for ln in head[top + 2 :]:
        if not ln.startswith("| "):
            break
        cells = [c.strip() for c in ln.strip("| ").split(" | ")]
        out[cells[0]] = cells[1:]
    return head[top], out


def test_the_leaderboard_refuses_to_run_parties_in_process(capsys, monkeypatch):
    with pytest.raises(SystemExit) as exc:
        lbm.main([*TINY, "--isolation", "inline", "--out", "unused"])
    assert exc.value.code == 2
    assert "swarmzoo-eval --isolation inline" in capsys.readouterr().err
    seen = []

    def fake_batch(specs, **kw):
        seen.extend(specs)
        return [_rec(s.policy, s.seed, 20.0, s.scenario) for s in specs]

    monkeypatch.setattr(runs, "run_batch", fake_batch)
    suite = (runs.SuiteEntry(SCENARIO, "t"), runs.SuiteEntry(OPEN, "t"))
    policies = ["gmp_paper", runs.ORACLE]
    rows, _ = runs.run_leaderboard(policies, suite, 2, secret=SECRET, progress=False)
    assert seen and all(s.isolation == "process" and s.secret == SECRET for s in seen)
    # the same seeds for every policy; the oracle only where the target is published
    by = {}
    for s in seen:
        by.setdefault((s.policy, s.scenario), []).append(s.seed)
    assert by[("gmp_paper", SCENARIO)] == by[(runs.ORACLE, SCENARIO)]
    assert by[("gmp_paper", SCENARIO)] == SECRET.episode_seeds(SCENARIO, 2)
    assert (runs.ORACLE, OPEN) not in by
    assert [(r["policy"], r["scenario"]) for r in rows] == [
        ("gmp_paper", SCENARIO),
        (runs.ORACLE, SCENARIO),
        ("gmp_paper", OPEN),
    ]
    oracle_spec = next(s for s in seen if s.policy == runs.ORACLE)
    assert oracle_spec.policy_factory(runs.ORACLE).name == runs.ORACLE  # built with the target


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--seed-base", "3"], "--seed-base needs --seed-salt too"),
        (["--seed-salt", "ab" * 16], "--seed-salt needs --seed-base too"),
        (["--seed-base", "3", "--seed-salt", "abc"], "--seed-base/--seed-salt"),
        (["--seed-base", "-1", "--seed-salt", "ab" * 16], "seed base"),
    ],
)
def test_half_or_bad_secret_seeds_are_usage_errors(tmp_path, capsys, extra, message):
    with pytest.raises(SystemExit) as exc:
        lbm.main([*TINY, *extra, "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_which_scenarios_publish_their_target():
    published = {e.scenario for e in lbm.SUITE if runs.published_target(e.scenario)}
    assert published == {
        "find_target_9x10",
        "find_target_20x20",
        "find_target_20x20_clustered",
        "find_target_20x20_harsh_camera",
    }
    assert runs.published_target("find_target_9x10") == (2.0, 7.0, 1.3)
    assert not runs.runs_on(runs.ORACLE, OPEN) and runs.runs_on("random", OPEN)
    with pytest.raises(ValueError, match="publishes no target"):
        runs.team_factory_for(runs.ORACLE, "explore_20x30")


def test_secret_seeds_are_recorded_and_reused_by_update(tmp_path, capsys):
    out = tmp_path / "lb"
    base = [*TINY, "--scenarios", SCENARIO, "--out", str(out)]
    assert lbm.main([*base, "--policies", "random"]) == 0  # no seeds given: drawn
    doc = json.loads((out / "leaderboard.json").read_text())
    drawn = SecretSeeds(doc["seed_base"], doc["seed_salt"])
    seeds = sorted(drawn.episode_seeds(SCENARIO, 2))
    assert doc["rows"][0]["episodes"]["seed"] == seeds
    md = (out / "leaderboard.md").read_text()
    assert f"--seed-base {drawn.base} --seed-salt {drawn.salt}" in md
    # --update reruns gmp_paper on the same seeds, and keeps the base and salt
    assert lbm.main([*base, "--update", "--policies", "gmp_paper"]) == 0
    after = json.loads((out / "leaderboard.json").read_text())
    assert (after["seed_base"], after["seed_salt"]) == (drawn.base, drawn.salt)
    rows = {r["policy"]: r for r in after["rows"]}
    assert set(rows) == {"random", "gmp_paper"}
    assert rows["gmp_paper"]["episodes"]["seed"] == rows["random"]["episodes"]["seed"] == seeds
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:  # other seeds for an update: refused
        lbm.main([*base, "--update", "--policies", "gmp_paper", *SEED_ARGS])
    assert exc.value.code == 2 and "--update reuses them" in capsys.readouterr().err


def test_update_of_a_public_seed_leaderboard_refuses_secret_seeds(tmp_path, capsys):
    rows = [_row("gmp_paper", [20.0] * 6)]
    suite = (runs.SuiteEntry(SCENARIO, "t"),)
    render.write_leaderboard(tmp_path, rows, _timings(rows), suite, 2, ["gmp_paper"], chart=False)
    assert "test_seed_start" in json.loads((tmp_path / "leaderboard.json").read_text())
    with pytest.raises(SystemExit) as exc:
        lbm.main([*TINY, "--update", "--policies", "random", "--out", str(tmp_path), *SEED_ARGS])
    assert exc.value.code == 2 and "public test seeds" in capsys.readouterr().err
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 0
    assert "Public held-out test seeds from 1,000,000" in (tmp_path / "leaderboard.md").read_text()


def test_a_faulted_episode_is_a_failure_with_its_reason_under_the_table():
    reason = "uav_1: no answer to a step within its time budget"
    rows = [_row("gmp_paper", [20.0] * 6), _row("gmp_minmax", [19.0] * 6, fault={2: reason})]
    faulted = next(r for r in rows if r["policy"] == "gmp_minmax")
    assert faulted["aggregates"]["fault_episodes"] == 1
    assert faulted["aggregates"]["success"]["estimate"] == pytest.approx(5 / 6)
    lines = render.render_scenario(runs.SuiteEntry(SCENARIO, "t"), rows, [])
    (line,) = [ln for ln in lines if ln.startswith("Faults")]
    assert f"`gmp_minmax` seed {SEEDS[2]}: {reason}" in line
    assert "gmp_paper" not in line


def test_a_violation_is_shown_never_ranked_and_exits_3(tmp_path, capsys, monkeypatch):
    why = "success at 1.00 s, below the episode's lower bound of 5.00 s"
    rows = [
        _row("gmp_paper", [20.0] * 6),
        _row("gmp_minmax", [22.0] * 6),
        _row("lawnmower", [1.0] * 5 + [2.0], violation={0: why}),
        _row("gmp_paper", [20.0] * 6, scenario=OPEN),
        _row("lawnmower", [1.0] * 6, scenario=OPEN, violation={3: why}),
    ]
    cheat = rows[2]
    assert cmp.has_violation(cheat) and not cmp.ranks(cheat)
    assert cmp.best_policies([r for r in rows if r["scenario"] == OPEN]) == {"gmp_paper"}
    assert all(c["policy"] != "lawnmower" for c in cmp.scenario_comparisons(rows[:3]))
    assert cmp.violation_rows(rows) == [
        f"lawnmower on {SCENARIO}: 1 episode(s); seed {SEEDS[0]}: {why}",
        f"lawnmower on {OPEN}: 1 episode(s); seed {SECRET.episode_seeds(OPEN, 6)[3]}: {why}",
    ]
    timings = _timings(rows)
    monkeypatch.setattr(lbm, "run_leaderboard", lambda *a, **kw: (rows, timings))
    argv = [*TINY, "--scenarios", SCENARIO, OPEN, "--out", str(tmp_path), *SEED_ARGS]
    assert lbm.main([*argv, "--policies", "gmp_paper", "gmp_minmax", "lawnmower"]) == 3
    err = capsys.readouterr().err
    assert f"lawnmower on {SCENARIO}" in err and f"lawnmower on {OPEN}" in err
    md = (tmp_path / "leaderboard.md").read_text()  # written before the exit
    _, matrix = _matrix(md)
    assert matrix["lawnmower"] == ["violation", "violation"]
    assert matrix["gmp_paper"][1].startswith("**")  # the best ranked row on the open scenario
    section = md.split(f"## {OPEN}\n")[1]
    line = next(ln for ln in section.splitlines() if ln.startswith("| lawnmower |"))
    assert "violation: 1/6 episodes refused" in line and "not ranked" in line
    assert "faster" not in line
    assert lbm.main(["--render-only", "--out", str(tmp_path), "--no-chart"]) == 3


def test_the_oracle_row_is_labelled_and_never_ranked(tmp_path):
    rows = [
        _row("gmp_paper", [20.0] * 6),
        _row(runs.ORACLE, [9.0] * 6),
        _row("gmp_paper", [30.0] * 6, scenario=OPEN),
    ]
    assert not cmp.ranks(rows[1]) and cmp.is_reference(rows[1])
    assert cmp.best_policies(rows[:2]) == {"gmp_paper"}
    assert cmp.scenario_comparisons(rows[:2]) == []  # nothing is compared with the oracle
    suite = (runs.SuiteEntry(SCENARIO, "t"), runs.SuiteEntry(OPEN, "t"))
    pols = ["gmp_paper", runs.ORACLE]
    paths = render.write_leaderboard(
        tmp_path, rows, _timings(rows), suite, 6, pols, seeds=SECRET.published(), chart=False
    )
    md = paths["md"].read_text()
    header, matrix = _matrix(md)
    assert f"`{SCENARIO}`<br>{render.PUBLISHED}" in header and f"`{OPEN}` |" in header
    label = f"{runs.ORACLE} (reference; oracle: flies to the published target)"
    assert matrix[label] == ["6/6 · 9.0 s", "—"]  # not bold, and not run without a target
    assert matrix["gmp_paper"] == ["6/6 · 20.0 s", "**6/6 · 30.0 s**"]  # no bold on the paper's
    assert "no cell is bold there" in md.split("\n## ")[0]
    section = md.split(f"## {SCENARIO}\n")[1].split("\n## ")[0]
    assert section.startswith("Paper reproduction (target published).")
    assert "mean lower bound 5.0 s, oracle_published_target (oracle: flies to the published " in (
        section
    )
    table = [ln for ln in section.splitlines() if ln.startswith("| ")]
    assert table[-1].startswith(f"| {runs.ORACLE} |")  # after every ranked row
    assert "reference, not ranked: oracle: flies to the published target" in table[-1]
    assert "Best gap to the lower bound: gmp_paper" in section  # the oracle's is not counted
    doc = json.loads(paths["json"].read_text())
    assert doc["comparisons"][SCENARIO] == []
    assert (doc["seed_base"], doc["seed_salt"]) == (SECRET.base, SECRET.salt)
