"""Acceptance: a fourth tool that exists only as a spec file (tests/sim/data/stapler.toml) is
taught, learned and run at new action points, as the built-in tools are."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tooluse.errors import UnreachableError
from tooluse.frames import yaw_pose
from tooluse.model import ToolUseModel
from tooluse.sim.executor import ExecutorOptions, execute
from tooluse.sim.monitor import Outcome, evaluate
from tooluse.sim.scene import build_scene
from tooluse.sim.teacher import HUMAN_CLEARANCE, seen_action_point, teach_run
from tooluse.sim.toolspec import load_tool_spec

STAPLER = Path(__file__).with_name("data") / "stapler.toml"
#: new action points (x, y, z in m; yaw in deg), 4-13 cm from the seen one, chosen before
#: any run of the stapler at them
NEW_POINTS = [((0.68, -0.10, -0.15), -10.0), ((0.62, -0.16, -0.15), 20.0),
              ((0.74, 0.0, -0.15), -25.0)]


@pytest.fixture(scope="module")
def taught():
    spec = load_tool_spec(STAPLER)
    return spec, teach_run(spec, seen_action_point(spec), seed=0)


@pytest.mark.slow
def test_the_teacher_demonstrates_a_tool_it_knows_only_from_its_spec(taught) -> None:
    spec, result = taught
    demo = result.demonstration
    assert demo.tool == "stapler"
    assert result.outcome.success, result.outcome.message
    meta = demo.metadata
    assert meta["human_clearance"]["kept"], meta["human_clearance"]["violations"]
    assert meta["clearances"]["free"]["tool"]["distance"] >= HUMAN_CLEARANCE["tool"]
    assert meta["release_clearance"] == spec.radius_about_button()
    # the script comes from the spec: the button arm's press pose is the spec's
    press = result.script.key_poses["press"]
    want = demo.action_point() @ spec.action_from_tool @ spec.tool_from_press
    assert press.distance_to(want)[0] < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize(("xyz", "yaw"), NEW_POINTS)
def test_the_learned_stapler_works_at_new_action_points(taught, xyz, yaw) -> None:
    spec, result = taught
    model = ToolUseModel.learn(result.demonstration, method="dmp")
    p = yaw_pose(xyz, math.radians(yaw))
    scene = build_scene(spec, model.tool_arm, p)
    assert scene.tool_spec is spec  # one object, passed down
    plan = model.plan(p, {a: scene.neutral_pose(a) for a in ("left", "right")})
    try:
        episode = execute(scene, plan, seed=0, options=ExecutorOptions.for_execution("aware"))
        outcome = evaluate(episode, scene.tool_spec)
    except UnreachableError as exc:
        outcome = Outcome.unreachable(str(exc), getattr(exc, "reason", "unreachable"))
    assert outcome.success, f"{outcome.failure_reason}: {outcome.message}"
