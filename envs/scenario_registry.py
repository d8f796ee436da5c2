"""Registered scenarios: YAML files in ``envs/scenarios/``, read with a strict ``yaml.SafeLoader``.

``list_scenarios()`` returns the ids; ``load_scenario(id_or_path, **overrides)`` returns a
validated `ScenarioConfig`; ``parse_overrides(["n_agents=8", ...])`` reads a command line's
``key=value`` overrides into the keyword overrides it takes. A scenario file is a flat mapping of
`ScenarioConfig` and `EnvConfig` keys (see `swarmzoo.envs.config`); unknown keys and impossible
values raise ValueError.

What a scenario file may be (anything else is a ValueError naming the file):

* a regular file of at most `MAX_FILE_BYTES` (128 KiB), text in UTF-8 (an optional UTF-8 BOM)
  or UTF-16 with a byte-order mark; a directory, a missing file, undecodable bytes or UTF-32
  are errors;
* YAML without aliases or anchors (``&a`` / ``*a``: a few hundred bytes of aliases expand to
  gigabytes, the "billion laughs"), nested at most `MAX_DEPTH` (16) levels, with string mapping
  keys, no key twice in a mapping, integers of at most `MAX_INT_DIGITS` (30) digits, and only the
  safe YAML tags (``!!python/...`` is refused).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml
from swarmzoo.envs.config import ScenarioConfig
from swarmzoo.envs.validation import clip, did_you_mean, short

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


MAX_FILE_BYTES = 128 * 1024
MAX_DEPTH = 16
MAX_INT_DIGITS = 30


#: libyaml's parser when PyYAML has it (10x faster on a file at the size limit), else PyYAML's.
_BASE_LOADER = yaml.CSafeLoader if getattr(yaml, "__with_libyaml__", False) else yaml.SafeLoader


def _check_events(text: str) -> None:
    """Refuse aliases, anchors and nesting deeper than `MAX_DEPTH` from the event stream, before
    anything is composed (so no alias is ever expanded)."""
    depth = 0
    for ev in yaml.parse(text, Loader=_BASE_LOADER):
        if isinstance(ev, yaml.AliasEvent) or getattr(ev, "anchor", None) is not None:
            kind = "alias *" if isinstance(ev, yaml.AliasEvent) else "anchor &"
            raise yaml.composer.ComposerError(
                None,
                None,
                f"{kind}{str(ev.anchor)[:40]} refused: scenario files may not use "
                "anchors or aliases",
                ev.start_mark,
            )
        if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"nested deeper than {MAX_DEPTH} levels", ev.start_mark
                )
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1


class _StrictLoader(_BASE_LOADER):
    """A ``yaml.SafeLoader`` (libyaml's when available) that refuses non-string or duplicate
    mapping keys and integers longer than `MAX_INT_DIGITS` digits. Aliases, anchors and depth are
    refused before it runs (`_check_events`)."""

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        digits = sum(c.isalnum() for c in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"integer of {digits} digits refused (at most {MAX_INT_DIGITS})",
                node.start_mark,
            )
        return super().construct_yaml_int(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        if not isinstance(node, yaml.MappingNode):
            return super().construct_mapping(node, deep=deep)  # raises its own error
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, str):
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"mapping keys must be strings, got {short(key, 60)} ({type(key).__name__})",
                    key_node.start_mark,
                )
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {short(key, 60)}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)


def _decode(raw: bytes, p: Path) -> str:
    """UTF-8 (optional BOM) or BOM-marked UTF-16; anything else a ValueError naming ``p``."""
    if raw.startswith((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")):
        raise ValueError(
            f"scenario file {p}: UTF-32 text is not supported; allowed encodings: "
            "UTF-8, or UTF-16 with a byte-order mark"
        )
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        enc = "utf-16"
    else:
        enc = "utf-8-sig"
    try:
        return raw.decode(enc)
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"scenario file {p}: not valid {enc.replace('-sig', '')} text (byte "
            f"{exc.start}: {exc.reason}); allowed encodings: UTF-8, or UTF-16 with a "
            "byte-order mark"
        ) from None


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except (OSError, ValueError):  # e.g. an embedded NUL byte, a name too long
        return False


def _read_bytes(p: Path) -> bytes:
    if not _exists(p):
        raise ValueError(f"scenario file {p} does not exist")
    if p.is_dir():
        raise ValueError(f"scenario file {p} is a directory, not a YAML file")
    if not p.is_file():
        raise ValueError(f"scenario file {p} is not a regular file")
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"scenario file {p}: cannot be read ({exc.strerror or exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ValueError(f"scenario file {p}: larger than the {MAX_FILE_BYTES} byte limit")
    return raw


@functools.lru_cache(maxsize=1)
def _index() -> dict[str, Path]:
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml"))}


def list_scenarios() -> list[str]:
    """Ids of the registered scenarios, sorted."""
    return list(_index())


def read_scenario_file(path: str | os.PathLike) -> ScenarioConfig:
    """Parse and validate one scenario YAML file."""
    p = Path(path)
    text = _decode(_read_bytes(p), p)
    try:
        _check_events(text)
        data = yaml.load(text, Loader=_StrictLoader)  # a SafeLoader
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).split("\n")[0]
        raise ValueError(
            f"scenario file {p}{where}: not valid YAML: {clip(str(problem), 300)}"
        ) from None
    except (RecursionError, MemoryError, OverflowError, ValueError, TypeError) as e:
        # Backstop: the loader's own limits should make these unreachable.
        raise ValueError(
            f"scenario file {p}: not accepted ({type(e).__name__}: {clip(str(e), 200)})"
        ) from None
    if not isinstance(data, dict):
        raise ValueError(  # noqa: TRY004 - bad file content, not a bad argument type
            f"scenario file {p}: top level must be a mapping of keys, got {type(data).__name__}"
        )
    data.setdefault("id", p.stem)
    try:
        return ScenarioConfig.from_dict(data)
    except (ValueError, TypeError) as e:
        raise ValueError(f"scenario file {p}: {e}") from None


@functools.lru_cache(maxsize=64)
def _load_registered(scenario_id: str) -> ScenarioConfig:
    return read_scenario_file(_index()[scenario_id])


def load_scenario(
    id_or_path: str | os.PathLike | ScenarioConfig = "explore_20x30", **overrides: Any
) -> ScenarioConfig:
    """A registered scenario by id, a YAML file by path, or a `ScenarioConfig`, with overrides.

    Overrides are flat keys of `ScenarioConfig` / `EnvConfig` (``n_agents=3``,
    ``collision_mode="penalty"``, ``mode="2d"``, ...); an unknown key raises ValueError.
    """
    if isinstance(id_or_path, ScenarioConfig):
        cfg = id_or_path
    elif isinstance(id_or_path, str) and id_or_path in _index():
        cfg = _load_registered(id_or_path)
    elif isinstance(id_or_path, (str, os.PathLike)) and str(id_or_path).endswith((".yaml", ".yml")):
        p = Path(id_or_path)
        if not _exists(p):
            try:
                resolved = f" (looked for {short(str(p.resolve()), 200)})"
            except (OSError, ValueError):  # a name the OS refuses (a NUL byte)
                resolved = ""
            raise ValueError(f"scenario: file {short(str(id_or_path))} does not exist{resolved}")
        cfg = read_scenario_file(p)
    else:
        raise ValueError(
            f"scenario: unknown id {short(id_or_path)}"
            f"{did_you_mean(str(id_or_path), list_scenarios())}; registered ids: "
            f"{list_scenarios()} (or give a path to a .yaml file)"
        )
    return cfg.with_overrides(**overrides)


#: Longest value of one ``key=value`` override (characters).
MAX_OVERRIDE_CHARS = 10_000


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """``["n_agents=8", "zone=[25,25]"]`` -> ``{"n_agents": 8, "zone": (25, 25)}``: the
    ``key=value`` scenario overrides of a command line, for `load_scenario` (values read as YAML;
    lists become tuples, a list of lists a tuple of tuples).

    A malformed item (no ``=``, a key that is no field name, a value longer than
    `MAX_OVERRIDE_CHARS` or that is no YAML) raises ValueError naming it; unknown keys are
    refused later by `load_scenario`, with a did-you-mean. Command lines turn the ValueError into
    their usage error.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"override {item!r}: expected key=value with a field name as key")
        if len(raw) > MAX_OVERRIDE_CHARS:
            raise ValueError(f"override {key}: value longer than {MAX_OVERRIDE_CHARS:,} characters")
        try:
            val = yaml.safe_load(raw) if raw else ""
        except yaml.YAMLError as exc:
            raise ValueError(
                f"override {key}={raw!r}: not a YAML value ({exc.__class__.__name__})"
            ) from None
        if isinstance(val, list):
            val = tuple(tuple(v) if isinstance(v, list) else v for v in val)
        out[key] = val
    return out
