"""Tool spec files: the built-in tools as data, validation that names the field, meshes,
inertia, the press check and the ``tooluse sim tool check`` command."""

from __future__ import annotations

import copy
import json
import struct
import tomllib
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from tooluse.cli import app, main
from tooluse.errors import FileFormatError, SchemaVersionError, ValidationError
from tooluse.frames import Pose
from tooluse.sim.collision import tool_radius
from tooluse.sim.tool_check import check_tool
from tooluse.sim.tools import BUILTIN_DIR, TOOL_SPECS, add_tool, resolve_tool, tool_spec
from tooluse.sim.toolspec import (
    TOOL_SPEC_SCHEMA_VERSION,
    ToolSpec,
    load_tool_spec,
    parse_tool_spec,
    schema_path,
)

DATA = Path(__file__).with_name("data")
STAPLER = DATA / "stapler.toml"
runner = CliRunner()


def _doc() -> dict[str, Any]:
    with STAPLER.open("rb") as f:
        return tomllib.load(f)


# --------------------------------------------------------------------------- built-ins
@pytest.mark.parametrize("tool", ["glue-pen", "drill", "tacker"])
def test_builtin_tools_are_spec_files_in_the_package(tool: str) -> None:
    path = BUILTIN_DIR / f"{tool}.toml"
    assert path.is_file()
    spec = TOOL_SPECS[tool]
    assert spec.name == tool and spec.source == str(path)
    again = load_tool_spec(path)  # reading the file again gives the same numbers
    for field in ("grip_from_tool", "tool_from_tip", "tool_from_press", "tool_from_approach",
                  "action_from_tool"):
        a, b = getattr(spec, field), getattr(again, field)
        assert np.array_equal(a.position, b.position) and np.array_equal(a.quaternion,
                                                                         b.quaternion)
    # the teacher's release clearance: the same as the collision module's tool radius
    assert spec.radius_about_button() == tool_radius(spec)


def test_builtin_specs_are_shared_objects() -> None:
    for tool in TOOL_SPECS:
        assert resolve_tool(tool) is TOOL_SPECS[tool]
        left = resolve_tool(tool, "left")
        assert resolve_tool(tool, "left") is left  # mirrored once, then shared
        assert left.arm == "left" and left.for_arm("right") is TOOL_SPECS[tool]
        assert resolve_tool(left, "left") is left


