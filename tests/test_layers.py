"""The package's layers, read from the source: ``eval, training, integrations -> baselines ->
planners -> envs`` (docs/design.md, "Layers"). An arrow means "may import", and every import
counts: module-level, lazy (inside a function), relative, by name (``importlib.import_module``)
and package data (``importlib.resources.files``)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Each layer and the layers it may import (besides itself).
MAY_IMPORT = {
    "envs": set(),
    "planners": {"envs"},
    "baselines": {"planners", "envs"},
    "training": {"baselines", "planners", "envs"},
    "eval": {"baselines", "planners", "envs"},
    "integrations": {"baselines", "planners", "envs"},
}

#: Calls whose first argument names a module or package the caller reaches into.
_BY_NAME = {"import_module", "files", "find_spec", "__import__"}


def _module_of(path: Path) -> list[str]:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = ["swarmzoo", *rel.parts]
    return parts[:-1] if parts[-1] == "__init__" else parts


def _targets(path: Path) -> list[tuple[int, str]]:
    """Every (line, dotted module) that ``path`` imports or reads data from."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = _module_of(path)
    package = here if path.name == "__init__.py" else here[:-1]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                found.append((node.lineno, ".".join(base + ([node.module] if node.module else []))))
            elif node.module:
                found.append((node.lineno, node.module))
        elif isinstance(node, ast.Call) and node.args:
            fn = node.func
            name = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", None)
            arg = node.args[0]
            if (
                name in _BY_NAME
                and isinstance(arg, ast.Constant)
                and isinstance(arg.value, str)
                and arg.value.startswith("swarmzoo.")
            ):
                found.append((node.lineno, arg.value))
    return found


def _sources() -> list[Path]:
    return sorted(p for layer in MAY_IMPORT for p in (ROOT / layer).rglob("*.py"))


def layer_violations() -> list[str]:
    out = []
    for path in _sources():
        layer = path.relative_to(ROOT).parts[0]
        for line, target in _targets(path):
            parts = target.split(".")
            if parts[0] != "swarmzoo" or len(parts) < 2 or parts[1] not in MAY_IMPORT:
                continue
            if parts[1] != layer and parts[1] not in MAY_IMPORT[layer]:
                out.append(f"{path.relative_to(ROOT)}:{line}: {layer} -> {target}")
    return out


def test_no_module_imports_a_higher_or_sibling_layer():
    assert layer_violations() == []


def test_the_scan_sees_every_kind_of_import(tmp_path, monkeypatch):
    """Each import form the rule covers is caught when it points the wrong way."""
    layer = tmp_path / "planners"
    layer.mkdir()
    (layer / "__init__.py").write_text("")
    (layer / "bad.py").write_text(
        "import importlib\n"
        "from swarmzoo.baselines import registry\n"
        "def lazy():\n"
        "    import swarmzoo.eval.runner\n"
        "    from ..training import smoke\n"
        "    importlib.import_module('swarmzoo.integrations.parties')\n"
        "    return importlib.resources.files('swarmzoo.training') / 'checkpoints'\n"
        "from swarmzoo.envs import brief\n"
    )
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    found = layer_violations()
    targets = sorted(v.rsplit(" -> ", 1)[1] for v in found)
    assert targets == [
        "swarmzoo.baselines",
        "swarmzoo.eval.runner",
        "swarmzoo.integrations.parties",
        "swarmzoo.training",
        "swarmzoo.training",
    ]
    assert all(v.startswith("planners/bad.py:") for v in found)


@pytest.mark.parametrize("layer", sorted(MAY_IMPORT))
def test_every_layer_has_sources(layer):
    assert list((ROOT / layer).rglob("*.py")), f"no module under {layer}/"
