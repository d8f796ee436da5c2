"""Registered scenarios: YAML files in ``envs/scenarios/``, read with a ``yaml.SafeLoader``
that also rejects duplicate keys.

``list_scenarios()`` returns the ids; ``load_scenario(id_or_path, **overrides)`` returns a
validated `ScenarioConfig`. A scenario file is a flat mapping of `ScenarioConfig` and `EnvConfig`
keys (see `swarmzoo.envs.config`); unknown keys and impossible values raise ValueError.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import yaml
from swarmzoo.envs.config import ScenarioConfig

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects a key given twice in one mapping (YAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


@functools.lru_cache(maxsize=1)
def _index() -> dict[str, Path]:
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml"))}


def list_scenarios() -> list[str]:
    """Ids of the registered scenarios, sorted."""
    return list(_index())


def read_scenario_file(path: str | os.PathLike) -> ScenarioConfig:
    """Parse and validate one scenario YAML file."""
    p = Path(path)
    try:
        with open(p, encoding="utf-8") as f:
            data = yaml.load(f, Loader=_StrictLoader)  # a SafeLoader
    except yaml.YAMLError as e:
        raise ValueError(f"scenario file {p}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ValueError(f"scenario file {p}: top level must be a mapping of keys, got "  # noqa: TRY004
                         f"{type(data).__name__}")
    data.setdefault("id", p.stem)
    try:
        return ScenarioConfig.from_dict(data)
    except ValueError as e:
        raise ValueError(f"scenario file {p}: {e}") from None


@functools.lru_cache(maxsize=64)
def _load_registered(scenario_id: str) -> ScenarioConfig:
    return read_scenario_file(_index()[scenario_id])


def load_scenario(id_or_path: str | os.PathLike | ScenarioConfig = "explore_20x30",
                  **overrides: Any) -> ScenarioConfig:
    """A registered scenario by id, a YAML file by path, or a `ScenarioConfig`, with overrides.

    Overrides are flat keys of `ScenarioConfig` / `EnvConfig` (``n_agents=3``,
    ``collision_mode="penalty"``, ``mode="2d"``, ...); an unknown key raises ValueError.
    """
    if isinstance(id_or_path, ScenarioConfig):
        cfg = id_or_path
    elif isinstance(id_or_path, str) and id_or_path in _index():
        cfg = _load_registered(id_or_path)
    elif isinstance(id_or_path, (str, os.PathLike)) and str(id_or_path).endswith((".yaml", ".yml")):
        if not Path(id_or_path).is_file():
            raise ValueError(f"scenario: file {id_or_path} does not exist")
        cfg = read_scenario_file(id_or_path)
    else:
        raise ValueError(f"scenario: unknown id {id_or_path!r}; registered ids: "
                         f"{list_scenarios()} (or give a path to a .yaml file)")
    return cfg.with_overrides(**overrides)
