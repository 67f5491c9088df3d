"""Check before moving: the demonstration's plan passes, a plan through the head does not."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tooluse._schema import ARMS
from tooluse.errors import ValidationError
from tooluse.plan import ArmPlan, Plan, PlanStep
from tooluse.sim.executor import ExecutorOptions, check_plan, execute
from tooluse.sim.plan_check import PlanCheck, PlanRejected, interaction_phase
from tooluse.sim.scene import build_scene
from tooluse.sim.teacher import seen_action_point, teaching_script

TOOL = "glue-pen"
#: base frame, m: beside Baxter's head, where no grip site should go
HEAD_VIA = np.array([0.15, -0.05, 0.65])


@pytest.fixture(scope="module")
def scene():
    return build_scene(TOOL, "right", seen_action_point(TOOL))


@pytest.fixture(scope="module")
def script_plan(scene) -> Plan:
    neutral = {arm: scene.neutral_pose(arm) for arm in ARMS}
    return teaching_script(TOOL, seen_action_point(TOOL), neutral, seed=0).plan


def _through_the_head(plan: Plan) -> tuple[Plan, PlanStep]:
    """``plan`` with the tool arm's first mp0 piece bent through :data:`HEAD_VIA`."""
    step = next(s for s in plan.steps if s.arm == plan.tool_arm and s.label.startswith("mp0"))
    t = plan.times
    tau = np.clip((t - step.t_start) / (step.t_end - step.t_start), 0.0, 1.0)
    w = np.sin(np.pi * tau) ** 2  # 0 at both ends of the step, 1 half-way
    arms = dict(plan.arms)
    a = arms[plan.tool_arm]
    pos = a.positions + w[:, None] * (HEAD_VIA - a.positions)
    vel = np.gradient(pos, t, axis=0)
    arms[plan.tool_arm] = ArmPlan(pos, a.quaternions, vel, a.angular_velocities,
                                  a.gripper_command, a.joint_reference)
    bent = Plan(plan.times, arms, plan.steps, plan.action_point, plan.tool, plan.tool_arm,
                method=plan.method, metadata=plan.metadata)
    return bent, step


def test_the_demonstrations_script_plan_is_accepted(scene, script_plan) -> None:
    check = check_plan(scene, script_plan)
    assert isinstance(check, PlanCheck)
    assert check.ok, check.message
    assert check.reason is None and not check.infeasible
    check.raise_if_rejected()  # does not raise
    for name, c in check.clearances.items():
        assert c.distance >= 0.0, (name, c)
        assert 0.0 <= check.clearance_times[name] <= script_plan.duration + 2.0
    assert set(check.max_position_error) == set(ARMS)
    assert max(check.max_position_error.values()) < 0.01
    d = check.to_dict()
    assert d["ok"] is True and set(d["clearances"]) == set(check.clearances)


def test_a_plan_through_the_head_is_rejected_naming_step_and_time(scene, script_plan) -> None:
    bent, step = _through_the_head(script_plan)
    check = check_plan(scene, bent, ExecutorOptions.noreplan())
    assert not check.ok
    assert check.reason in ("predicted_collision", "unreachable")
    assert step.label in check.message, check.message
    match = re.search(r"t=(\d+\.\d+) s", check.message)
    assert match, check.message
    assert step.t_start - 0.05 <= float(match.group(1)) <= step.t_end + 0.05, check.message
    with pytest.raises(PlanRejected) as info:
        check.raise_if_rejected()
    assert info.value.reason == check.reason and str(info.value) == check.message


def test_replanning_keeps_the_head_clear_of_a_plan_through_it(scene, script_plan) -> None:
    """With replanning the tool arm, held off the head by its margin, may arrive late
    (before its next step): the plan is then accepted, but its commands never bring an arm
    closer to the head than the margin (less the damper's push, 2 mm)."""
    from tooluse.sim.collision import BODY_MARGIN

    bent, _step = _through_the_head(script_plan)
    check = check_plan(scene, bent)
    assert check.ok or check.reason in ("predicted_collision", "unreachable")
    assert check.clearances["body"].distance >= BODY_MARGIN - 0.002, check.clearances["body"]
    strict = check_plan(scene, bent, ExecutorOptions.noreplan())
    assert not strict.ok  # judged at the step's end, the same commands lag behind


