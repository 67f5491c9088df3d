"""Monitor: each failure reason detected on a synthetic episode built to fail that way."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.sim.episode import Collision, Episode
from tooluse.sim.monitor import (
    FAILURE_REASONS,
    STAGES,
    Outcome,
    Tolerances,
    evaluate,
    find_collisions,
    is_collision,
)
from tooluse.sim.tools import TOOL_SPECS

P = Pose(np.array([0.75, -0.08, -0.15]), np.array([0.0, 0.0, 0.0, 1.0]))
NEUTRAL = {
    "left": Pose(np.array([0.69, 0.20, 0.06]), np.array([0.0, 1.0, 0.0, 0.0])),
    "right": Pose(np.array([0.69, -0.20, 0.06]), np.array([0.0, 1.0, 0.0, 0.0])),
}
DOWN = np.array([1.0, 0.0, 0.0, 0.0])  # 180 deg about x: the tip's z axis points down


def good_episode(tool: str = "glue-pen", **changes: Any) -> Episode:
    """A 10 s episode at 100 Hz in which everything goes right.

    The tip sits 2 cm above P from 2 s to 8 s; the button is pushed 6 mm from 4 s to 5 s;
    both arms start and end at neutral.
    """
    t = np.arange(0.0, 10.0, 0.01)
    n = len(t)
    spec = TOOL_SPECS[tool]
    travel = np.where((t >= 4.0) & (t < 5.0), spec.button_travel, 0.0)
    hover = P.position + np.array([0.0, 0.0, 0.02])
    away = P.position + np.array([0.0, -0.1, 0.3])
    at_p = (t >= 2.0) & (t < 8.0)
    tip = np.where(at_p[:, None], hover, away)
    ee_p = {arm: np.tile(NEUTRAL[arm].position, (n, 1)) for arm in NEUTRAL}
    ee_p["right"][at_p] = hover + np.array([0.0, 0.0, 0.2])
    ee_q = {arm: np.tile(NEUTRAL[arm].quaternion, (n, 1)) for arm in NEUTRAL}
    fields: dict[str, Any] = {
        "times": t,
        "ee_positions": ee_p,
        "ee_quaternions": ee_q,
        "joint_positions": {arm: np.zeros((n, 7)) for arm in NEUTRAL},
        "gripper_opening": {"left": np.ones(n), "right": np.zeros(n)},
        "gripper_command": {"left": np.ones(n), "right": np.zeros(n)},
        "button_travel": travel,
        "tip_positions": tip,
        "tip_quaternions": np.tile(DOWN, (n, 1)),
        "tool_slip": np.full(n, 2e-4),
        "collisions": [
            # expected contacts: the holding fingers on the tool, the pressing finger on it
            Collision(0.0, "right_gripper/l_finger_tip", "tool/body", "right_gripper", "tool",
                      0.0008),
            Collision(4.0, "left_gripper/r_finger_tip", "tool/button_cap", "left_gripper",
                      "tool", 0.002),
        ],
        "step_index": np.zeros(n, dtype=np.int64),
        "action_point": P,
        "neutral": dict(NEUTRAL),
        "tool": tool,
        "tool_arm": "right",
        "timed_out": False,
        "plan_method": "dmp",
    }
    fields.update(changes)
    return Episode(**fields)


@pytest.mark.parametrize("tool", ["glue-pen", "drill", "tacker"])
def test_a_good_episode_passes_every_stage(tool: str) -> None:
    out = evaluate(good_episode(tool))
    assert out.success and out.failure_reason is None
    assert list(out.stages) == list(STAGES) and all(out.stages.values())
    assert out.details["tip_height"] == pytest.approx(0.02)
    assert out.details["press_time"] == pytest.approx(4.0)


def _failure(episode: Episode) -> str | None:
    return evaluate(episode).failure_reason


def test_not_positioned_when_the_tip_is_off_p_at_the_press() -> None:
    ep = good_episode()
    ep.tip_positions[:] += [0.03, 0.0, 0.0]  # 3 cm beside P, tolerance 1.5 cm
    out = evaluate(ep)
    assert out.failure_reason == "not_positioned"
    assert not out.stages["positioned"] and out.stages["pressed"]
    assert out.details["tip_lateral_error"] == pytest.approx(0.03)


def test_not_positioned_when_the_tip_is_too_high_or_tilted() -> None:
    high = good_episode()
    high.tip_positions[:] += [0.0, 0.0, 0.05]  # 7 cm above P
    assert _failure(high) == "not_positioned"
    tilted = good_episode()
    tilted.tip_quaternions[:] = [0.0, 0.0, 0.0, 1.0]  # pointing up
    assert _failure(tilted) == "not_positioned"


def test_positioning_is_judged_at_the_press_not_before() -> None:
    ep = good_episode()
    # the tool is over P only from 4.5 s on, after the press began at 4.0 s
    late = ep.times < 4.5
    ep.tip_positions[late] = P.position + np.array([0.0, 0.0, 0.3])
    assert _failure(ep) == "not_positioned"


def test_button_missed_when_the_travel_stays_below_the_threshold() -> None:
    spec = TOOL_SPECS["drill"]
    ep = good_episode("drill")
    ep.button_travel[:] = np.minimum(ep.button_travel, spec.press_threshold * 0.9)
    out = evaluate(ep)
    assert out.failure_reason == "button_missed"
    assert out.stages["positioned"] and not out.stages["pressed"]
    assert not out.stages["released"]


def test_a_missed_button_with_the_tool_never_at_p_is_not_positioned() -> None:
    ep = good_episode(button_travel=np.zeros(1000))
    ep.tip_positions[:] = P.position + np.array([0.2, 0.0, 0.1])
    assert _failure(ep) == "not_positioned"


def test_not_released_when_the_button_stays_pressed() -> None:
    ep = good_episode("tacker")
    ep.button_travel[ep.times >= 4.0] = TOOL_SPECS["tacker"].button_travel
    out = evaluate(ep)
    assert out.failure_reason == "not_released"
    assert out.stages["pressed"] and not out.stages["released"]


def test_not_released_when_pressed_again_at_the_end() -> None:
    ep = good_episode()
    ep.button_travel[-5:] = 0.005
    assert _failure(ep) == "not_released"


def test_not_neutral_when_an_arm_ends_away_from_neutral() -> None:
    ep = good_episode()
    ep.ee_positions["left"][-1] += [0.0, 0.0, 0.05]
    out = evaluate(ep)
    assert out.failure_reason == "not_neutral"
    assert out.details["left_neutral_position_error"] == pytest.approx(0.05)
    turned = good_episode()
    turned.ee_quaternions["right"][-1] = [0.0, 0.0, 0.0, 1.0]  # 180 deg off
    assert _failure(turned) == "not_neutral"


def test_tool_dropped_when_the_tool_slips_from_the_grasp() -> None:
    ep = good_episode()
    ep.tool_slip[600:] = 0.02
    out = evaluate(ep)
    assert out.failure_reason == "tool_dropped"
    assert out.details["max_slip"] == pytest.approx(0.02)


def test_timeout_when_the_executor_ran_out_of_time() -> None:
    assert _failure(good_episode(timed_out=True)) == "timeout"


@pytest.mark.parametrize(
    ("a", "b", "depth"),
    [
        ("left_arm", "right_arm", 0.002),  # the arms touch each other
        ("right_arm", "table", 0.002),  # an arm link on the table
        ("left_gripper", "workpiece", 0.002),  # a gripper into the workpiece
        ("left_gripper", "tool", 0.010),  # the button gripper jammed into the tool
        ("tool", "table", 0.005),  # the tool rammed into the table
        ("torso", "left_arm", 0.002),
        ("tool", "right_arm", 0.002),  # the tool against the holding arm's forearm
        ("left_gripper", "right_gripper", 0.002),
    ],
)
def test_collision_detected(a: str, b: str, depth: float) -> None:
    ep = good_episode()
    ep.collisions.append(Collision(3.0, f"{a}_body", f"{b}_body", a, b, depth))
    out = evaluate(ep)
    assert out.failure_reason == "collision"
    assert out.details["collisions"] == 1
    assert a in out.message and b in out.message


@pytest.mark.parametrize(
    ("a", "b", "depth"),
    [
        ("right_gripper", "tool", 0.02),  # the grasp itself
        ("left_gripper", "tool", 0.003),  # pressing the button
        ("left_arm", "left_gripper", 0.01),  # an arm and its own gripper
        ("table", "workpiece", 0.01),
        ("tool", "workpiece", 0.002),  # the tacker's nose resting on the marker
        ("left_arm", "right_arm", 0.0005),  # grazing, below the contact depth
    ],
)
def test_expected_contacts_are_not_collisions(a: str, b: str, depth: float) -> None:
    assert not is_collision(a, b, depth, "right", Tolerances())
    ep = good_episode()
    ep.collisions.append(Collision(3.0, "x", "y", a, b, depth))
    assert evaluate(ep).success


def test_the_tool_arm_role_decides_which_gripper_may_touch_the_tool() -> None:
    tol = Tolerances()
    assert not is_collision("left_gripper", "tool", 0.02, "left", tol)
    assert is_collision("right_gripper", "tool", 0.02, "left", tol)
    hits = find_collisions(
        [Collision(1.0, "a", "b", "right_gripper", "tool", 0.02)], "left", tol
    )
    assert len(hits) == 1


def test_collision_outranks_the_other_reasons() -> None:
    ep = good_episode(timed_out=True)
    ep.tool_slip[:] = 0.05
    ep.collisions.append(Collision(3.0, "a", "b", "left_arm", "right_arm", 0.01))
    assert _failure(ep) == "collision"
    ep2 = good_episode(timed_out=True)
    ep2.tool_slip[:] = 0.05
    assert _failure(ep2) == "tool_dropped"


def test_every_failure_reason_is_reachable() -> None:
    seen = {Outcome.unreachable("out of reach").failure_reason,
            Outcome.unreachable("through the head", "predicted_collision").failure_reason}
    bad = good_episode()
    bad.collisions.append(Collision(3.0, "a", "b", "left_arm", "right_arm", 0.01))
    seen.add(_failure(bad))
    slip = good_episode()
    slip.tool_slip[:] = 0.05
    seen.add(_failure(slip))
    seen.add(_failure(good_episode(timed_out=True)))
    off = good_episode()
    off.tip_positions[:] += [0.1, 0, 0]
    seen.add(_failure(off))
    seen.add(_failure(good_episode(button_travel=np.zeros(1000))))
    stuck = good_episode()
    stuck.button_travel[400:] = 0.006
    seen.add(_failure(stuck))
    away = good_episode()
    away.ee_positions["right"][-1] += 1.0
    seen.add(_failure(away))
    assert seen == set(FAILURE_REASONS)


def test_a_rejection_before_motion_names_only_the_two_reasons() -> None:
    with pytest.raises(ValidationError, match="predicted_collision"):
        Outcome.unreachable("x", "collision")


def test_blocked_contacts_list_an_arm_held_off_under_the_threshold() -> None:
    from tooluse.sim.monitor import blocked_contacts

    ep = good_episode()
    ep.target_positions = {arm: ep.ee_positions[arm].copy() for arm in ep.ee_positions}
    ep.collisions.append(Collision(3.0, "left_upper_elbow", "head", "left_arm", "torso",
                                   0.0005))
    assert blocked_contacts(ep) == []  # the arm is on its target: only touching
    k = int(np.searchsorted(ep.times, 3.0))
    ep.ee_positions["left"][k:k + 10] += [0.0, 0.0, 0.02]
    blocked = blocked_contacts(ep)
    assert len(blocked) == 1 and blocked[0]["arm"] == "left"
    assert blocked[0]["held_off"] == pytest.approx(0.02)
    outcome = evaluate(ep)
    assert outcome.details["blocked_contacts"] == 1.0
    deeper = good_episode()
    deeper.target_positions = dict(ep.target_positions)
    deeper.collisions.append(Collision(3.0, "left_upper_elbow", "head", "left_arm", "torso",
                                       0.002))
    assert blocked_contacts(deeper) == []  # that one is a collision, not a blocked contact


def test_tighter_tolerances_turn_a_pass_into_a_failure() -> None:
    ep = good_episode()
    ep.tip_positions[:] += [0.01, 0.0, 0.0]
    assert evaluate(ep).success
    assert evaluate(ep, tolerances=replace(Tolerances(), tip_lateral=0.005)).failure_reason == (
        "not_positioned"
    )


def test_outcome_round_trips_and_validates() -> None:
    out = evaluate(good_episode())
    again = Outcome.from_dict(out.to_dict())
    assert again == out
    un = Outcome.unreachable("the left arm cannot reach")
    assert not un.success and not any(un.stages.values())
    assert un.to_dict()["failure_reason"] == "unreachable"
    with pytest.raises(ValidationError, match="failure_reason"):
        Outcome(False, {}, "exploded")
    with pytest.raises(ValidationError, match="exactly when"):
        Outcome(True, {}, "timeout")


def test_tolerances_are_validated() -> None:
    with pytest.raises(ValidationError, match="tip_lateral"):
        Tolerances(tip_lateral=-1.0)
    with pytest.raises(ValidationError, match="tip_height_min"):
        Tolerances(tip_height_min=0.1, tip_height_max=0.05)
    with pytest.raises(ValidationError, match="slip"):
        Tolerances(slip=float("nan"))


def test_an_empty_episode_is_rejected() -> None:
    ep = good_episode()
    empty = replace(ep, times=np.zeros(0))
    with pytest.raises(ValidationError, match="no samples"):
        evaluate(empty)