def test_builtin_spec_files_follow_the_published_schema() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads(schema_path().read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    for path in [*sorted(BUILTIN_DIR.glob("*.toml")), STAPLER]:
        with path.open("rb") as f:
            jsonschema.validate(tomllib.load(f), schema)
    from tooluse.sim.monitor import Tolerances

    assert set(schema["properties"]["monitor"]["properties"]) == set(
        Tolerances.__dataclass_fields__
    )
    assert schema["properties"]["schema_version"]["const"] == TOOL_SPEC_SCHEMA_VERSION


# --------------------------------------------------------------------------- a new tool
def test_a_tool_of_ones_own_loads_from_toml_and_json_alike(tmp_path: Path) -> None:
    spec = load_tool_spec(STAPLER)
    assert spec.name == "stapler" and spec.press_mode == "close"
    assert spec.mass == pytest.approx(0.25 + 0.10 + 0.02 + 0.006)
    assert {p.kind for p in spec.parts} == {"box", "sphere"}
    # two axes given, the third is their cross product
    np.testing.assert_allclose(spec.tool_from_tip.rotation.as_matrix(),
                               [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-12)
    # in use the tip is hover_height above P, pointing along P's -z
    tip = spec.action_from_tool @ spec.tool_from_tip
    np.testing.assert_allclose(tip.position, [0.0, 0.0, 0.01], atol=1e-12)
    np.testing.assert_allclose(tip.rotation.apply([0, 0, 1.0]), [0, 0, -1.0], atol=1e-12)
    # the approach: 8 cm back along the press pose's -z
    back = spec.tool_from_press.inverse() @ spec.tool_from_approach
    np.testing.assert_allclose(back.position, [0, 0, -0.08], atol=1e-12)
    path = tmp_path / "stapler.json"
    path.write_text(json.dumps(_doc()))
    other = load_tool_spec(path)
    assert other.mass == spec.mass
    np.testing.assert_array_equal(other.action_from_tool.quaternion,
                                  spec.action_from_tool.quaternion)


def test_a_spec_compiles_with_the_agreed_names_and_its_mass() -> None:
    spec = load_tool_spec(STAPLER)
    ms = mujoco.MjSpec()
    names = add_tool(ms, ms.worldbody, spec, Pose.identity(), freejoint=True)
    model = ms.compile()
    assert names.geoms == ("tool/body", "tool/nose", "tool/rear_knob")
    assert model.body_subtreemass[model.body("tool/body").id] == pytest.approx(spec.mass)
    assert model.geom("tool/rear_knob").type == mujoco.mjtGeom.mjGEOM_SPHERE


def test_the_left_arm_mirror_of_a_spec_is_the_mirror_image() -> None:
    spec = load_tool_spec(STAPLER)
    left = spec.for_arm("left")
    s = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(left.action_from_tool.position,
                               s @ spec.action_from_tool.position, atol=1e-12)
    assert left.for_arm("right") is spec
    np.testing.assert_array_equal(left.grip_from_tool.quaternion, spec.grip_from_tool.quaternion)


def _with(change: dict[str, Any]) -> dict[str, Any]:
    doc = copy.deepcopy(_doc())
    for dotted, value in change.items():
        *path, key = dotted.split(".")
        node: Any = doc
        for p in path:
            node = node[int(p)] if p.isdigit() else node[p]
        if value is KeyError:
            del node[key]
        else:
            node[key] = value
    return doc


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"tip": KeyError}, r"tip is missing"),
        ({"press_mode": "squeeze"}, r"press_mode must be one of \['close', 'open'\]"),
        ({"name": "Stapler"}, r"name must be a tool name"),
        ({"grasp.x_axis": [0.0, 1.0, 0.0], "grasp.z_axis": [0.0, 1.0, 0.0]},
         r"axes of grasp must be orthonormal"),
        ({"grasp.x_axis": [0.0, 2.0, 0.0]}, r"grasp\.x_axis must be a unit vector"),
        ({"button.release_threshold": 0.005}, r"release_threshold < press_threshold"),
        ({"button.travel": -0.006}, r"button\.travel must be positive"),
        ({"button.colour": [1, 0, 0, 1]}, r"unknown field\(s\) \['colour'\] in button"),
        ({"parts.0.shape": "cone"}, r"parts\['body'\]\.shape must be one of"),
        ({"parts.1.size": [0.01, 0.02]}, r"parts\['nose'\]\.size must be a list of 3"),
        ({"parts.0.mass": KeyError}, r"parts\['body'\]\.mass is missing"),
        ({"use.z_axis": [0.0, 0.0, -1.0], "use.x_axis": [0.0, -1.0, 0.0]},
         r"in use the tip points 180\.0 deg away from P's -z"),
        ({"monitor": {"tip_lateral": 0.02, "tip_wobble": 1.0}},
         r"monitor\.tip_wobble is not a monitor tolerance"),
        ({"monitor": {"tip_lateral": -0.02}}, r"Tolerances\.tip_lateral must be positive"),
        ({"tip.quat": [0.0, 0.0, 0.0, 1.0]}, r"tip\.quat must be given without"),
        ({"parts.0.mesh": "body.stl"}, r"unknown field\(s\) \['mesh'\] in parts\['body'\]"),
    ],
)
def test_each_bad_spec_has_an_error_naming_the_field(change: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ValidationError, match=pattern):
        parse_tool_spec(_with(change), "stapler.toml")


def test_schema_version_and_kind_are_checked(tmp_path: Path) -> None:
    with pytest.raises(SchemaVersionError, match="schema_version 2"):
        parse_tool_spec(_with({"schema_version": 2}))
    with pytest.raises(SchemaVersionError, match="kind must be 'tool-spec'"):
        parse_tool_spec(_with({"kind": "model"}))
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed")
    with pytest.raises(FileFormatError, match="not valid TOML"):
        load_tool_spec(bad)
    with pytest.raises(ValidationError, match="does not exist"):
        load_tool_spec(tmp_path / "missing.toml")


