"""Tool specs a new user might write by mistake (issue 26): each reproducer is refused with
one line naming the file and the field, never accepted with nonsense (inf lengths, NaN
radii), never a traceback (OverflowError, RecursionError, UnicodeDecodeError, TypeError)."""

from __future__ import annotations

import copy
import json
import os
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

from tooluse.errors import FileFormatError, SimulationError, ToolUseError, ValidationError
from tooluse.sim.tools import BUILTIN_DIR, TOOL_SPECS, check_not_builtin
from tooluse.sim.toolspec import (
    MAX_PARTS,
    distinct_tool_specs,
    load_tool_spec,
    parse_tool_spec,
    read_tool_spec_document,
    same_tool,
)

sys.path.insert(0, str(Path(__file__).parents[1] / "fuzz"))
from fuzz_helpers import run_cli

STAPLER = Path(__file__).with_name("data") / "stapler.toml"


def _doc() -> dict[str, Any]:
    with STAPLER.open("rb") as f:
        return tomllib.load(f)


def _with(**changes: Any) -> dict[str, Any]:
    """The stapler's document with ``a__b__0__c=value`` changes (an index for lists)."""
    doc = _doc()
    for key, value in changes.items():
        node: Any = doc
        *path, last = [int(k) if k.isdigit() else k for k in key.split("__")]
        for k in path:
            node = node[k]
        node[last] = value
    return doc


