"""The scripted teacher keeps a careful person's clearances, and the executor's posture follows
the demonstrated joints."""

from __future__ import annotations

import numpy as np
import pytest

from tooluse._schema import ARMS, TOOLS
from tooluse.errors import DemonstrationError
from tooluse.sim.teacher import (
    HUMAN_CLEARANCE,
    clearance_violations,
    seen_action_point,
    teach_run,
)


@pytest.fixture(scope="module", params=[(t, "right") for t in TOOLS] + [("drill", "left")])
def taught(request):
    tool, tool_arm = request.param
    return teach_run(tool, seen_action_point(tool, tool_arm), tool_arm=tool_arm, seed=0)


def test_the_teacher_keeps_human_clearance(taught) -> None:
    meta = taught.demonstration.metadata
    c = meta["clearances"]
    assert meta["human_clearance"]["kept"], meta["human_clearance"]["violations"]
    assert c["pairs"]["body"]["distance"] >= HUMAN_CLEARANCE["body"]
    assert c["free"]["arm"]["distance"] >= HUMAN_CLEARANCE["arm"]
    assert c["free"]["tool"]["distance"] >= HUMAN_CLEARANCE["tool"]
    assert c["joint_limit"]["distance"] >= HUMAN_CLEARANCE["joint_limit"]
    assert taught.outcome.success, taught.outcome.message
    assert 0.1 < meta["release_clearance"] < 0.3


def test_a_violation_is_named() -> None:
    bad = {
        "pairs": {"body": {"distance": 0.01, "body_a": "head", "body_b": "left_upper_elbow",
                           "time": 7.0}},
        "free": {},
        "joint_limit": {"distance": 0.5, "joint": "left_w0", "time": 1.0},
    }
    (line,) = clearance_violations(bad)
    assert "left_upper_elbow" in line and "10.0 mm" in line and "t=7.00 s" in line


def test_a_demonstration_that_breaks_them_is_refused(monkeypatch) -> None:
    import tooluse.sim.teacher as teacher

    monkeypatch.setattr(teacher, "HUMAN_CLEARANCE", {**HUMAN_CLEARANCE, "body": 0.5})
    with pytest.raises(DemonstrationError, match="careful teacher's clearances"):
        teach_run("glue-pen", seen_action_point("glue-pen"), seed=0)


def test_posture_follows_the_demonstrated_joints(taught) -> None:
    """At the demonstrated P the commanded joints stay on the demonstrated branch: closer to
    the demonstration's joints than with a neutral posture target, within 0.1 rad at the
    elbows (e0, e1)."""
    from tooluse.model import ToolUseModel
    from tooluse.sim.executor import ExecutorOptions, _prepare
    from tooluse.sim.scene import build_scene

    demo = taught.demonstration
    model = ToolUseModel.learn(demo)
    p = demo.action_point()
    scene = build_scene(demo.tool, demo.tool_arm, p)
    plan = model.plan(p, {a: scene.neutral_pose(a) for a in ARMS})
    errors = {}
    for posture in ("demonstration", "neutral"):
        prep = _prepare(scene, plan, ExecutorOptions(posture=posture), None)
        ref = prep.schedule.reference
        worst = 0.0
        for arm in ARMS:
            r = ref[arm]
            assert r is not None
            ok = np.all(np.isfinite(r), axis=1)
            worst = max(worst, float(np.max(np.abs(prep.sweep.commands[arm][ok] - r[ok])[:, 2:4])))
        errors[posture] = worst
    assert errors["demonstration"] < 0.1, errors  # measured: 0.06 rad; neutral: 1.35 rad
    assert errors["demonstration"] < errors["neutral"], errors
