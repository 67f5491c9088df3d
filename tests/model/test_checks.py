"""tooluse.model.checks: can a learned model be a tool use? (issue 11)"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tooluse.errors import ModelError, ValidationError
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.model.checks import check_tool_use, raise_for_issues
from tooluse.synthetic import synthetic_demo


@pytest.fixture(scope="module")
def learned() -> tuple[ToolUseModel, object]:
    demo = synthetic_demo("tacker").demo
    return ToolUseModel.learn(demo), demo


@pytest.mark.parametrize("tool", ["glue-pen", "drill", "tacker"])
@pytest.mark.parametrize("arm", ["left", "right"])
def test_demonstrated_tool_uses_pass(tool: str, arm: str) -> None:
    demo = synthetic_demo(tool, tool_arm=arm).demo
    model = ToolUseModel.learn(demo)
    assert check_tool_use(model, demo) == []
    assert check_tool_use(model) == []
    raise_for_issues([])  # nothing to raise


def _replace(model: ToolUseModel, index: int, **changes: object) -> ToolUseModel:
    segments = list(model.segments)
    segments[index] = dataclasses.replace(segments[index], **changes)  # type: ignore[arg-type]
    return dataclasses.replace(model, segments=tuple(segments))


def test_no_press_cycle(learned: tuple[ToolUseModel, object]) -> None:
    model, _ = learned
    kept = tuple(s for s in model.segments if s.kind != "hold")
    issues = check_tool_use(dataclasses.replace(model, segments=kept))
    assert [i.kind for i in issues] == ["no-press"]
    with pytest.raises(ModelError, match="no press cycle"):
        raise_for_issues(issues)


def test_a_motion_that_barely_moves(learned: tuple[ToolUseModel, object]) -> None:
    model, _ = learned
    k = next(i for i, s in enumerate(model.segments) if s.kind == "motion")
    start = model.segments[k].start
    near = Pose(start.position + np.array([0.002, 0.0, 0.0]), start.quaternion)
    issues = check_tool_use(_replace(model, k, goal=near))
    assert [(i.kind, i.segment) for i in issues] == [("still", model.segments[k].label)]
    assert "2.0 mm" in issues[0].message


def test_a_still_tool_arm_along_the_demonstration(learned: tuple[ToolUseModel, object]) -> None:
    """The arm returns to where it started: start == goal, yet it moved along the way."""
    model, demo = learned
    k = next(i for i, s in enumerate(model.segments) if s.kind == "motion")
    back = _replace(model, k, goal=model.segments[k].start)
    assert [i.kind for i in check_tool_use(back)] == ["still"]
    assert check_tool_use(back, demo) == []  # type: ignore[arg-type]


def test_a_motion_much_longer_than_the_others(learned: tuple[ToolUseModel, object]) -> None:
    model, _ = learned
    k = next(i for i, s in enumerate(model.segments) if s.kind == "motion")
    long = _replace(model, k, duration=11.5)
    issues = check_tool_use(long)
    assert [i.kind for i in issues] == ["long"]
    assert "11.50 s" in issues[0].message
    assert check_tool_use(long, max_duration_ratio=10.0) == []


def test_arguments_are_validated(learned: tuple[ToolUseModel, object]) -> None:
    model, _ = learned
    with pytest.raises(ModelError):
        check_tool_use("model")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="min_travel"):
        check_tool_use(model, min_travel=float("nan"))
    with pytest.raises(ValidationError, match="max_duration_ratio"):
        check_tool_use(model, max_duration_ratio=0.5)
