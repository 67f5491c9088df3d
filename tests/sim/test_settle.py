"""An arm at rest on an unchanged target holds its command (``hold_settled``, an option,
off by default): the tool arm holding the tool while the button arm works is not solved
tick after tick for steps of rounding noise; on a teacher's plan the commands stay those of
solving it every tick within a nanoradian's drift, but a held arm does not yield to the
other one."""

from __future__ import annotations

import numpy as np
import pytest

from tooluse._schema import ARMS
from tooluse.sim.executor import ExecutorOptions, _prepare
from tooluse.sim.ik import ArmIK
from tooluse.sim.plan_check import SETTLE_STEP
from tooluse.sim.scene import build_scene
from tooluse.sim.teacher import seen_action_point, teaching_script

TOOL = "tacker"


@pytest.fixture(scope="module")
def case():  # type: ignore[no-untyped-def]
    scene = build_scene(TOOL, "right", seen_action_point(TOOL))
    neutral = {arm: scene.neutral_pose(arm) for arm in ARMS}
    return scene, teaching_script(TOOL, seen_action_point(TOOL), neutral, seed=0).plan


def _sweep(scene, plan, hold: bool, monkeypatch) -> tuple:  # type: ignore[no-untyped-def]
    calls = {"n": 0}
    real = ArmIK.track_arrays

    def counted(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        return real(self, *args, **kwargs)

    monkeypatch.setattr(ArmIK, "track_arrays", counted)
    prep = _prepare(scene, plan, ExecutorOptions(check_plan=False, hold_settled=hold), None)
    monkeypatch.setattr(ArmIK, "track_arrays", real)
    return prep, calls["n"]


def test_a_settled_arm_holds_and_the_commands_stay_the_same(case, monkeypatch) -> None:
    scene, plan = case
    solved, n_solved = _sweep(scene, plan, False, monkeypatch)
    held, n_held = _sweep(scene, plan, True, monkeypatch)
    assert n_held < 0.8 * n_solved  # the tool arm's long hold is not solved tick by tick
    sched = held.schedule
    for arm in ARMS:
        a, b = solved.sweep.commands[arm], held.sweep.commands[arm]
        assert a.shape == b.shape
        assert float(np.max(np.abs(a - b))) < 1e-6
        np.testing.assert_allclose(held.sweep.position_error[arm],
                                   solved.sweep.position_error[arm], atol=1e-6)
        # held: the command repeats exactly, only while the target stays, and only where
        # the arm's last step was rounding noise
        pos = sched.targets[arm][0]
        same_target = np.zeros(len(pos), dtype=bool)
        same_target[1:] = np.all(pos[1:] == pos[:-1], axis=1)
        repeats = np.zeros(len(pos), dtype=bool)
        repeats[1:] = np.all(b[1:] == b[:-1], axis=1)
        moving = sched.joint_step[arm] >= 0
        assert not np.any(repeats & ~same_target & ~moving & (np.arange(len(pos)) > 0)
                          & ~np.r_[False, held.sweep.reached[arm][:-1]])
    # where it first holds, it had come to rest: its last step was under SETTLE_STEP
    arm = plan.tool_arm
    b = held.sweep.commands[arm]
    reached = held.sweep.reached[arm]
    first = int(np.flatnonzero(reached & (held.sweep.position_error[arm] >= 1e-4))[0])
    assert float(np.max(np.abs(b[first] - b[first - 1]))) <= SETTLE_STEP


def test_no_execution_holds_settled_arms_by_default() -> None:
    for execution in ("aware", "aware-noreplan", "paper"):
        assert not ExecutorOptions.for_execution(execution).hold_settled


def test_a_held_arm_does_not_yield_to_the_other_arms_joint_space_return() -> None:
    """Regression (held-out seed 3, glue pen p003, the baseline): the tool arm comes to rest
    holding the tool and, held, does not move out of the way when the button arm's
    joint-space return (the baseline's) passes its gripper; solved every tick, its clearance
    rows push it aside. So ``hold_settled`` is off by default."""
    from tooluse.experiment import teach_seed
    from tooluse.experiment.trial import teach_demonstration
    from tooluse.frames import Pose
    from tooluse.model import ToolUseModel
    from tooluse.sim.executor import PlanRejected, execute
    from tooluse.sim.monitor import evaluate

    tool = "glue-pen"
    point = Pose(np.array([0.7174723073296542, 0.1359853271964822, -0.15]),
                 np.array([0.0, 0.0, -0.02606736938375718, 0.9996601883907406]))
    demo = teach_demonstration(tool, "right", teach_seed(3, tool))
    model = ToolUseModel.learn(demo, method="sequential-joint")
    scene = build_scene(tool, "right", action_point=point)
    starts = {arm: scene.neutral_pose(arm) for arm in ARMS}
    plan = model.plan(point, starts, 1.0)
    outcome = evaluate(execute(scene, plan), scene.tool_spec)
    assert outcome.success, outcome.message
    with pytest.raises(PlanRejected) as info:
        execute(scene, plan, options=ExecutorOptions(hold_settled=True))
    assert info.value.reason == "predicted_collision"
    assert "gripper" in str(info.value) and "mp1.after" in str(info.value)
