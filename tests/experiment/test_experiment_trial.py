"""The real trial's pieces: the moving-action-point plan, and (with the sim) one run."""

from __future__ import annotations

import numpy as np
import pytest

from tooluse.experiment.trial import moved, moving_plan, sim_available
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo

P0 = Pose(np.array([0.65, -0.25, -0.1]), np.array([0.0, 0.0, 0.0, 1.0]))
P1 = moved(P0, (0.03, 0.0, 0.0))


def _demo():  # type: ignore[no-untyped-def]
    made = synthetic_demo("glue-pen", action_point=P0)
    return made.demo if hasattr(made, "demo") else made


@pytest.mark.parametrize("method", ["dmp", "sequential-cartesian", "sequential-joint"])
def test_moving_plan_follows_p0_then_p1(method: str) -> None:
    model = ToolUseModel.learn(_demo(), method=method)
    starts = dict(model.start_poses)
    plan = moving_plan(model, P0, P1, start_poses=starts)
    plan0 = model.plan(P0, starts)
    plan1 = model.plan(P1, starts)
    arm = plan.tool_arm
    first = next(s for s in plan0.steps if s.arm == arm and s.kind == "motion")
    t_switch = plan.metadata["moving_action_point"]["t_switch"]
    assert first.t_start < t_switch < first.t_end
    before = plan.times < t_switch
    assert np.array_equal(plan.arms[arm].positions[before], plan0.arms[arm].positions[before])
    # the tool arm ends its first motion at the goal for P1 (DMP: converging to it)
    k_end = int(np.searchsorted(plan.times, first.t_end))
    goal1 = model.goal_for(first.segment_index, P1, starts)
    err = np.linalg.norm(plan.arms[arm].positions[k_end] - goal1.position)
    assert err < (0.01 if method == "dmp" else 1e-9)
    # the path stays continuous (no jump larger than a normal step)
    jumps = np.linalg.norm(np.diff(plan.arms[arm].positions, axis=0), axis=1)
    assert jumps.max() < 0.01
    # the button arm follows the plan for P1 after the switch
    other = "left" if arm == "right" else "right"
    after = plan.times > first.t_end
    assert np.allclose(plan.arms[other].positions[after], plan1.arms[other].positions[after])
    if method == "sequential-joint":
        assert [s.label for s in plan.steps][:2] == [first.label, first.label + ".replanned"]
    else:
        assert len(plan.steps) == len(plan1.steps)


HAVE_SIM, MISSING = sim_available()


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_one_real_run_is_reproducible(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from tooluse.experiment.runner import NONDETERMINISTIC_COLUMNS, run_experiment
    from tooluse.experiment.scenarios import paper_protocol
    from tooluse.experiment.trial import TrialSetup, sim_trial

    specs = paper_protocol(("glue-pen",), ("dmp",), configs=["c05"])
    setup = TrialSetup()
    a = run_experiment(specs, tmp_path / "a", trial=sim_trial, setup=setup, workers=1,
                       progress=False)
    b = run_experiment(specs, tmp_path / "b", trial=sim_trial, setup=setup, workers=1,
                       progress=False)
    strip = [{k: v for k, v in r.items() if k not in NONDETERMINISTIC_COLUMNS} for r in a]
    assert strip == [{k: v for k, v in r.items() if k not in NONDETERMINISTIC_COLUMNS}
                     for r in b]
    assert a[0]["trial"] == "sim"
