"""Hostile scenario files: aliases, size, depth, encodings, keys, ints and paths are
ValueErrors naming the file, in bounded time; valid UTF-8 / UTF-16 (BOM) files load."""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from swarmzoo.envs.scenario_registry import (
    MAX_DEPTH,
    MAX_FILE_BYTES,
    load_scenario,
    read_scenario_file,
)

BASE = "id: t\nmission: explore\nzone: [10, 10]\nn_agents: 2\n"


def _laughs(levels: int) -> str:
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        prev, cur = chr(96 + i), chr(97 + i)
        lines.append(f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def refused(tmp_path, raw: bytes, name: str = "bad.yaml") -> str:
    p = tmp_path / name
    p.write_bytes(raw)
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as e:
        read_scenario_file(p)
    assert time.perf_counter() - t0 < 1.0
    msg = str(e.value)
    assert str(p) in msg and len(msg) <= 1200, msg
    return msg


@pytest.mark.parametrize(
    "raw, match",
    [
        (_laughs(9).encode(), "anchor"),
        ((BASE + "zone: *z\n").encode(), "alias|anchor|undefined"),
        ((BASE + "max_steps: " + "9" * 5000 + "\n").encode(), "integer of 5000 digits"),
        ((BASE + "# caf\xe9\n").encode("latin-1"), "not valid utf-8"),
        (b"\xff\xfe\x00\x00" + BASE.encode("utf-32-le"), "UTF-32"),
        (BASE.encode("utf-16-le"), "YAML"),  # UTF-16 without a BOM
        ((BASE + "obstacles: " + "[" * 5000 + "]" * 5000 + "\n").encode(), "nest"),
        (
            (BASE + "obstacles:\n" + "".join("  " * (i + 1) + "-\n" for i in range(40))).encode(),
            "nest",
        ),
        ((BASE + "? [1, 2]\n: 3\n").encode(), "keys must be strings"),
        ((BASE + "5: 3\n").encode(), "keys must be strings"),
        ((BASE + "camera: {5: 1}\n").encode(), "keys must be strings"),
        (b"a: " + b"x" * (MAX_FILE_BYTES + 1), "byte limit"),
        ((BASE + "x: \x00\n").encode(), "YAML"),
        (
            (
                BASE.replace("zone: [10, 10]", "zone: !!python/object/apply:os.system ['true']")
            ).encode(),
            "YAML",
        ),
        ((BASE + "max_steps: 2001-12-14\n").encode(), "max_steps"),
        ((BASE + "faults: !!set {a}\n").encode(), "faults"),
        ((BASE + "max_speed: 1e400\n").encode(), "max_speed"),
        ((BASE + "mode: " + "x" * 100_000 + "\n").encode(), "mode"),
        ((BASE + "".join(f"k{i}: 1\n" for i in range(3000))).encode(), "unknown keys"),
        (b"- a\n- b\n", "top level must be a mapping"),
    ],
)
def test_hostile_yaml_is_a_named_error(tmp_path, raw, match):
    import re

    assert re.search(match, refused(tmp_path, raw)), match


def test_depth_limit_allows_normal_nesting(tmp_path):
    assert MAX_DEPTH >= 4
    p = tmp_path / "ok.yaml"
    p.write_text(BASE + "faults:\n  - {agent: 0, window_s: [1, 2]}\n")
    assert read_scenario_file(p).faults[0].window_s == (1.0, 2.0)


@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig", "utf-16", "utf-16-le", "utf-16-be"])
def test_utf8_and_bom_utf16_load(tmp_path, encoding):
    p = tmp_path / "ok.yaml"
    text = BASE + "# drones: \u00e9\u00e8\n"
    raw = text.encode(encoding)
    if encoding in ("utf-16-le", "utf-16-be"):
        raw = "\ufeff".encode(encoding) + raw
    p.write_bytes(raw)
    assert read_scenario_file(p).n_agents == 2


def test_paths_directory_missing_and_nul(tmp_path):
    with pytest.raises(ValueError, match="is a directory"):
        read_scenario_file(tmp_path)
    d = tmp_path / "dir.yaml"
    d.mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        load_scenario(d)
    with pytest.raises(ValueError, match="does not exist"):
        read_scenario_file(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="does not exist"):
        load_scenario(str(tmp_path / "missing.yaml"))
    with pytest.raises(ValueError, match="does not exist"):
        load_scenario("bad\0name.yaml")


_scalar = st.one_of(
    st.integers(-(10**40), 10**40).map(str),
    st.floats().map(repr),
    st.text(alphabet="abc&*!-[]{}:,'\"\\ \t#%@`|>", max_size=20),
    st.sampled_from(
        [
            "null",
            "true",
            "~",
            "[1, 2]",
            "{a: 1}",
            "*a",
            "&a x",
            "!!binary aGk=",
            "!!python/none",
            ".inf",
            "0x1F",
        ]
    ),
)
_line = st.tuples(
    st.sampled_from(
        [
            "id",
            "mission",
            "zone",
            "n_agents",
            "obstacles",
            "camera",
            "faults",
            "random",
            "bogus",
            "5",
            "[1]",
            "? x",
        ]
    ),
    _scalar,
)
_docs = st.one_of(
    st.lists(_line, max_size=8).map(lambda ls: BASE + "".join(f"{k}: {v}\n" for k, v in ls)),
    st.text(max_size=300),
    st.binary(max_size=300).map(lambda b: b.decode("latin-1")),
)


@settings(
    max_examples=200,
    deadline=1000,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(doc=_docs, enc=st.sampled_from(["utf-8", "utf-16", "latin-1"]))
def test_property_yaml_text_error_contract(tmp_path, doc, enc):
    p = tmp_path / "h.yaml"
    try:
        raw = doc.encode(enc)
    except UnicodeEncodeError:
        raw = doc.encode("utf-8")
    p.write_bytes(raw)
    t0 = time.perf_counter()
    try:
        read_scenario_file(p)
    except ValueError as exc:
        assert str(p) in str(exc) and len(str(exc)) <= 1200
    assert time.perf_counter() - t0 < 1.0
