"""Fuzz tool spec files: the stapler's spec (tests/sim/data) and the built-in specs mutated
field by field (wrong types, huge integers, 1e308, NaN/inf, deep nesting, unknown keys,
many parts) and byte by byte (cut, bit flips, undecodable bytes), as JSON and as TOML;
through the library (``load_tool_spec``) and ``tooluse sim tool check``. A spec is either
refused with one line naming the file, or accepted with every number finite and in range."""

from __future__ import annotations

import copy
import json
import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from fuzz_helpers import (
    assert_cli_contract,
    assert_finite,
    count,
    deep_list,
    fuzz_settings,
    junk,
    library_call,
    run_cli,
    snapshot,
)
from fuzz_json import _apply, _dumps, _paths, field_values
from hypothesis import given
from hypothesis import strategies as st

ROOT = Path(__file__).parents[2]
SPECS = [ROOT / "tests" / "sim" / "data" / "stapler.toml",
         *sorted((ROOT / "src" / "tooluse" / "sim" / "tool_specs").glob("*.toml"))]


def _load(path: Path) -> dict[str, Any]:
    with path.open("rb") as f:
        return tomllib.load(f)


DOCS = {p.stem: _load(p) for p in SPECS}
PATHS = {name: _paths(doc) for name, doc in DOCS.items()}

#: values a spec number may be mutated to: out of range, huge, non-finite, wrong types
spec_values = st.one_of(
    field_values,
    st.sampled_from([1e308, -1e308, 1e-308, 0.0, -0.0, 10**400, -(10**400), 10**5000, 2**63,
                     True, "0.01", [0.01], {}, 0.5, 1.0, 1.0001, 50.0, 51.0, 1e6, 1e-5,
                     math.inf, -math.inf, math.nan]),
    st.lists(st.sampled_from([0.01, 1e308, math.nan, 10**400, "x", -0.5]), max_size=5),
)


# -- writing a mutated document as TOML (no TOML writer is a dependency) -------------------
def _toml_value(v: Any, depth: int = 0) -> str:
    if depth > 200:
        raise RecursionError
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v) if v.bit_length() < 14_000 else "1" + "0" * 5000
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf
                                     else repr(v))
    if isinstance(v, bytes):
        v = v.decode("latin-1")
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x, depth + 1) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x, depth + 1)}"
                               for k, x in v.items()) + "}"
    return json.dumps(str(v))  # None and the like: a string


def _toml(doc: Any) -> str:
    try:
        if not isinstance(doc, dict):
            return f"value = {_toml_value(doc)}\n"
        return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in doc.items())
    except RecursionError:  # nesting we do not write by hand: the deepest TOML instead
        return "kind = " + "[" * 100_000 + "]" * 100_000 + "\n"


@st.composite
def spec_files(draw: Any) -> tuple[str, bytes]:
    """(suffix, bytes) of a mutated spec file."""
    name = draw(st.sampled_from(sorted(DOCS)))
    doc: Any = copy.deepcopy(DOCS[name])
    kind = draw(st.sampled_from(["field"] * 6 + ["fields", "parts", "unknown", "bytes", "cut",
                                                 "raw"]))
    if kind in ("field", "fields"):
        for _ in range(1 if kind == "field" else draw(st.integers(2, 4))):
            path = draw(st.sampled_from(PATHS[name]))
            op = draw(st.sampled_from(["set", "set", "set", "delete", "extra"]))
            doc = _apply(doc, path, op, draw(spec_values))
    elif kind == "parts":
        n = draw(st.sampled_from([0, 1, 63, 64, 65, 1000, 100_000]))
        part = doc["parts"][0]
        same = draw(st.booleans())
        doc["parts"] = [part if same else dict(part, name=f"p{i}") for i in range(n)]
    elif kind == "unknown":
        where = draw(st.sampled_from(["", "button", "tip", "press", "use", "grasp"]))
        table = doc if not where else doc[where]
        table[draw(st.sampled_from(["colour", "x" * 300, "", "Name", "parts_extra"]))] = \
            draw(junk)
    suffix = draw(st.sampled_from([".json", ".toml"]))
    text = _dumps(doc) if suffix == ".json" else _toml(doc)
    data = text.encode("utf-8", errors="surrogatepass")
    if kind == "cut":
        data = data[: draw(st.integers(0, len(data)))]
    elif kind == "bytes":
        out = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(out) - 1))
            out[i] ^= 1 << draw(st.integers(0, 7))
        data = bytes(out)
    elif kind == "raw":
        data = draw(st.sampled_from([
            b"", b"\xff\xfe", b"null", b"[]", b"{}", b"kind = 'tool-spec'",
            ("[" * 100_000 + "]" * 100_000).encode(),
            ("kind = " + "[" * 600 + "]" * 600).encode(),
            ("a" + ".a" * 5000 + " = 1").encode(),
            b'{"kind": "tool-spec", "schema_version": ' + b"9" * 5000 + b"}",
            b"kind = 'tool-spec'\nschema_version = " + b"9" * 5000,
        ]))
    return suffix, data


