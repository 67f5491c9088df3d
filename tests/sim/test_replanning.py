"""Regression tests of replanning on two held-out points where the collision-aware
execution without it refuses the plan (extended protocol, nominal condition, master seed
1, the points the replanning was developed on):

* glue pen p037: the button arm's return ends 30 mm short of neutral, held off by the tool
  arm's gripper until that arm has left; it may wait there (arrival before its next step);
* tacker p030: the button arm's approach runs its wrist onto a joint limit; a slowed-down
  collision-free joint transit replaces the middle of the approach.
"""

from __future__ import annotations

import numpy as np
import pytest

from tooluse.experiment import teach_seed
from tooluse.experiment.trial import teach_demonstration
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.sim.executor import ExecutorOptions, execute
from tooluse.sim.monitor import evaluate
from tooluse.sim.plan_check import PlanRejected
from tooluse.sim.scene import build_scene

POINTS = {
    "glue-pen": Pose(np.array([0.6841592756342133, 0.15985606233978128, -0.15]),
                     np.array([0.0, 0.0, 0.07386592618555703, 0.9972681810570063])),
    "tacker": Pose(np.array([0.5316116219278851, 0.010458363797820835, -0.15]),
                   np.array([0.0, 0.0, 0.25293451461280947, 0.9674834010553269])),
}


def _case(tool: str):  # type: ignore[no-untyped-def]
    demo = teach_demonstration(tool, "right", teach_seed(1, tool))  # as the experiment does
    model = ToolUseModel.learn(demo, method="dmp")
    scene = build_scene(tool, "right", action_point=POINTS[tool])
    starts = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    return scene, model.plan(POINTS[tool], starts, 1.0)


@pytest.mark.parametrize("tool", sorted(POINTS))
def test_replanning_turns_a_refused_plan_into_a_tool_use(tool: str) -> None:
    scene, plan = _case(tool)
    with pytest.raises(PlanRejected) as info:
        execute(scene, plan, options=ExecutorOptions.noreplan())
    assert info.value.reason == "unreachable"
    episode = execute(scene, plan, options=ExecutorOptions())
    outcome = evaluate(episode, scene.tool_spec)
    assert outcome.success, outcome.message
    check = episode.metadata["execution"]["plan_check"]
    assert check["ok"]
    transits = check.get("transits", [])
    if tool == "tacker":
        assert transits, "the approach needs a transit"
        for tr in transits:
            assert tr["arm"] == scene.button_arm and tr["delay"] >= 0.0
            assert tr["waypoints"] is not None and len(tr["waypoints"]) >= 2
        # the delays lengthen the episode beyond the plan's own time
        assert episode.times[-1] > plan.duration
    else:
        assert not transits  # waiting was enough