def _file(tmp_path: Path, doc: Any, name: str = "spec.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


def _cli_error(argv: list[str]) -> str:
    code, out, err = run_cli(argv)
    assert code == 2, (code, out, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "ok" not in out.split()
    return lines[0]


# -------------------------------------------------------------------------- huge numbers
@pytest.mark.parametrize("key, path", [
    ("button__mass", r"button\.mass"),
    ("button__stiffness", r"button\.stiffness"),
    ("length", r"length"),
    ("use__hover_height", r"use\.hover_height"),
    ("press__approach_distance", r"press\.approach_distance"),
    ("parts__0__mass", r"parts\['body'\]\.mass"),
])
def test_a_huge_integer_in_any_number_is_refused(key: str, path: str) -> None:
    with pytest.raises(ValidationError, match=path + r" must be a finite number, got an "
                       r"integer of 401 digits"):
        parse_tool_spec(_with(**{key: 10**400}), "stapler.toml")


def test_a_huge_integer_in_a_vector_names_its_element() -> None:
    with pytest.raises(ValidationError,
                       match=r"parts\['extra'\]\.size\[1\] must be a finite number"):
        doc = _doc()
        doc["parts"].append(dict(doc["parts"][0], name="extra", size=[0.01, 10**400, 0.01]))
        parse_tool_spec(doc, "stapler.toml")
    with pytest.raises(ValidationError, match=r"tip\.position\[2\] must be a finite number"):
        parse_tool_spec(_with(tip__position=[0.0, 0.0, -(10**5000)]), "stapler.toml")


# -------------------------------------------------------------------------- physical ranges
@pytest.mark.parametrize("key, value, pattern", [
    ("parts__0__size", [1e308, 0.015, 0.015],
     r"parts\['body'\]\.size\[0\] must be between 0.0001 m and 1 m, got 1e\+308"),
    ("parts__2__size", [0.0], r"parts\['rear_knob'\]\.size\[0\] must be between"),
    ("parts__0__position", [1e308, 0.0, 0.0],
     r"parts\['body'\]\.position\[0\] must be between -1 m and 1 m"),
    ("parts__0__position", [0.8, 0.8, 0.0], r"parts\['body'\]\.position must be within 1 m of the "
     r"tool origin"),
    ("button__position", [0.0, 0.0, 1e308], r"button\.position\[2\] must be between"),
    ("tip__position", [0.0, 0.0, -5.0], r"tip\.position\[2\] must be between"),
    ("grasp__position", [1e300, 0.0, 0.0], r"grasp\.position\[0\]"),
    ("button__half_size", [1e308, 0.008, 0.005], r"button\.half_size\[0\] must be between"),
    ("button__mass", 1e6, r"button\.mass must be between 1e-06 kg and 50 kg"),
    ("parts__0__mass", -1.0, r"parts\['body'\]\.mass must be between 0 and 50 kg"),
    ("button__stiffness", 1e300, r"button\.stiffness must be positive and at most 1e\+06 N/m"),
    ("button__damping", 1e300, r"button\.damping must be between"),
    ("button__travel", 1e300, r"button\.travel must be positive and at most 0\.1 m"),
    ("length", 1e308, r"length must be positive and at most 4 m"),
    ("use__hover_height", 1e308, r"use\.hover_height must be between 0 and 1 m"),
    ("press__approach_distance", 1e308, r"press\.approach_distance must be positive"),
    ("parts__0__rgba", [0.5, 0.5, 2.0, 1.0], r"parts\['body'\]\.rgba\[2\] must be between 0 and 1"),
    ("parts__0__size", [0.07, float("nan"), 0.015], r"parts\['body'\]\.size\[1\] must be a finite"),
    ("parts__0__size", [0.07, float("inf"), 0.015], r"parts\['body'\]\.size\[1\] must be a finite"),
    ("monitor", {"tip_lateral": 1e300}, r"monitor\.tip_lateral must be between"),
])
def test_every_number_is_bound_to_a_physical_range(key: str, value: Any, pattern: str) -> None:
    with pytest.raises(ValidationError, match=pattern):
        parse_tool_spec(_with(**{key: value}), "stapler.toml")


def test_inertial_numbers_are_bound() -> None:
    doc = _doc()
    for p in doc["parts"]:
        p.pop("mass")
    doc["inertial"] = {"mass": 0.3, "position": [0.0, 0.0, 0.0],
                       "diaginertia": [1e308, 1e308, 1e308]}
    with pytest.raises(ValidationError, match=r"inertial\.diaginertia\[0\] must be between"):
        parse_tool_spec(doc, "stapler.toml")
    doc["inertial"].update(diaginertia=[1e-4, 1e-4, 1e-4], position=[1e308, 0, 0])
    with pytest.raises(ValidationError, match=r"inertial\.position\[0\] must be between"):
        parse_tool_spec(doc, "stapler.toml")
    doc["inertial"].update(position=[0.0, 0.0, 0.0])
    assert parse_tool_spec(doc, "stapler.toml").mass == pytest.approx(0.306)


def test_sizes_of_1e308_no_longer_pass_the_tool_check(tmp_path: Path) -> None:
    spec = _file(tmp_path, _with(parts__0__size=[1e308, 0.015, 0.015]))
    line = _cli_error(["sim", "tool", "check", str(spec), "-o", str(tmp_path / "x.png")])
    assert "parts['body'].size[0] must be between" in line and "inf" not in line
    assert not (tmp_path / "x.png").exists()


def test_an_unstable_press_check_is_an_error_not_ok(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    doc = _with(button__mass=1e-6, button__stiffness=1e6, button__damping=0.0)
    spec = _file(tmp_path, doc)
    line = _cli_error(["sim", "tool", "check", str(spec), "-o", str(tmp_path / "x.png"),
                       "--width", "64", "--height", "32"])
    assert "simulation went unstable" in line
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()  # MuJoCo's log stays out of the cwd
    from tooluse.sim.tool_check import check_tool

    with pytest.raises(SimulationError, match="went unstable"):
        check_tool(load_tool_spec(spec))


# -------------------------------------------------------------------------- many parts
def test_a_hundred_thousand_parts_are_refused_before_any_part_is_read(tmp_path: Path) -> None:
    doc = _doc()
    # every part is bad in itself: the count is what the error names
    doc["parts"] = [{"name": "p", "shape": "cone"}] * 100_000
    with pytest.raises(ValidationError, match=r"parts has 100000 entries, more than the 64"):
        parse_tool_spec(doc, "stapler.toml")
    doc["parts"] = [dict(_doc()["parts"][0], name=f"p{i}") for i in range(MAX_PARTS + 1)]
    with pytest.raises(ValidationError, match=f"parts has {MAX_PARTS + 1} entries"):
        parse_tool_spec(doc, "stapler.toml")
    doc["parts"] = doc["parts"][:MAX_PARTS]
    assert len(parse_tool_spec(doc, "stapler.toml").parts) == MAX_PARTS
    doc["parts"][MAX_PARTS - 1] = dict(doc["parts"][0])
    with pytest.raises(ValidationError, match=r"part names \['p0'\] appear twice"):
        parse_tool_spec(doc, "stapler.toml")


# -------------------------------------------------------------------------- file formats
@pytest.mark.parametrize("name, content, pattern", [
    ("deep.toml", "kind = " + "[" * 600 + "]" * 600, r"nests its arrays and tables 600 levels"),
    ("deep.json", "[" * 100_000 + "]" * 100_000, r"nests its arrays and objects 100000"),
    ("int.json", '{"kind": "tool-spec", "schema_version": 1' + "0" * 5000 + "}",
     r"integer of more than 4300 digits at line 1"),
    ("int.toml", "kind = 'tool-spec'\nschema_version = 1" + "0" * 5000,
     r"integer of more than 4300 digits at line 2, column 18"),
    ("bytes.toml", b'kind = "tool-spec"\nname = "st\xffapler"\n', r"not UTF-8 text: byte 0xff "
     r"at offset 29 \(line 2\)"),
    ("bytes.json", b'{"name": "\xfe"}', r"not UTF-8 text: byte 0xfe at offset 10"),
    ("nan.json", '{"kind": "tool-spec", "length": NaN}', r"NaN at line 1, column 33"),
    ("syntax.toml", "name = [unclosed", r"not valid TOML: .*line 1"),
    ("list.json", "[1, 2]", r"must hold a JSON object, got list"),
])
def test_unparsable_spec_files_are_one_file_format_error(
    tmp_path: Path, name: str, content: str | bytes, pattern: str
) -> None:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    with pytest.raises(FileFormatError, match=pattern) as exc:
        load_tool_spec(p)
    assert str(p) in str(exc.value) and "\n" not in str(exc.value)
    line = _cli_error(["sim", "tool", "check", str(p)])
    assert str(p) in line


# -------------------------------------------------------------------------- keys and types
@pytest.mark.parametrize("doc, pattern", [
    (_with(button__colour=[1, 0, 0, 1]), r"unknown field\(s\) \['colour'\] in button"),
    (_with(parts__1__sise=[0.1]), r"unknown field\(s\) \['sise'\] in parts\['nose'\]"),
    (dict(_doc(), extra=1), r"unknown field\(s\) \['extra'\] in the top level"),
    (_with(parts__2__size="0.01"),
     r"parts\['rear_knob'\]\.size must be a list of 1 finite numbers"),
    (_with(parts__2__size=[True]),
     r"parts\['rear_knob'\]\.size\[0\] must be a finite number, got True"),
    (_with(parts__1="nose"), r"parts\[1\] must be a table, got 'nose'"),
    (_with(parts={"a": 1}), r"parts must be a non-empty list"),
    (_with(button=[1, 2]), r"button must be a table"),
    (_with(name=10**5000), r"name must be a tool name.*got an integer of many digits"),
    (_with(press_mode=["close"]), r"press_mode must be one of \['close', 'open'\]"),
    (_with(parts__0__name="x" * 10_000), r"parts\[0\]\.name must be 1 to 64 letters"),
    (_with(parts__0__collision="yes"), r"parts\['body'\]\.collision must be true or false"),
    (_with(schema_version=True), r"schema_version True"),
    (_with(license={"spdx": 10**5000}), r"license\.spdx must be a string"),
    ({**_doc(), 7: 1}, r"key that is not a string: 7"),
])
def test_wrong_keys_and_types_name_the_key_path(doc: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ToolUseError, match=pattern) as exc:
        parse_tool_spec(doc, "stapler.toml")
    assert "\n" not in str(exc.value) and len(str(exc.value)) < 400


@pytest.mark.parametrize("bad", [1, None, b"stapler.toml", {"kind": "tool-spec"}, 2.5,
                                 ["a.toml"], object()])
def test_readers_given_the_wrong_type_raise_validation_error(bad: object) -> None:
    with pytest.raises(ValidationError, match=r"must be a path \(str or os.PathLike\)"):
        load_tool_spec(bad)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"must be a path"):
        read_tool_spec_document(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [1, None, b"kind", "tool-spec", [1, 2], 2.5])
def test_parse_tool_spec_given_the_wrong_type_raises_validation_error(bad: object) -> None:
    with pytest.raises(ValidationError, match="must be a table of fields"):
        parse_tool_spec(bad)  # type: ignore[arg-type]
    if isinstance(bad, str):
        return
    with pytest.raises(ValidationError, match="source must be a string"):
        parse_tool_spec(_doc(), bad)  # type: ignore[arg-type]
    if bad is not None:
        with pytest.raises(ValidationError, match="base_dir must be a folder"):
            parse_tool_spec(_doc(), "x", bad)  # type: ignore[arg-type]


def test_a_missing_or_odd_spec_path(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="does not exist"):
        load_tool_spec(tmp_path / "missing.toml")
    with pytest.raises(ValidationError, match="is a folder"):
        load_tool_spec(tmp_path)
    with pytest.raises(ToolUseError, match="NUL byte"):
        load_tool_spec("a\0b.toml")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # reading it would block for ever
    with pytest.raises(ValidationError, match="is not a regular file"):
        load_tool_spec(fifo)
    (tmp_path / "spec.yaml").write_text("kind: tool-spec")
    with pytest.raises(ValidationError, match=r"must end in \.toml or \.json"):
        load_tool_spec(tmp_path / "spec.yaml")


# -------------------------------------------------------------------------- two of one name
def test_two_different_specs_of_one_name_are_refused(tmp_path: Path) -> None:
    a = load_tool_spec(STAPLER)
    b = parse_tool_spec(_with(button__stiffness=400.0), str(tmp_path / "b.toml"))
    copy_a = _file(tmp_path, _doc(), "copy.json")
    assert same_tool(a, load_tool_spec(copy_a)) and not same_tool(a, b)
    assert list(distinct_tool_specs([a, load_tool_spec(copy_a)])) == ["stapler"]
    with pytest.raises(ValidationError, match=r"two different specs name the tool 'stapler'"):
        distinct_tool_specs([a, b])
    with pytest.raises(ValidationError, match="must hold tool specs"):
        distinct_tool_specs([a, "stapler"])
    with pytest.raises(ValidationError, match="must be a list of tool specs"):
        distinct_tool_specs("stapler")  # type: ignore[arg-type]


def test_run_protocol_refuses_two_specs_of_one_name(tmp_path: Path) -> None:
    from tooluse.experiment import run_protocol

    a = load_tool_spec(STAPLER)
    b = parse_tool_spec(_with(length=0.2), "b.toml")
    with pytest.raises(ValidationError, match="two different specs name the tool 'stapler'"):
        run_protocol("paper", tmp_path / "results", tools=["stapler"], tool_specs=[a, b],
                     trial="synthetic", progress=False)
    assert not (tmp_path / "results").exists()


def test_the_experiment_command_refuses_two_specs_of_one_name(tmp_path: Path) -> None:
    a = _file(tmp_path, _doc(), "a.json")
    b = _file(tmp_path, _with(length=0.2), "b.json")
    line = _cli_error(["experiment", "--tool-spec", str(a), "--tool-spec", str(b),
                       "--trial", "synthetic", "--results", str(tmp_path / "results")])
    assert "two different specs name the tool 'stapler'" in line
    assert not (tmp_path / "results").exists()


def test_a_spec_named_like_a_builtin_tool_must_be_that_tool(tmp_path: Path) -> None:
    with (BUILTIN_DIR / "drill.toml").open("rb") as f:
        drill = tomllib.load(f)
    assert check_not_builtin(load_tool_spec(BUILTIN_DIR / "drill.toml")) is not None
    copy_file = _file(tmp_path, drill, "my-drill.json")  # an identical copy is fine
    assert same_tool(load_tool_spec(copy_file), TOOL_SPECS["drill"])
    other = copy.deepcopy(drill)
    other["button"]["stiffness"] = 500.0
    other_file = _file(tmp_path, other, "other-drill.json")
    with pytest.raises(ValidationError, match=r"names its tool 'drill', the name of a built-in"):
        check_not_builtin(load_tool_spec(other_file))
    line = _cli_error(["sim", "teach", "--tool-spec", str(other_file), "-o",
                       str(tmp_path / "demo.parquet")])
    assert "the name of a built-in tool" in line
    assert not (tmp_path / "demo.parquet").exists()
    code, _out, err = run_cli(["sim", "tool", "check", str(other_file), "-o",
                              str(tmp_path / "d.png"), "--width", "64", "--height", "32"])
    assert code == 0, err  # checking such a spec is fine: only using it in its place is not


# -------------------------------------------------------------------------- built-ins unchanged
def test_builtin_specs_pass_the_ranges_and_are_read_unchanged() -> None:
    for name, spec in TOOL_SPECS.items():
        with (BUILTIN_DIR / f"{name}.toml").open("rb") as f:
            again = parse_tool_spec(tomllib.load(f), spec.source, BUILTIN_DIR)
        assert same_tool(spec, again)
        assert spec.radius_about_button() < 0.5 and 0 < spec.length < 1