def _check_accepted(spec: Any) -> None:
    from tooluse.sim.toolspec import MAX_PARTS

    assert 0 < len(spec.parts) <= MAX_PARTS
    assert_finite("spec", [spec.mass, spec.length, spec.hover_height, spec.button_travel,
                           spec.press_threshold, spec.release_threshold,
                           spec.radius_about_button()])
    for field in ("grip_from_tool", "tool_from_tip", "tool_from_press", "tool_from_approach",
                  "action_from_tool"):
        pose = getattr(spec, field)
        assert_finite(f"spec.{field}", np.concatenate([pose.position, pose.quaternion]))
        assert float(np.linalg.norm(pose.position)) < 10.0
    for part in spec.parts:
        assert_finite(f"part {part.name}", [*part.size, *part.position, part.mass])
        assert all(0 < s <= 1.0 for s in part.size) and 0.0 <= part.mass <= 50.0
    assert spec.length <= 4.0 and 0 < spec.mass


@fuzz_settings(250)
@given(case=spec_files())
def test_spec_files_through_the_library(case: tuple[str, bytes]) -> None:
    count("tool spec file (library)")
    from tooluse.sim.toolspec import load_tool_spec

    suffix, data = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"spec{suffix}"
        path.write_bytes(data)
        spec, err = library_call(lambda: load_tool_spec(path))
        if err is None:
            _check_accepted(spec)
        else:
            assert len(str(err)) < 600


@fuzz_settings(25)
@given(case=spec_files())
def test_spec_files_through_tool_check(case: tuple[str, bytes]) -> None:
    count("tooluse sim tool check")
    suffix, data = case
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / f"spec{suffix}"
        path.write_bytes(data)
        before = snapshot(folder)
        argv = ["sim", "tool", "check", str(path), "-o", str(folder / "spec.png"),
                "--width", "64", "--height", "32"]
        code, out, err = run_cli(argv)
        if code == 1:  # documented: the spec validates, the press check found a problem
            assert "problem:" in out and "Traceback" not in err, (out, err)
        else:
            assert_cli_contract(argv, code, err)
        if code == 0:
            assert "ok" in out and "inf" not in out and "nan" not in out
        assert (folder / "MUJOCO_LOG.TXT").exists() is False
        after = snapshot(folder)
        assert after[path.name] == before[path.name]


@fuzz_settings(60)
@given(bad=st.one_of(junk, st.sampled_from([deep_list(200), 10**5000, b"spec.toml", None])))
def test_readers_given_anything(bad: Any) -> None:
    count("tool spec readers (argument types)")
    from tooluse.sim.toolspec import load_tool_spec, parse_tool_spec

    if not isinstance(bad, str):  # a str is a path (that does not exist)
        library_call(lambda: load_tool_spec(bad))
    _, err = library_call(lambda: parse_tool_spec(bad))
    if not isinstance(bad, dict):
        assert err is not None
    library_call(lambda: parse_tool_spec(copy.deepcopy(DOCS["stapler"]), bad))
    library_call(lambda: parse_tool_spec(copy.deepcopy(DOCS["stapler"]), "x", bad))
