"""Two presses where one was meant (issue 22): the scripted demonstration edited so the
gripper closes, opens for 0.2 s and closes again segments into two press cycles
(``mp1.before/during/after/before2/during2/after2``); the model learns, its plan is not
refused by the plan check (the second press's numbered phases get the interaction
margins) and one simulated run at the seen action point succeeds with the button pressed
and released (twice)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("mink")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
from human_edits import two_presses

from tooluse.experiment import teach_seed
from tooluse.experiment.trial import teach_demonstration
from tooluse.model import ToolUseModel
from tooluse.segment import segment
from tooluse.sim.executor import ExecutorOptions, check_plan, execute
from tooluse.sim.monitor import evaluate
from tooluse.sim.scene import build_scene
from tooluse.sim.teacher import seen_action_point

TOOL = "glue-pen"


@pytest.fixture(scope="module")
def twice():  # type: ignore[no-untyped-def]
    demo = two_presses(teach_demonstration(TOOL, "right", teach_seed(0, TOOL)), gap=0.2)
    model = ToolUseModel.learn(demo)
    scene = build_scene(TOOL, "right", action_point=seen_action_point(TOOL, "right"))
    starts = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    return demo, model, scene, model.plan(scene.action_point, starts, 1.0)


def test_two_presses_segment_into_two_press_cycles(twice) -> None:  # type: ignore[no-untyped-def]
    demo, model, _, _ = twice
    labels = [s.label for s in segment(demo).segments]
    assert labels == ["mp0", "mp1.before", "mp1.during", "mp1.after", "mp1.before2",
                      "mp1.during2", "mp1.after2", "mp2"]
    assert [s.label for s in model.segments] == labels


def test_the_plan_of_two_presses_is_not_refused(twice) -> None:  # type: ignore[no-untyped-def]
    _, _, scene, plan = twice
    check = check_plan(scene, plan, ExecutorOptions.for_execution("aware"))
    assert check.ok, (check.reason, check.message)


def test_a_run_with_two_presses_succeeds(twice) -> None:  # type: ignore[no-untyped-def]
    _, _, scene, plan = twice
    episode = execute(scene, plan, seed=1, options=ExecutorOptions.for_execution("aware"))
    outcome = evaluate(episode, scene.tool_spec)
    assert outcome.success, (outcome.failure_reason, outcome.details)
    # the button went down twice: the monitor judged a run with two presses as
    # pressed and released
    spec = scene.tool_spec
    down = np.asarray(episode.button_travel) >= spec.press_threshold
    assert int(np.sum(down[1:] & ~down[:-1])) == 2
