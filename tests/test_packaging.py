"""The wheel installs only the `swarmzoo` namespace, and nothing else is importable from it.

The wheel is built from a temporary copy of the tree, so the checkout stays clean.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow  # builds a wheel and a fresh venv


# Build outputs and local state that must not travel into the copy the wheel is built from.
_NOT_COPIED = shutil.ignore_patterns(
    ".git",
    ".venv",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".*_cache",
    ".hypothesis",
    "bench_out",
    "demo_out",
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # Built from a copy of the tree: setuptools writes ``build/`` and ``*.egg-info`` next to the
    # sources it builds, and those must not land in the checkout.
    src = tmp_path_factory.mktemp("src") / "swarmzoo"
    shutil.copytree(ROOT, src, ignore=_NOT_COPIED)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(src),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
        ],
        check=True,
    )
    (whl,) = out.glob("swarmzoo-*.whl")
    return whl


def test_wheel_holds_only_the_swarmzoo_namespace(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    code = [n for n in names if ".dist-info/" not in n]
    assert code, "wheel has no code"
    outside = [n for n in code if not n.startswith("swarmzoo/")]
    assert outside == [], f"files outside swarmzoo/: {outside[:5]}"
    for sub in ("envs", "planners", "baselines", "training", "eval"):
        assert f"swarmzoo/{sub}/__init__.py" in names
    assert "swarmzoo/__init__.py" not in names  # an implicit namespace package
    assert any(n.startswith("swarmzoo/envs/scenarios/") and n.endswith(".yaml") for n in names)


def test_wheel_imports_from_a_fresh_venv(wheel: Path, tmp_path: Path) -> None:
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    # Dependencies (numpy, pymunk, ...) come from the test venv's site-packages as a plain path
    # entry: .pth files there (the editable-install finder) are not processed this way.
    deps = sysconfig.get_paths()["purelib"]
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(site, "zz_test_deps.pth").write_text(deps + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    probe = (
        "import swarmzoo.envs, swarmzoo.planners, swarmzoo.baselines, swarmzoo.eval\n"
        "print(swarmzoo.envs.__file__)\n"
        "from swarmzoo.envs import list_scenarios\n"
        "print(len(list_scenarios()))\n"
        "try:\n    import envs\nexcept ModuleNotFoundError:\n    print('NO_BARE_ENVS')\n"
    )
    res = subprocess.run(
        [str(py), "-c", probe], cwd=work, capture_output=True, text=True, check=False
    )
    assert res.returncode == 0, res.stderr
    lines = res.stdout.split()
    assert lines[0].startswith(site), f"imported from {lines[0]}, not the installed wheel"
    assert int(lines[1]) >= 3
    assert lines[2] == "NO_BARE_ENVS"
