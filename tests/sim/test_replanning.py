"""Regression tests of replanning on held-out points where the collision-aware execution
without it refuses the plan (extended protocol, nominal condition):

master seed 1, the points the first replanning rules were developed on:

* glue pen p037: the button arm's return ends 30 mm short of neutral, held off by the tool
  arm's gripper until that arm has left; it may wait there (arrival before its next step);
* tacker p030: the button arm's approach runs its wrist onto a joint limit; a slowed-down
  collision-free joint transit replaces the middle of the approach.

master seed 2, refused also by those rules, turned into tool use by the wider ones
(``ExecutorOptions.replan_on``, ``transit_goals``, ``transit_close``):

* tacker p012 (x = 0.503 m): 6-10 cm before the button the re-expressed approach leaves the
  arm's workspace, and 2-4 cm before it passes inside the head/torso margin; a transit
  that keeps the path only within the tracking tolerance of the press pose does it;
* drill p034 (x = 0.514 m): the approach cannot be tracked either, and the check first
  names the consequence, a finger in the drill's body at the retreat; replanning starts at
  the untracked approach, to a goal on the shoulder's joint stop.

Table I (paper protocol, master seed 0), drill c02: a plan accepted by the check whose
button arm leaves neutral with its shoulder and elbow at their velocity limits; the servos
lag those commands and a finger touches the drill's body. Time scaling
(``ExecutorOptions.time_scaling="saturation"``) runs those stretches slower.
"""

from __future__ import annotations

import numpy as np
import pytest

from tooluse.experiment import teach_seed
from tooluse.experiment.trial import teach_demonstration
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.sim.executor import RULES_BEFORE, ExecutorOptions, execute
from tooluse.sim.monitor import evaluate
from tooluse.sim.plan_check import PlanRejected
from tooluse.sim.scene import build_scene

POINTS = {
    "glue-pen": Pose(np.array([0.6841592756342133, 0.15985606233978128, -0.15]),
                     np.array([0.0, 0.0, 0.07386592618555703, 0.9972681810570063])),
    "tacker": Pose(np.array([0.5316116219278851, 0.010458363797820835, -0.15]),
                   np.array([0.0, 0.0, 0.25293451461280947, 0.9674834010553269])),
}


#: seed 2 (tool, point id) -> P
WIDE_POINTS = {
    ("tacker", "p012"): Pose(np.array([0.5029050258837967, -0.0701403645166751, -0.15]),
                             np.array([0.0, 0.0, 0.029280722018224285, 0.9995712277362186])),
    ("drill", "p034"): Pose(np.array([0.5141932670604946, 0.06999221673860839, -0.15]),
                            np.array([0.0, 0.0, 0.22862134594205694, 0.9735154236988967])),
}

#: the replanning rules before the wider ones
BEFORE = RULES_BEFORE


def _case(tool: str, point: Pose | None = None, master_seed: int = 1):  # type: ignore[no-untyped-def]
    point = POINTS[tool] if point is None else point
    # as the experiment teaches
    demo = teach_demonstration(tool, "right", teach_seed(master_seed, tool))
    model = ToolUseModel.learn(demo, method="dmp")
    scene = build_scene(tool, "right", action_point=point)
    starts = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    return scene, model.plan(point, starts, 1.0)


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
    # accepted by the rules before the wider ones: it runs exactly as with them
    before = execute(scene, plan, options=ExecutorOptions(**BEFORE))  # type: ignore[arg-type]
    for arm in ("left", "right"):
        assert before.joint_positions[arm].tobytes() == episode.joint_positions[arm].tobytes()
    assert before.metadata["execution"] == episode.metadata["execution"]


@pytest.mark.parametrize("key", sorted(WIDE_POINTS))
def test_wider_replanning_turns_a_plan_refused_before_into_a_tool_use(key) -> None:
    tool, _pid = key
    scene, plan = _case(tool, WIDE_POINTS[key], master_seed=2)
    with pytest.raises(PlanRejected) as info:
        execute(scene, plan, options=ExecutorOptions(**BEFORE))  # type: ignore[arg-type]
    assert info.value.reason == ("unreachable" if tool == "tacker" else "predicted_collision")
    episode = execute(scene, plan, options=ExecutorOptions())
    outcome = evaluate(episode, scene.tool_spec)
    assert outcome.success, outcome.message
    check = episode.metadata["execution"]["plan_check"]
    assert check["ok"]
    approach = next(i for i, s in enumerate(plan.steps)
                    if s.arm == scene.button_arm and s.label.endswith(".before"))
    transits = check["transits"]
    assert any(tr["step"] == approach and tr["arm"] == scene.button_arm for tr in transits)
    for tr in transits:
        assert tr["waypoints"] is not None and len(tr["waypoints"]) >= 2


def test_time_scaling_lets_the_servos_follow_a_saturated_approach() -> None:
    point = Pose(np.array([0.55, 0.02, -0.15]), np.array([0.0, 0.0, 0.0, 1.0]))  # c02
    scene, plan = _case("drill", point, master_seed=0)
    plain = execute(scene, plan, options=ExecutorOptions(time_scaling="none"))
    outcome = evaluate(plain, scene.tool_spec)
    assert plain.metadata["execution"]["plan_check"]["ok"]  # the commands keep the margins
    assert not outcome.success and outcome.failure_reason == "collision"  # the arm does not
    assert "slowdowns" not in plain.metadata["execution"]["plan_check"]
    slowed = execute(scene, plan, options=ExecutorOptions())  # the default
    outcome = evaluate(slowed, scene.tool_spec)
    assert outcome.success, outcome.message
    slowdowns = slowed.metadata["execution"]["plan_check"]["slowdowns"]
    assert slowdowns and all(sd["delay"] > 0 for sd in slowdowns)
    assert slowed.times[-1] > plain.times[-1]