def test_execute_rejects_the_plan_through_the_head_before_moving(scene, script_plan) -> None:
    bent, step = _through_the_head(script_plan)
    scene.reset()
    q0 = scene.data.qpos.copy()
    with pytest.raises(PlanRejected) as info:
        execute(scene, bent, options=ExecutorOptions.noreplan())
    assert info.value.reason in ("predicted_collision", "unreachable")
    assert step.label in str(info.value)
    np.testing.assert_array_equal(scene.data.qpos, q0)
    assert scene.data.time == 0.0


def _step(arm: str, label: str, kind: str = "motion") -> PlanStep:
    return PlanStep(arm, kind, label, 0.0, 1.0, 1.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("arm", "label", "phase"),
    [
        ("left", "mp1.before", "approach"),
        ("left", "mp1.before/3", "approach"),
        ("left", "mp1.during", "press"),
        ("left", "mp1.after", "approach"),
        ("left", "mp1.after/2", "approach"),
        ("left", "mp3.during", "press"),
        ("left", "mp0", "free"),
        ("left", "mp0/1", "free"),
        ("left", "mp2/2", "free"),
        # a second or later press cycle (issue 22: these were judged as free space)
        ("left", "mp1.before2", "approach"),
        ("left", "mp1.during2", "press"),
        ("left", "mp1.after2", "approach"),
        ("left", "mp1.during12/1", "press"),
        ("left", "mp1.after3/2", "approach"),
        ("left", "mp1.during0", "free"),  # cycles are numbered from 2
        ("left", "mp1.beforehand", "free"),  # not a phase suffix
        ("right", "mp1.during", "free"),  # the tool arm's steps are never an interaction
        ("right", "mp1.before", "free"),
        ("right", "mp0", "free"),
    ],
)
def test_interaction_phase_of_plan_steps(arm: str, label: str, phase: str) -> None:
    assert interaction_phase(_step(arm, label), "left") == phase


def test_interaction_phase_without_a_step_is_free() -> None:
    assert interaction_phase(None, "left") == "free"
    assert interaction_phase(_step("right", "mp1.during", "hold"), "right") == "press"


def test_paper_execution_runs_the_plain_ik(scene, script_plan) -> None:
    opt = ExecutorOptions.paper()
    assert not opt.collision_avoidance and opt.posture == "neutral" and not opt.check_plan
    assert ExecutorOptions.for_execution("paper") == opt
    assert ExecutorOptions.for_execution("aware") == ExecutorOptions()
    assert ExecutorOptions.paper(settle_time=0.5).settle_time == 0.5
    ep = execute(scene, script_plan, options=opt)
    assert "execution" not in ep.metadata
    assert len(ep) > 100


def test_aware_execution_records_its_options(scene) -> None:
    # a short plan: the first two seconds of the script, both arms at rest
    neutral = {arm: scene.neutral_pose(arm) for arm in ARMS}
    from . import keyframe_plan

    plan = keyframe_plan(neutral, {"right": [(0.0, neutral["right"], 0.0),
                                             (0.5, neutral["right"], 0.0)]},
                         (PlanStep("right", "hold", "mp0", 0.0, 0.5, 0.0),), tool=TOOL)
    ep = execute(scene, plan, options=ExecutorOptions())
    ex = ep.metadata["execution"]
    assert ex["collision_avoidance"] is True and ex["check_plan"] is True
    assert ex["plan_check"]["ok"] is True


def test_unknown_execution_is_rejected() -> None:
    with pytest.raises(ValidationError, match="aware"):
        ExecutorOptions.for_execution("bogus")
    with pytest.raises(ValidationError, match="posture"):
        ExecutorOptions(posture="demo")
