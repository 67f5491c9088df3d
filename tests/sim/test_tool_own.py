"""Issue 25: writing a tool of your own. Each mistake a newcomer made that passed silently
(or ended in advice that pointed the wrong way) is caught here, before it costs a model.

The specs are the two worked examples of docs/tools.md (``examples/tools/screwdriver.toml``,
``caulking-gun.toml``) with one mistake each.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path
from typing import Any

import pytest

from tooluse.cli import main
from tooluse.demo import FAILED_DEMONSTRATION_KEY, Demonstration, demonstration_failure
from tooluse.errors import DemonstrationError, ValidationError
from tooluse.sim import tool_check
from tooluse.sim.tool_check import check_tool
from tooluse.sim.tools import TOOL_SPECS, check_not_builtin, new_spec_text
from tooluse.sim.toolspec import (
    load_tool_spec,
    parse_tool_spec,
    tool_spec_digest,
    tool_spec_record,
)

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "tools"
SCREWDRIVER = EXAMPLES / "screwdriver.toml"
CAULKING_GUN = EXAMPLES / "caulking-gun.toml"
STAPLER = Path(__file__).parent / "data" / "stapler.toml"


def _doc(path: Path = SCREWDRIVER) -> dict[str, Any]:
    with path.open("rb") as f:
        return tomllib.load(f)


def _write(tmp_path: Path, doc: dict[str, Any], name: str = "spec.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = 0
    try:
        main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# ------------------------------------------------------------------ the worked examples
@pytest.mark.parametrize("path", [SCREWDRIVER, CAULKING_GUN, STAPLER])
def test_the_worked_examples_pass_the_tool_check(path: Path) -> None:
    result = check_tool(load_tool_spec(path))
    assert result.ok, result.problems
    assert not result.warnings


@pytest.mark.parametrize("name", sorted(TOOL_SPECS))
def test_the_builtin_tools_pass_every_new_check(name: str) -> None:
    result = check_tool(name)
    assert result.ok and not result.warnings, (result.problems, result.warnings)
    assert result.gripper_clearance["press"] >= tool_check.GRIPPER_PRESS_CLEARANCE
    assert set(result.reach) == {"use", "above_use", "press", "approach", "retreat"}


# ------------------------------------------------------------------ tool check finds more
def test_a_grasp_30_cm_above_the_body_is_a_problem_naming_the_grasp(tmp_path: Path) -> None:
    doc = _doc()
    doc["grasp"]["position"] = [-0.30, 0.0, 0.0]  # 30 cm behind the handle's end
    result = check_tool(parse_tool_spec(doc, "bad.toml"))
    assert not result.ok
    assert any("grasp is 290 mm off the tool" in p and "grasp.position" in p
               for p in result.problems), result.problems


def test_a_tip_20_cm_below_the_bit_is_a_problem_naming_the_tip() -> None:
    doc = _doc()
    doc["tip"]["position"] = [0.402, 0.0, 0.0]
    result = check_tool(parse_tool_spec(doc, "bad.toml"))
    assert any("tip is 200 mm off the tool" in p and "tip.position" in p
               for p in result.problems), result.problems


def test_a_grasp_next_to_the_press_is_a_clearance_problem() -> None:
    doc = _doc()
    doc["grasp"]["position"] = [0.070, 0.0, 0.0]  # 10 mm from the press pose along the tool
    result = check_tool(parse_tool_spec(doc, "bad.toml"))
    assert result.gripper_clearance["press"] < tool_check.GRIPPER_PRESS_CLEARANCE
    assert any("the holding gripper (at the grasp) and the pressing gripper" in p
               and "grasp.position" in p for p in result.problems), result.problems


def test_a_tool_beyond_baxters_payload_is_a_problem_naming_the_mass() -> None:
    doc = _doc()
    doc["parts"][0]["mass"] = 4.231  # 4.27 kg in all
    result = check_tool(parse_tool_spec(doc, "heavy.toml"))
    line = next(p for p in result.problems if "payload" in p)
    assert "4.27 kg" in line and "2.2 kg" in line and "parts['handle'].mass" in line


def test_millimetres_typed_as_metres_are_refused_with_the_unit_advice(tmp_path: Path) -> None:
    doc = _doc()
    doc["parts"][0]["size"] = [20, 65]
    with pytest.raises(ValidationError) as info:
        parse_tool_spec(doc, "mm.toml")
    msg = str(info.value)
    assert "parts['handle'].size[0]" in msg and "lengths are in metres" in msg
    assert "20 mm is 0.02 m" in msg and "\n" not in msg


def test_sizes_outside_a_hand_tools_range_are_warned_about() -> None:
    doc = _doc()
    doc["parts"][1]["size"] = [0.0003, 0.6]  # a shaft 1.2 m long and 0.6 mm thin
    spec = parse_tool_spec(doc, "odd.toml")
    warnings = tool_check.size_warnings(spec)
    assert any("parts['shaft'] is 1.20 m long" in w and "parts['shaft'].size" in w
               for w in warnings), warnings
    assert any("parts['shaft'] is 0.60 mm thin" in w for w in warnings), warnings
    assert any("the tool is" in w and "m long" in w for w in warnings)


def test_lengths_are_shown_in_plausible_units() -> None:
    from tooluse.cli.sim import _length

    assert _length(70.93) == "70.93 m" and _length(0.0709) == "71 mm"


def test_an_unreachable_use_pose_names_the_grasp_orientation() -> None:
    doc = _doc()
    doc["use"]["hover_height"] = 0.9  # the use pose 90 cm above P: out of reach
    spec = parse_tool_spec(doc, "far.toml")
    result = check_tool(spec)
    line = next(p for p in result.problems if "cannot reach the use pose" in p)
    assert "grasp.x_axis" in line and "use.x_axis" in line


def test_the_cli_check_exits_1_with_the_problem_and_accepts_a_builtin_name(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = _doc()
    doc["grasp"]["position"] = [-0.30, 0.0, 0.0]
    spec = _write(tmp_path, doc)
    code, out, _ = _cli(["sim", "tool", "check", str(spec)], capsys)
    assert code == 1 and "problem:" in out and "grasp.position" in out
    code, out, _ = _cli(["sim", "tool", "check", "drill", "-o", str(tmp_path / "d.png")], capsys)
    assert code == 0 and out.rstrip().endswith("ok") and (tmp_path / "d.png").exists()


# ------------------------------------------------------------------ validation messages
def test_a_typo_in_a_required_field_names_the_unknown_and_the_missing_key() -> None:
    doc = _doc()
    doc["use"]["hover_hieght"] = doc["use"].pop("hover_height")
    with pytest.raises(ValidationError) as info:
        parse_tool_spec(doc, "typo.toml")
    assert ("unknown key 'hover_hieght' in use (did you mean 'hover_height'?); "
            "use.hover_height is missing") in str(info.value)


def test_a_typo_in_an_optional_field_says_what_was_meant() -> None:
    doc = _doc()
    doc["press"]["approach_distnace"] = doc["press"].pop("approach_distance")
    with pytest.raises(ValidationError, match=r"did you mean 'approach_distance' for "
                       r"'approach_distnace'\?"):
        parse_tool_spec(doc, "typo.toml")


def test_a_typo_in_a_parts_field_names_the_part() -> None:
    doc = _doc()
    doc["parts"][2]["sise"] = doc["parts"][2].pop("size")
    with pytest.raises(ValidationError, match=r"unknown key 'sise' in parts\['bit'\] \(did you "
                       r"mean 'size'\?\); parts\['bit'\]\.size is missing"):
        parse_tool_spec(doc, "typo.toml")


def test_errors_name_parts_by_their_names() -> None:
    doc = _doc()
    doc["parts"][2]["size"] = [0.002, -1.0]
    with pytest.raises(ValidationError, match=r"parts\['bit'\]\.size\[1\] must be between"):
        parse_tool_spec(doc, "bad.toml")


# ------------------------------------------------------------------ built-in names
def test_a_spec_cannot_shadow_a_builtin_name_unless_it_says_so() -> None:
    doc = _doc()
    doc["name"] = "drill"
    with pytest.raises(ValidationError, match=r"shadows_builtin = true"):
        check_not_builtin(parse_tool_spec(doc, "drill.toml"), "--tool-spec")
    doc["shadows_builtin"] = True
    spec = check_not_builtin(parse_tool_spec(doc, "drill.toml"), "--tool-spec")
    assert spec.shadows_builtin
    assert tool_spec_digest(spec) != tool_spec_digest(TOOL_SPECS["drill"])
    with pytest.raises(ValidationError, match=r"shadows_builtin must be true or false"):
        parse_tool_spec(dict(doc, shadows_builtin="yes"), "drill.toml")


def test_the_digest_is_what_the_spec_describes() -> None:
    a, b = load_tool_spec(SCREWDRIVER), parse_tool_spec(_doc(), "elsewhere.toml")
    assert tool_spec_digest(a) == tool_spec_digest(b) == tool_spec_digest(a.for_arm("left"))
    doc = _doc()
    doc["parts"][0]["mass"] = 0.13
    assert tool_spec_digest(parse_tool_spec(doc, "x.toml")) != tool_spec_digest(a)
    record = tool_spec_record(a)
    assert record["name"] == "screwdriver" and record["document"]["name"] == "screwdriver"
    json.dumps(record)  # plain JSON data


def _model_of(tool: str, record: dict[str, Any] | None) -> Any:
    from tooluse.model import ToolUseModel
    from tooluse.synthetic import synthetic_demo

    model = ToolUseModel.learn(synthetic_demo("glue-pen").demo)
    meta = dict(model.metadata)
    if record is not None:
        meta["tool_spec"] = record
    return dataclasses.replace(model, tool=tool, metadata=meta)


def test_sim_run_refuses_another_or_a_missing_spec_for_a_recorded_one(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = load_tool_spec(SCREWDRIVER)
    model_path = tmp_path / "model.json"
    _model_of("screwdriver", tool_spec_record(spec)).save(model_path)
    run = ["sim", "run", str(model_path), "--action-point", "0.68", "-0.10", "-0.15"]
    code, _, err = _cli(run, capsys)
    assert code == 2 and "pass it with --tool-spec FILE" in _one_line_error(err)
    doc = _doc()
    doc["parts"][0]["mass"] = 0.2
    other = _write(tmp_path, doc, "other.json")
    code, _, err = _cli([*run, "--tool-spec", str(other)], capsys)
    line = _one_line_error(err)
    assert code == 2 and "describes another tool" in line and "screwdriver.toml" in line


def test_sim_run_refuses_the_builtin_for_a_model_of_a_shadowing_spec(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = _doc()
    doc.update(name="drill", shadows_builtin=True)
    spec = parse_tool_spec(doc, "my-drill.toml")
    model_path = tmp_path / "model.json"
    _model_of("drill", tool_spec_record(spec)).save(model_path)
    code, _, err = _cli(["sim", "run", str(model_path), "--action-point", "0.68", "-0.10",
                         "-0.15"], capsys)
    line = _one_line_error(err)
    assert code == 2 and "not the built-in 'drill'" in line and "my-drill.toml" in line


def test_models_without_a_recorded_spec_are_not_checked() -> None:
    from tooluse.cli.sim import check_recorded_spec

    check_recorded_spec(None, TOOL_SPECS["drill"], None, "the model")
    check_recorded_spec({}, TOOL_SPECS["drill"], None, "the model")
    check_recorded_spec(tool_spec_record(TOOL_SPECS["drill"]), TOOL_SPECS["drill"], None, "m")


# ------------------------------------------------------------------ failed demonstrations
def _failed(demo: Demonstration) -> Demonstration:
    meta = {**demo.metadata, "monitor": {"success": False, "failure_reason": "button_missed"}}
    return dataclasses.replace(demo, metadata=meta)


def test_the_library_refuses_a_failed_demonstration_unless_allowed() -> None:
    from tooluse.model import ToolUseModel
    from tooluse.synthetic import synthetic_demo

    demo = _failed(synthetic_demo("glue-pen").demo)
    assert demonstration_failure(demo) == "the teacher's run failed: button_missed"
    with pytest.raises(DemonstrationError, match=r"failed demonstration .*allow_failed=True"):
        ToolUseModel.learn(demo)
    with pytest.raises(DemonstrationError, match=r"demonstration 1 .*failed demonstration"):
        ToolUseModel.learn([synthetic_demo("glue-pen").demo, demo])
    assert ToolUseModel.learn(demo, allow_failed=True).tool == "glue-pen"
    with pytest.raises(ValidationError, match=r"allow_failed must be True or False"):
        ToolUseModel.learn(demo, allow_failed="yes")  # type: ignore[arg-type]
    marked = dataclasses.replace(synthetic_demo("glue-pen").demo, metadata={
        FAILED_DEMONSTRATION_KEY: {"reason": "clearance"}})
    assert demonstration_failure(marked) == "marked a failed demonstration (clearance)"
    assert demonstration_failure(synthetic_demo("glue-pen").demo) is None


def test_tooluse_learn_refuses_a_failed_demonstration_strict_or_not(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tooluse.synthetic import synthetic_demo

    path = tmp_path / "demo.parquet"
    _failed(synthetic_demo("glue-pen").demo).to_parquet(path)
    for extra in ([], ["--strict"]):
        code, _, err = _cli(["learn", str(path), "-o", str(tmp_path / "m.json"), *extra], capsys)
        line = _one_line_error(err)
        assert code == 2 and "failed demonstration" in line and "--allow-failed" in line
        assert not (tmp_path / "m.json").exists()
    code, out, _ = _cli(["learn", str(path), "-o", str(tmp_path / "m.json"), "--allow-failed"],
                        capsys)
    assert code == 0 and "warning:" in out and "failed demonstration" in out
    assert (tmp_path / "m.json").exists()


def _closepress(tmp_path: Path) -> Path:
    """The screwdriver with its press pose 7 cm behind the button: the teacher's gripper
    closes on the bare handle (button_missed)."""
    doc = _doc()
    doc["press"]["position"] = [0.010, 0.0, 0.004]
    return _write(tmp_path, doc, "closepress.json")


def test_sim_teach_exits_1_on_a_failed_teacher_run_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = _closepress(tmp_path)
    out_path = tmp_path / "demo.parquet"
    code, out, _ = _cli(["sim", "teach", "--tool-spec", str(spec), "-o", str(out_path)], capsys)
    assert code == 1 and "teacher run: failed: button_missed" in out
    assert "--keep-failed" in out and not out_path.exists()
    code, out, _ = _cli(["sim", "teach", "--tool-spec", str(spec), "-o", str(out_path),
                         "--keep-failed"], capsys)
    assert code == 1 and "marked a failed demonstration" in out and out_path.exists()
    demo = Demonstration.from_parquet(out_path)
    assert demo.metadata[FAILED_DEMONSTRATION_KEY]["reason"] == "button_missed"
    code, _, err = _cli(["learn", str(out_path), "-o", str(tmp_path / "m.json")], capsys)
    assert code == 2 and "failed demonstration" in _one_line_error(err)


def test_the_human_teacher_fails_only_after_its_cap(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = _closepress(tmp_path)
    config = tmp_path / "teacher.toml"
    config.write_text('level = "low"\nmax_redraws = 1\n')
    out_path = tmp_path / "demo.parquet"
    base = ["sim", "teach", "--tool-spec", str(spec), "-o", str(out_path), "--teacher", "human",
            "--teacher-config", str(config)]
    code, out, _ = _cli(base, capsys)
    assert code == 1 and "in 2 draws" in out and not out_path.exists()
    code, out, _ = _cli([*base, "--keep-failed"], capsys)
    assert code == 1 and out_path.exists()
    meta = Demonstration.from_parquet(out_path).metadata
    assert meta[FAILED_DEMONSTRATION_KEY]["reason"] == "button_missed"
    assert meta["human_teacher"]["redraws"] == 1
    assert len(meta["human_teacher"]["redraw_reasons"]) == 2


def test_an_unreachable_teacher_pose_names_the_grasp_and_the_cli_spelling(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = _doc()
    doc["grasp"]["position"] = [-0.30, 0.0, 0.0]
    spec = _write(tmp_path, doc)
    code, out, _ = _cli(["sim", "teach", "--tool-spec", str(spec), "-o",
                         str(tmp_path / "d.parquet")], capsys)
    assert code == 1 and "cannot reach" in out and "grasp.x_axis" in out
    assert "--action-point" in out and not (tmp_path / "d.parquet").exists()


def test_the_clearance_advice_names_the_fix_and_the_cli_spelling() -> None:
    from tooluse.sim.teacher import CLEARANCE_ADVICE

    assert "grasp.position" in CLEARANCE_ADVICE and "--execution paper" in CLEARANCE_ADVICE


# ------------------------------------------------------------------ sim tool list/show/new
def test_sim_tool_list_show_and_new(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _cli(["sim", "tool", "list"], capsys)
    assert code == 0 and all(f"{n}:" in out for n in TOOL_SPECS)
    code, out, _ = _cli(["sim", "tool", "show", "tacker"], capsys)
    shipped = (Path(tooluse_sim_dir()) / "tool_specs" / "tacker.toml").read_text()
    assert code == 0 and out == shipped
    code, _, _ = _cli(["sim", "tool", "show", "drill", "-o", str(tmp_path / "d.toml")], capsys)
    assert code == 0 and load_tool_spec(tmp_path / "d.toml").name == "drill"
    code, _, err = _cli(["sim", "tool", "show", "stapler"], capsys)
    assert code == 2 and "tooluse sim tool list" in _one_line_error(err)
    new = tmp_path / "my.toml"
    code, out, _ = _cli(["sim", "tool", "new", "my-tool", "--like", "glue-pen", "-o", str(new)],
                        capsys)
    assert code == 0 and new.read_text().startswith("# Tool spec of 'my-tool'")
    spec = load_tool_spec(new)
    assert spec.name == "my-tool" and check_tool(spec).ok
    before = new.read_text()
    code, _, err = _cli(["sim", "tool", "new", "other", "-o", str(new)], capsys)
    assert code == 2 and "exists" in _one_line_error(err) and new.read_text() == before
    code, _, err = _cli(["sim", "tool", "new", "drill", "-o", str(tmp_path / "x.toml")], capsys)
    assert code == 2 and "built-in tool's name" in _one_line_error(err)


def tooluse_sim_dir() -> str:
    import tooluse.sim

    return str(Path(tooluse.sim.__file__).parent)


def test_new_spec_text_validates_for_every_builtin() -> None:
    for like in TOOL_SPECS:
        spec = parse_tool_spec(tomllib.loads(new_spec_text("x-tool", like)), "new")
        assert spec.name == "x-tool"


# ------------------------------------------------------------------ one new tool, end to end
def test_the_screwdriver_teaches_and_succeeds_at_a_new_point_recording_its_spec(
        tmp_path: Path) -> None:
    import math

    from tooluse.frames import yaw_pose
    from tooluse.model import ToolUseModel
    from tooluse.sim.executor import ExecutorOptions, execute
    from tooluse.sim.monitor import evaluate
    from tooluse.sim.scene import build_scene
    from tooluse.sim.teacher import seen_action_point, teach

    spec = load_tool_spec(SCREWDRIVER)
    demo = teach(spec, seen_action_point(spec))
    assert demonstration_failure(demo) is None
    path = tmp_path / "demo.parquet"
    demo.to_parquet(path)
    model = ToolUseModel.learn(Demonstration.from_parquet(path))
    digest = tool_spec_digest(spec)
    assert model.metadata["tool_spec"]["digest"] == digest
    model.save(tmp_path / "model.json")
    model = ToolUseModel.load(tmp_path / "model.json")
    assert model.metadata["tool_spec"]["digest"] == digest
    p = yaw_pose((0.68, -0.10, -0.15), math.radians(-10.0))
    scene = build_scene(spec, model.tool_arm, p)
    plan = model.plan(p, {a: scene.neutral_pose(a) for a in ("left", "right")})
    assert plan.metadata["tool_spec"]["digest"] == digest
    episode = execute(scene, plan, seed=0, options=ExecutorOptions.for_execution("aware"))
    outcome = evaluate(episode, scene.tool_spec)
    assert outcome.success, (outcome.failure_reason, outcome.message)


def test_the_examples_follow_the_published_schema() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from tooluse.sim.toolspec import schema_path

    schema = json.loads(schema_path().read_text())
    for path in (SCREWDRIVER, CAULKING_GUN):
        jsonschema.validate(_doc(path), schema)
    jsonschema.validate(dict(_doc(), shadows_builtin=True), schema)


def test_a_table_of_many_unknown_keys_is_reported() -> None:
    doc = _doc()
    doc["use"] = {f"k{i}": 1 for i in range(200_000)}
    with pytest.raises(ValidationError, match=r"use\.(hover_height|x_axis|quat)|use needs"):
        parse_tool_spec(doc, "many.toml")


def test_a_typo_in_an_orientation_is_named() -> None:
    doc = _doc()
    doc["grasp"]["z_axsi"] = doc["grasp"].pop("z_axis")
    with pytest.raises(ValidationError, match=r"grasp needs an orientation.*unknown key "
                       r"'z_axsi' in grasp \(did you mean 'z_axis'\?\)"):
        parse_tool_spec(doc, "typo.toml")
    doc = _doc()
    doc["buton"] = doc.pop("button")
    with pytest.raises(ValidationError, match=r"unknown key 'buton' in the top level \(did you "
                       r"mean 'button'\?\); button is missing"):
        parse_tool_spec(doc, "typo.toml")