def test_monitor_tolerances_of_a_spec_reach_the_monitor() -> None:
    spec = parse_tool_spec(_with({"monitor": {"tip_lateral": 0.02}}))
    assert spec.monitor_tolerances().tip_lateral == 0.02
    assert TOOL_SPECS["drill"].monitor_tolerances() == load_tool_spec(STAPLER).monitor_tolerances()


def _write_cube_stl(path: Path, half: float) -> None:
    corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half)
                        for z in (-half, half)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    out = bytearray(80) + struct.pack("<I", len(faces))
    for f in faces:
        out += struct.pack("<3f", 0.0, 0.0, 0.0)
        for i in f:
            out += struct.pack("<3f", *corners[i])
        out += struct.pack("<H", 0)
    path.write_bytes(bytes(out))


def test_a_licensed_visual_mesh_is_drawn_but_never_collides(tmp_path: Path) -> None:
    _write_cube_stl(tmp_path / "shell.stl", 0.02)
    doc = _doc()
    doc["parts"].append({"name": "shell", "shape": "mesh", "mesh": "shell.stl",
                         "position": [0.0, 0.0, 0.0], "rgba": [0.2, 0.2, 0.2, 0.5]})
    with pytest.raises(ValidationError, match=r"needs a \[license\] table"):
        parse_tool_spec(doc, "s.toml", tmp_path)
    doc["license"] = {"spdx": "CC0-1.0", "author": "tests", "source": "generated"}
    spec = parse_tool_spec(doc, "s.toml", tmp_path)
    assert spec.parts[-1].collision is False
    assert dict(spec.license)["spdx"] == "CC0-1.0"
    ms = mujoco.MjSpec()
    names = add_tool(ms, ms.worldbody, spec, Pose.identity())
    model = ms.compile()
    g = model.geom("tool/shell")
    assert g.type == mujoco.mjtGeom.mjGEOM_MESH and g.contype == 0 and g.conaffinity == 0
    assert "tool/shell" not in names.geoms
    assert model.body_subtreemass[model.body("tool/body").id] == pytest.approx(spec.mass)
    doc["parts"][-1]["collision"] = True
    with pytest.raises(ValidationError, match=r"parts\['shell'\]\.collision must be false"):
        parse_tool_spec(doc, "s.toml", tmp_path)


def test_explicit_inertia_replaces_the_parts_masses() -> None:
    doc = _doc()
    for p in doc["parts"]:
        del p["mass"]
    doc["inertial"] = {"mass": 0.5, "position": [0.01, 0.0, -0.01],
                       "diaginertia": [2e-4, 9e-4, 9e-4]}
    spec = parse_tool_spec(doc)
    assert spec.mass == pytest.approx(0.506)
    ms = mujoco.MjSpec()
    add_tool(ms, ms.worldbody, spec, Pose.identity())
    model = ms.compile()
    body = model.body("tool/body").id
    assert model.body_mass[body] == pytest.approx(0.5)
    np.testing.assert_allclose(model.body_ipos[body], [0.01, 0.0, -0.01])
    doc["inertial"]["diaginertia"] = [1e-4, 1e-4, 9e-4]
    with pytest.raises(ValidationError, match=r"inertial\.diaginertia must be physical"):
        parse_tool_spec(doc)


def test_an_axis_turns_a_cylinder() -> None:
    doc = _doc()
    doc["parts"].append({"name": "pin", "shape": "cylinder", "size": [0.003, 0.02],
                         "axis": [0.0, 1.0, 0.0], "mass": 0.001})
    part = parse_tool_spec(doc).parts[-1]
    w, x, y, z = part.quat_wxyz
    np.testing.assert_allclose(Rotation.from_quat([x, y, z, w]).apply([0, 0, 1.0]), [0, 1, 0],
                               atol=1e-12)


def test_unknown_tools_need_a_spec() -> None:
    with pytest.raises(ValidationError, match=r"tool must be one of.*needs a spec"):
        tool_spec("screwdriver")
    with pytest.raises(ValidationError, match="tool must be one of"):
        resolve_tool(42)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- press check
@pytest.mark.parametrize("tool", ["glue-pen", "drill", "tacker", "stapler"])
def test_the_press_check_presses_every_sound_tool(tool: str) -> None:
    spec: str | ToolSpec = load_tool_spec(STAPLER) if tool == "stapler" else tool
    result = check_tool(spec)
    assert result.ok, result.problems
    assert result.max_travel >= resolve_tool(spec).press_threshold
    assert result.approach_contacts == 0 and result.tip_tilt < 1e-9


