"""An arm at rest on an unchanged target holds its command (``hold_settled``): the tool
arm holding the tool while the button arm works is not solved tick after tick for steps of
rounding noise; the commands stay those of solving it every tick within a nanoradian's
drift."""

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


def test_the_executions_before_it_solve_every_tick() -> None:
    assert ExecutorOptions().hold_settled
    assert not ExecutorOptions.noreplan().hold_settled
    assert not ExecutorOptions.paper().hold_settled
    assert not ExecutorOptions.for_execution("aware-noreplan").hold_settled
