"""The documentation runs as written: every ```python block of README.md and docs/*.md.

Each block runs on its own, in a fresh interpreter with a temporary working directory, and must
exit cleanly; a block that prints must print something. Blocks are kept small (a size knob such as
``STEPS = 100`` in the text); commands that are not run (long training, clusters) are ```bash
blocks. Blocks that import the torch-based stacks are marked slow. Relative links between the
pages must point at files and headings that exist, and the README's quick start must print the
same output on every run (it is seeded).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
#: Fence info strings the pages may use: code that runs, commands, plain text.
KINDS = {"python", "bash", ""}
HEAVY = re.compile(
    r"^\s*(?:from|import)\s+(?:supersuit|stable_baselines3|torchrl|benchmarl|torch|ray)\b"
    r"|swarmzoo\.(?:baselines\.mappo_e2e|baselines\.learned|integrations\.torchrl)",
    re.MULTILINE,
)
LINK = re.compile(r"\]\(([^)\s]+)\)")
TIMEOUT_S = 600


def _blocks(page: Path) -> list[tuple[str, str]]:
    return [(m.group(1).strip(), m.group(2)) for m in FENCE.finditer(page.read_text("utf-8"))]


def _snippets() -> list:
    out = []
    for page in PAGES:
        code_blocks = [code for kind, code in _blocks(page) if kind == "python"]
        for i, code in enumerate(code_blocks, 1):
            marks = [pytest.mark.slow] if HEAVY.search(code) else []
            out.append(pytest.param(code, id=f"{page.name}-{i}", marks=marks))
    return out


def _run(code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg", SDL_VIDEODRIVER="dummy", OMP_NUM_THREADS="1")
    script = cwd / "snippet.py"
    script.write_text(code, encoding="utf-8")
    return subprocess.run(
        [sys.executable, str(script)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )


@pytest.mark.parametrize("code", _snippets())
def test_snippet_runs(code, tmp_path):
    res = _run(code, tmp_path)
    assert res.returncode == 0, f"snippet failed:\n{code}\n--- stderr ---\n{res.stderr[-4000:]}"
    if re.search(r"^\s*print\(", code, re.MULTILINE):
        assert res.stdout.strip(), f"snippet printed nothing:\n{code}"


def test_pages_have_snippets_and_only_known_fences():
    assert len(PAGES) >= 7, [p.name for p in PAGES]
    assert any(kind == "python" for kind, _ in _blocks(ROOT / "README.md"))
    for page in PAGES:
        bad = sorted({kind for kind, _ in _blocks(page)} - KINDS)
        assert not bad, f"{page.name}: fences {bad}; use python (run by this test), bash or none"


def _anchors(page: Path) -> set[str]:
    """GitHub's heading anchors of a Markdown page."""
    text = FENCE.sub("", page.read_text("utf-8"))
    heads = re.findall(r"^#{1,6}\s+(.+?)\s*$", text, re.MULTILINE)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in heads}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve(page):
    for target in LINK.findall(FENCE.sub("", page.read_text("utf-8"))):
        if re.match(r"[a-z]+:", target):
            continue  # an absolute URL
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        assert dest.exists(), f"{page.name}: link to {target} (no such file)"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{page.name}: link to {target} (no such heading)"


def test_readme_quick_start_reproduces(tmp_path):
    quick_start = next(code for kind, code in _blocks(ROOT / "README.md") if kind == "python")
    assert "seed=" in quick_start
    first, second = (_run(quick_start, tmp_path) for _ in range(2))
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stdout.strip() and first.stdout == second.stdout
