"""Teacher: the script's geometry and timing, and demonstrations that pass the monitor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from tooluse.demo import Demonstration
from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.segment import runs, segment
from tooluse.sim.scene import neutral_grip_pose
from tooluse.sim.teacher import (
    RATE,
    TREMOR_RMS,
    TeachingResult,
    TeachingScript,
    seen_action_point,
    teach,
    teach_run,
    teaching_script,
    use_poses,
)
from tooluse.sim.tools import tool_spec

TOOLS = ("glue-pen", "drill", "tacker")
NEUTRAL = {arm: neutral_grip_pose(arm) for arm in ("left", "right")}


def _script(
    tool: str, tool_arm: str = "right", seed: int = 0, speed: float = 1.0
) -> TeachingScript:
    return teaching_script(tool, seen_action_point(tool, tool_arm), NEUTRAL, tool_arm=tool_arm,
                           seed=seed, speed=speed)


def _periods(active: np.ndarray) -> list[tuple[int, int]]:
    return [(a, b) for a, b, v in runs(active) if v]


# --------------------------------------------------------------------------- the script
@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("tool_arm", ["right", "left"])
def test_script_one_arm_at_a_time_in_the_papers_order(tool: str, tool_arm: str) -> None:
    script = _script(tool, tool_arm)
    plan = script.plan
    button_arm = "left" if tool_arm == "right" else "right"
    s_tool, s_button = script.activation[tool_arm], script.activation[button_arm]
    assert not np.any(s_tool & s_button)
    tool_p, button_p = _periods(s_tool), _periods(s_button)
    assert len(tool_p) == 2 and len(button_p) == 1
    # MP1 tool arm, MP2 button arm, MP3 tool arm, with idle gaps between
    assert tool_p[0][1] < button_p[0][0] - 1 and button_p[0][1] < tool_p[1][0] - 1
    assert not s_tool[0] and not s_button[0] and not s_tool[-1] and not s_button[-1]
    # an arm moves only while it is activated
    for arm, act in ((tool_arm, s_tool), (button_arm, s_button)):
        moved = np.linalg.norm(np.diff(plan.arms[arm].positions, axis=0), axis=1) > 0
        assert not np.any(moved & ~act[1:] & ~act[:-1])
    # both arms start and end at neutral
    for arm in ("left", "right"):
        for k in (0, -1):
            dp, da = plan.arms[arm].pose(k).distance_to(NEUTRAL[arm])
            assert dp < 1e-9 and da < 1e-9
    assert plan.tool == tool and plan.tool_arm == tool_arm
    assert plan.steps[0].arm == tool_arm


@pytest.mark.parametrize("tool", TOOLS)
def test_script_reaches_the_key_poses_and_presses_there(tool: str) -> None:
    script = _script(tool)
    plan = script.plan
    keys = use_poses(tool, plan.action_point, "right")
    left, right = plan.arms["left"], plan.arms["right"]
    s_button = script.activation["left"]
    during = np.flatnonzero(s_button)
    # the tool arm holds the tool in its use pose while the button arm works (tremor only)
    use_err = np.linalg.norm(right.positions[during] - keys["tool_use"].position, axis=1)
    assert use_err.max() < 1e-9
    # the gripper: open -> close -> open for glue pen and drill, the reverse for the tacker
    spec = tool_spec(tool)
    states = [v for _, _, v in runs(left.gripper_command > 0.5)]
    assert states == ([True, False, True] if spec.press_mode == "close" else [False, True, False])
    changes = np.flatnonzero(np.diff(left.gripper_command) != 0) + 1
    assert len(changes) == 2
    for k in changes:
        dp, da = left.pose(int(k)).distance_to(keys["press"])
        assert dp < 2e-3 and da < 1e-6
    # the approach via point is visited before and after the press, on the pressing side
    d_app = np.linalg.norm(left.positions - keys["approach"].position, axis=1)
    assert d_app[: changes[0]].min() < 2e-3 and d_app[changes[1]:].min() < 2e-3
    # the tool arm's gripper stays closed on the tool
    assert np.all(right.gripper_command == 0.0)
    # the tip ends hover_height above P when the tool arm is at its use pose
    tip = keys["tool_use"] @ spec.grip_from_tool @ spec.tool_from_tip
    np.testing.assert_allclose(tip.position - plan.action_point.position,
                               [0, 0, spec.hover_height], atol=1e-9)


def test_script_motion_is_smooth_and_human_paced() -> None:
    plan = _script("drill").plan
    dt = 1.0 / RATE
    assert np.allclose(np.diff(plan.times), dt)
    for arm in ("left", "right"):
        a = plan.arms[arm]
        speed = np.linalg.norm(a.linear_velocities, axis=1)
        assert 0.05 < speed.max() < 0.6  # m/s
        # the given velocities are the derivative of the positions
        fd = np.gradient(a.positions, dt, axis=0)
        assert np.abs(fd - a.linear_velocities).max() < 0.02
        assert np.linalg.norm(a.angular_velocities, axis=1).max() < 2.5  # rad/s
    assert 15.0 < plan.duration < 40.0


def test_tremor_is_small_band_limited_noise() -> None:
    script = _script("glue-pen")
    pos = script.plan.arms["right"].positions
    sos = butter(2, 3.0, fs=RATE, output="sos")
    residual = pos - sosfiltfilt(sos, pos, axis=0)
    active = script.activation["right"]
    rms = float(np.sqrt(np.mean(residual[active] ** 2)))
    assert 0.3 * TREMOR_RMS < rms < 1.5 * TREMOR_RMS


def test_script_seed_and_speed() -> None:
    a, b = _script("tacker", seed=3), _script("tacker", seed=3)
    assert np.array_equal(a.plan.times, b.plan.times)
    for arm in ("left", "right"):
        assert np.array_equal(a.plan.arms[arm].positions, b.plan.arms[arm].positions)
        assert np.array_equal(a.activation[arm], b.activation[arm])
    c = _script("tacker", seed=4)
    assert c.plan.duration != a.plan.duration
    fast = _script("tacker", seed=3, speed=2.0)
    assert 0.4 * a.plan.duration < fast.plan.duration < 0.6 * a.plan.duration


def test_script_rejects_bad_input() -> None:
    p = seen_action_point("drill")
    with pytest.raises(ValidationError, match="tool must be one of"):
        teaching_script("saw", p, NEUTRAL)
    with pytest.raises(ValidationError, match="speed"):
        teaching_script("drill", p, NEUTRAL, speed=0.0)
    with pytest.raises(ValidationError, match="neutral is missing"):
        teaching_script("drill", p, {"left": NEUTRAL["left"]})
    with pytest.raises(ValidationError, match="tool_arm"):
        teaching_script("drill", p, NEUTRAL, tool_arm="middle")


def test_seen_action_point_is_on_the_tool_arms_side_of_the_table() -> None:
    right, left = seen_action_point("drill"), seen_action_point("drill", "left")
    assert right.position[1] < 0 < left.position[1]
    np.testing.assert_allclose(right.position * [1, -1, 1], left.position)
    assert isinstance(right, Pose)


# --------------------------------------------------------------------------- on Baxter
@pytest.fixture(scope="module")
def taught() -> dict[str, TeachingResult]:
    return {tool: teach_run(tool, seen_action_point(tool), seed=0) for tool in TOOLS}


@pytest.mark.parametrize("tool", TOOLS)
def test_the_teachers_demonstration_passes_the_monitor(
    taught: dict[str, TeachingResult], tool: str
) -> None:
    result = taught[tool]
    assert result.outcome.success, (result.outcome.failure_reason, result.outcome.message)
    assert result.demonstration.metadata["monitor"]["success"]


@pytest.mark.parametrize("tool", TOOLS)
def test_the_demonstration_records_what_baxter_records(
    taught: dict[str, TeachingResult], tool: str, tmp_path: Path
) -> None:
    demo, ep = taught[tool].demonstration, taught[tool].episode
    back = Demonstration.from_parquet(demo.to_parquet(tmp_path / "demo.parquet"))
    np.testing.assert_array_equal(back.arms["right"].positions, demo.arms["right"].positions)
    assert back.metadata["monitor"]["success"] == demo.metadata["monitor"]["success"]
    assert demo.tool == tool and demo.tool_arm == "right"
    assert np.allclose(np.diff(demo.times), 1.0 / RATE)
    np.testing.assert_array_equal(demo.arms["left"].positions, ep.ee_positions["left"])
    np.testing.assert_array_equal(demo.arms["right"].gripper, ep.gripper_opening["right"])
    np.testing.assert_allclose(demo.action_point().position, seen_action_point(tool).position)
    assert demo.joint_positions is not None and demo.joint_positions.shape == (len(demo.times),
                                                                              14)
    # the segmentation finds MP1, MP2 (before, during, after) and MP3
    seg = segment(demo)
    labels = [s.label for s in seg.segments]
    assert labels == ["mp0", "mp1.before", "mp1.during", "mp1.after", "mp2"]
    assert [s.arm for s in seg.segments] == ["right", "left", "left", "left", "right"]


def test_teach_is_deterministic_for_a_fixed_seed(taught: dict[str, TeachingResult]) -> None:
    again = teach("tacker", seen_action_point("tacker"), seed=0)
    first = taught["tacker"].demonstration
    assert np.array_equal(again.times, first.times)
    for arm in ("left", "right"):
        assert np.array_equal(again.arms[arm].positions, first.arms[arm].positions)
        assert np.array_equal(again.arms[arm].quaternions, first.arms[arm].quaternions)
        assert np.array_equal(again.arms[arm].gripper, first.arms[arm].gripper)
        assert np.array_equal(again.arms[arm].activation, first.arms[arm].activation)


def test_the_left_arm_can_hold_the_tool() -> None:
    result = teach_run("glue-pen", seen_action_point("glue-pen", "left"), tool_arm="left",
                       seed=1)
    assert result.outcome.success, (result.outcome.failure_reason, result.outcome.message)
    assert result.demonstration.tool_arm == "left"


@pytest.mark.parametrize(("tool", "change"), [("drill", "short"), ("glue-pen", "roll")])
def test_a_button_arm_off_the_press_pose_fails_on_baxter(tool: str, change: str) -> None:
    """The same script with the button arm 3 cm short of the press pose, or rolled 90 deg
    about its approach axis near the tool: the simulated press fails and the monitor says so.
    """
    from dataclasses import replace

    from scipy.spatial.transform import Rotation

    from tooluse.plan import ArmPlan
    from tooluse.sim.executor import execute
    from tooluse.sim.monitor import evaluate
    from tooluse.sim.scene import build_scene

    p = seen_action_point(tool)
    scene = build_scene(tool, "right", p)
    script = teaching_script(tool, p, NEUTRAL, seed=0)
    arm = script.plan.arms["left"]
    # 0 at neutral .. 1 at the farthest point from it (at the tool), so the change fades in
    dist = np.linalg.norm(arm.positions - NEUTRAL["left"].position, axis=1)
    weight = dist / dist.max()
    pos, quat = arm.positions.copy(), arm.quaternions.copy()
    if change == "short":
        pos -= 0.03 * weight[:, None] * Rotation.from_quat(quat).apply([0.0, 0.0, 1.0])
    else:
        quat = (Rotation.from_quat(quat)
                * Rotation.from_rotvec(np.outer(weight * np.pi / 2, [0.0, 0.0, 1.0]))).as_quat()
    arms = dict(script.plan.arms)
    arms["left"] = ArmPlan(pos, quat, arm.linear_velocities, arm.angular_velocities,
                           arm.gripper_command)
    from tooluse.sim.executor import ExecutorOptions
    from tooluse.sim.plan_check import PlanRejected

    bad = replace(script.plan, arms=arms)
    # executed as the paper's robot would: the press fails and the monitor says so
    outcome = evaluate(execute(scene, bad, seed=0, options=ExecutorOptions.paper()))
    assert not outcome.success
    assert not outcome.stages["pressed"]
    assert outcome.failure_reason in ("button_missed", "collision")
    assert outcome.stages["positioned"]
    # collision-aware: refused before any motion, or it fails all the same
    try:
        aware = evaluate(execute(scene, bad, seed=0))
    except PlanRejected as exc:
        assert exc.reason in ("predicted_collision", "unreachable")
    else:
        assert not aware.success and not aware.stages["pressed"]
