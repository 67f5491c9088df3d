"""A plan the check refuses is swept only up to its first predicted collision: the
verdict and its message are those of the whole sweep, which reports the first predicted
collision in time (a penetration, or a tick where the collision-aware IK is infeasible)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tooluse.experiment import teach_seed
from tooluse.experiment.scenarios import paper_protocol
from tooluse.experiment.trial import teach_demonstration
from tooluse.model import ToolUseModel
from tooluse.sim.executor import ExecutorOptions, _collision_model, _prepare, check_plan, execute
from tooluse.sim.plan_check import PlanRejected, evaluate_sweep, sweep
from tooluse.sim.scene import build_scene

TOOL = "drill"
#: Table I's drill c05, whose baseline plan drives the drill into the workpiece in its
#: first primitive (joint-space moves between the key poses)
CONFIG = "c05"


@pytest.fixture(scope="module")
def refused():  # type: ignore[no-untyped-def]
    spec = next(s for s in paper_protocol(tools=(TOOL,), configs=(CONFIG,))
                if s.method == "sequential-joint")
    demo = teach_demonstration(TOOL, "right", teach_seed(0, TOOL))
    model = ToolUseModel.learn(demo, method="sequential-joint")
    scene = build_scene(TOOL, "right", action_point=spec.action_point)
    starts = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    return scene, model.plan(spec.action_point, starts, 1.0)


def test_a_refused_plan_stops_at_its_first_collision_with_the_same_verdict(refused) -> None:
    scene, plan = refused
    full = check_plan(scene, plan, ExecutorOptions(stop_at_collision=False))
    stopped = check_plan(scene, plan, ExecutorOptions())
    assert full.reason == "predicted_collision"
    assert (stopped.ok, stopped.reason, stopped.message) == (full.ok, full.reason, full.message)
    prep = _prepare(scene, plan, ExecutorOptions(), None)
    assert prep.sweep.stopped
    n_all = len(prep.schedule.tick_times)
    n = len(prep.sweep.interaction)
    assert 0 < n < n_all
    for arm in ("left", "right"):
        assert prep.sweep.commands[arm].shape == (n, 7)
        assert len(prep.sweep.position_error[arm]) == n
    # the ticks it swept are the whole sweep's, bit for bit
    whole = _prepare(scene, plan, ExecutorOptions(stop_at_collision=False), None)
    assert not whole.sweep.stopped and len(whole.sweep.interaction) == n_all
    for arm in ("left", "right"):
        np.testing.assert_array_equal(prep.sweep.commands[arm], whole.sweep.commands[arm][:n])
    with pytest.raises(PlanRejected) as info:  # execute stops there too, before moving
        execute(scene, plan)
    assert info.value.reason == "predicted_collision"


def test_the_check_reports_the_first_predicted_collision_in_time(refused) -> None:
    scene, plan = refused
    whole = _prepare(scene, plan, ExecutorOptions(stop_at_collision=False), None)
    collision = _collision_model(scene, ExecutorOptions())
    base = evaluate_sweep(plan, whole.schedule, whole.sweep, collision)
    assert base.reason == "predicted_collision" and "would collide" in base.message
    assert not whole.sweep.infeasible
    t_end = float(whole.schedule.tick_times[-1] - whole.schedule.t0)
    later = dataclasses.replace(whole.sweep, infeasible=[(t_end, "left")], scan=None)
    assert evaluate_sweep(plan, whole.schedule, later, collision).message == base.message
    sooner = dataclasses.replace(whole.sweep, infeasible=[(0.0, "left")], scan=None)
    first = evaluate_sweep(plan, whole.schedule, sooner, collision)
    assert first.reason == "predicted_collision" and "no feasible step" in first.message


def test_a_sweep_cannot_stop_without_a_model_to_scan_with(refused) -> None:
    from tooluse.errors import ValidationError

    scene, plan = refused
    prep = _prepare(scene, plan, ExecutorOptions(stop_at_collision=False), None)
    with pytest.raises(ValidationError, match="stop_at_collision"):
        sweep(plan, prep.schedule, {}, {}, stop_at_collision=True)


def test_a_stopped_sweep_resumed_from_where_it_stopped_is_the_whole_sweep(refused) -> None:
    # the wider replanning (replan_on="untracked") looks behind the first collision: it
    # completes the stopped sweep, which must be the sweep that never stopped, bit for bit
    from tooluse.sim.executor import make_solvers

    scene, plan = refused
    opt = ExecutorOptions()
    prep = _prepare(scene, plan, ExecutorOptions(transit="none"), None)
    assert prep.sweep.stopped
    whole = _prepare(scene, plan, ExecutorOptions(transit="none", stop_at_collision=False), None)
    starts = {arm: np.asarray(scene.neutral_q[arm], dtype=np.float64) for arm in ("left", "right")}
    collision = _collision_model(scene, opt)
    resumed = sweep(plan, prep.schedule, make_solvers(scene, opt), starts,
                    iterations=opt.ik_iterations, posture=True,
                    resume=(prep.sweep, len(prep.sweep.interaction)), scan=collision,
                    settle=opt.hold_settled)
    assert not resumed.stopped
    for arm in ("left", "right"):
        np.testing.assert_array_equal(resumed.commands[arm], whole.sweep.commands[arm])
        np.testing.assert_array_equal(resumed.position_error[arm], whole.sweep.position_error[arm])
    assert resumed.infeasible == whole.sweep.infeasible
    a = evaluate_sweep(plan, prep.schedule, resumed, collision, arrival=opt.arrival)
    b = evaluate_sweep(plan, whole.schedule, whole.sweep, collision, arrival=opt.arrival)
    assert (a.reason, a.message, a.untracked) == (b.reason, b.message, b.untracked)
