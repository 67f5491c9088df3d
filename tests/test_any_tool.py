"""The learning core takes any tool: a screwdriver's recording imports, learns and plans;
only the simulator needs a spec for it."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tooluse._schema import check_tool
from tooluse.cli import app, main
from tooluse.demo import Demonstration
from tooluse.errors import ValidationError
from tooluse.io.export import export_demonstration
from tooluse.model import ToolUseModel
from tooluse.plan import Plan
from tooluse.synthetic import synthetic_demo

runner = CliRunner()


@pytest.mark.parametrize("name", ["screwdriver", "caulking-gun", "spray-bottle2", "x"])
def test_tool_names_are_lower_case_slugs(name: str) -> None:
    assert check_tool("tool", name) == name


@pytest.mark.parametrize("name", ["Screwdriver", "spray bottle", "-gun", "gun-", "a--b", "",
                                  "glue_pen", "x" * 65, 3])
def test_other_tool_names_are_refused(name: object) -> None:
    with pytest.raises(ValidationError, match="must be a tool name"):
        check_tool("tool", name)


def _screwdriver_demo() -> Demonstration:
    return dataclasses.replace(synthetic_demo("drill", seed=1).demo, tool="screwdriver")


def test_a_screwdriver_demonstration_learns_and_plans(tmp_path: Path) -> None:
    demo = _screwdriver_demo()
    demo.to_parquet(tmp_path / "d.parquet")
    assert Demonstration.from_parquet(tmp_path / "d.parquet").tool == "screwdriver"
    model = ToolUseModel.learn(demo, method="dmp")
    model.save(tmp_path / "m.json")
    back = ToolUseModel.load(tmp_path / "m.json")
    assert back.tool == "screwdriver"
    plan = back.plan(demo.action_point())
    assert plan.tool == "screwdriver"
    plan.to_parquet(tmp_path / "p.parquet")
    assert Plan.from_parquet(tmp_path / "p.parquet").tool == "screwdriver"
    # nothing from the frames to the plan depends on the tool's name
    same = ToolUseModel.learn(dataclasses.replace(demo, tool="drill"), method="dmp")
    other = same.plan(demo.action_point())
    for arm in ("left", "right"):
        np.testing.assert_array_equal(plan.arms[arm].positions, other.arms[arm].positions)


def test_a_bag_recorded_with_an_unknown_tool_imports_learns_and_plans(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo = _screwdriver_demo()
    bag = export_demonstration(demo, tmp_path / "rec.bag", marker_id=4)
    out = tmp_path / "demo.parquet"
    res = runner.invoke(app, ["import", str(bag), "-o", str(out), "--tool", "screwdriver",
                              "--tool-arm", demo.tool_arm, "--marker-id", "4", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert Demonstration.from_parquet(out).tool == "screwdriver"
    model = tmp_path / "m.json"
    res = runner.invoke(app, ["learn", str(out), "-o", str(model)])
    assert res.exit_code == 0, res.output
    assert json.loads(model.read_text())["tool"] == "screwdriver"
    p = demo.action_point().position
    res = runner.invoke(app, ["plan", str(model), "--action-point", str(p[0] - 0.05), str(p[1]),
                              str(p[2]), "-o", str(tmp_path / "plan.parquet")])
    assert res.exit_code == 0, res.output
    assert "plan: screwdriver" in res.output
    # the simulator says what it needs
    with pytest.raises(SystemExit) as exc:
        main(["sim", "run", str(model), "--action-point", "0.7", "-0.1", "-0.15"])
    assert exc.value.code == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "no spec for the tool 'screwdriver'" in err and "--tool-spec FILE" in err


def test_import_refuses_a_tool_name_that_is_not_a_slug(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = export_demonstration(_screwdriver_demo(), tmp_path / "rec.bag", marker_id=4)
    with pytest.raises(SystemExit) as exc:
        main(["import", str(bag), "-o", str(tmp_path / "d.parquet"), "--tool", "Screw Driver",
              "--tool-arm", "right", "--marker-id", "4", "--no-progress"])
    assert exc.value.code == 2
    assert "must be a tool name" in capsys.readouterr().err
