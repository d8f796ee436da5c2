"""The env's documentation page: ``help()`` on the entry points shows it, its example runs.

The example in `UavSwarmEnv`'s docstring is run here the way ``pytest --doctest-modules
envs/uav_swarm.py`` runs it (``make test`` collects only ``tests/``), so it cannot go stale.
"""

from __future__ import annotations

import doctest
import pydoc
import re
from pathlib import Path

import pytest
from swarmzoo.envs import ObsLayout, uav_swarm, uav_swarm_v2

README = Path(__file__).resolve().parents[1] / "README.md"
TABLE_HEADER = re.compile(r"field\s+size\s+units\s+range")


def test_uav_swarm_doctests_pass():
    tests = [t for t in doctest.DocTestFinder().find(uav_swarm) if t.examples]
    assert "UavSwarmEnv" in [t.name.rsplit(".", 1)[-1] for t in tests]
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} doctest examples failed (see stdout)"
    assert res.attempted >= 10  # reset with a seed, steps, checks: the example is all there


def test_class_page_has_an_observation_table_example_and_version_history():
    page = uav_swarm.UavSwarmEnv.__doc__
    assert TABLE_HEADER.search(page)
    for field in ObsLayout(16, 3).names:
        row = re.search(rf"^\s*``{field}``\s+\S+", page, re.MULTILINE)
        assert row, f"no table row for {field}"
    assert ">>> obs, infos = env.reset(seed=0)" in page
    assert "**Version history**" in page and "* v1" in page and "* v0" in page


@pytest.mark.parametrize("name", ["parallel_env", "env", "raw_env"])
def test_help_on_every_entry_point_shows_the_page(name):
    text = pydoc.render_doc(getattr(uav_swarm_v2, name), renderer=pydoc.plaintext)
    assert TABLE_HEADER.search(text) and "**Version history**" in text
    assert ">>> obs, infos = env.reset(seed=0)" in text
    summary = getattr(uav_swarm_v2, name).__doc__.splitlines()[0]  # its own line comes first
    assert ("parallel env" if name == "parallel_env" else "AEC env") in summary


def test_readme_points_help_at_an_entry_point_that_shows_the_page():
    targets = re.findall(r"help\(uav_swarm_v2\.(\w+)\)", README.read_text(encoding="utf-8"))
    assert targets, "README.md no longer says where the documentation page is"
    for name in targets:
        assert TABLE_HEADER.search(getattr(uav_swarm_v2, name).__doc__ or ""), name