def test_the_press_check_finds_a_press_pose_that_misses_the_button() -> None:
    result = check_tool(parse_tool_spec(_with({"press.position": [-0.02, 0.0, 0.004]})))
    assert not result.ok
    assert any("pushed the button only" in p for p in result.problems)


# --------------------------------------------------------------------------- the CLI
def test_tool_check_command(tmp_path: Path) -> None:
    png = tmp_path / "stapler.png"
    res = runner.invoke(app, ["sim", "tool", "check", str(STAPLER), "-o", str(png),
                              "--width", "320", "--height", "160"])
    assert res.exit_code == 0, res.output
    assert "tool 'stapler'" in res.output and "ok" in res.output
    import imageio.v3 as iio

    image = iio.imread(png)
    assert image.shape == (160, 320, 3) and image.std() > 5  # a picture, not a blank


def _fails(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """The one-line error of a command that must end with exit code 2."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return " ".join(err.split())


def test_tool_check_command_names_the_bad_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_with({"button.normal": [0.0, 0.0, 2.0]})))
    assert "button.normal must be a unit vector" in _fails(["sim", "tool", "check", str(bad)],
                                                           capsys)


def test_sim_commands_take_a_tool_spec_and_refuse_a_tool_without_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "scene.png"
    res = runner.invoke(app, ["sim", "render", "-o", str(png), "--tool-spec", str(STAPLER),
                              "--width", "160", "--height", "120"])
    assert res.exit_code == 0, res.output
    assert png.is_file()
    err = _fails(["sim", "teach", "--tool", "screwdriver", "-o", str(tmp_path / "d.parquet")],
                 capsys)
    assert "no spec for the tool 'screwdriver'" in err and "--tool-spec" in err
    err = _fails(["sim", "teach", "--tool", "drill", "--tool-spec", str(STAPLER), "-o",
                  str(tmp_path / "d.parquet")], capsys)
    assert "describes the tool 'stapler'" in err


# --------------------------------------------------------------------------- properties
@given(st.integers(0, 2**32 - 1), st.sampled_from([("x_axis", "y_axis"), ("y_axis", "z_axis"),
                                                  ("x_axis", "z_axis"), None]))
@settings(max_examples=40, deadline=None)
def test_any_two_axes_or_a_quaternion_give_the_same_frame(seed: int, axes) -> None:
    """A frame written as two axes, three axes or a quaternion parses to the same rotation,
    and the tip stays hover_height above P pointing down whatever the grasp."""
    rot = Rotation.random(random_state=seed)
    m = rot.as_matrix()
    doc = _doc()
    grasp: dict[str, Any] = {"position": [-0.05, 0.0, 0.0]}
    if axes is None:
        grasp["quat"] = rot.as_quat().tolist()
    else:
        for name in axes:
            grasp[name] = m[:, "xyz".index(name[0])].tolist()
    doc["grasp"] = grasp
    spec = parse_tool_spec(doc)
    got = spec.tool_from_grasp.rotation
    assert (got.inv() * rot).magnitude() < 1e-9
    tip = spec.action_from_tool @ spec.tool_from_tip
    np.testing.assert_allclose(tip.position, [0.0, 0.0, 0.01], atol=1e-12)


@given(st.integers(0, 2**32 - 1), st.booleans())
@settings(max_examples=40, deadline=None)
def test_a_part_axis_is_where_its_z_goes(seed: int, down: bool) -> None:
    rng = np.random.default_rng(seed)
    a = np.array([0.0, 0.0, -1.0]) if down else rng.normal(size=3)
    a /= np.linalg.norm(a)
    doc = _doc()
    doc["parts"].append({"name": "pin", "shape": "capsule", "size": [0.003, 0.02],
                         "axis": a.tolist(), "mass": 0.001})
    w, x, y, z = parse_tool_spec(doc).parts[-1].quat_wxyz
    np.testing.assert_allclose(Rotation.from_quat([x, y, z, w]).apply([0, 0, 1.0]), a,
                               atol=1e-9)
