"""Collision-aware IK: the arm keeps its margins where the plain IK drives it into the head."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.sim.collision import BODY_MARGIN, build_collision_model
from tooluse.sim.ik import ArmIK, IKInfeasible
from tooluse.sim.robot import NEUTRAL_Q
from tooluse.sim.scene import SceneOptions, build_scene
from tooluse.sim.teacher import seen_action_point, use_poses

DT = 0.01
OPENINGS = {"left": 1.0, "right": 0.0}
#: an action point on the table close to the robot's mid-plane: the drill's tool-use pose
#: there folds the right elbow into Baxter's head with the plain IK
NEAR_P = Pose(np.array([0.55, -0.08, SceneOptions().table_top_z + 0.03]),
              np.array([0.0, 0.0, 0.0, 1.0]))


@pytest.fixture(scope="module")
def scene():
    return build_scene("drill", "right", seen_action_point("drill"))


@pytest.fixture(scope="module")
def head_target() -> Pose:
    return use_poses("drill", NEAR_P)["tool_use"]


def _aware(scene) -> tuple[ArmIK, object]:
    cm = build_collision_model(scene)
    ik = ArmIK("right", collision=cm)
    ik.set_world({"left": NEUTRAL_Q["left"]}, OPENINGS)
    ik.set_interaction("free")
    ik.set_posture(None)
    # a separate copy to judge the commands with (the IK poses its own configuration)
    return ik, build_collision_model(scene)


def _path(start: Pose, goal: Pose, n_move: int, n: int):
    """Minimum-jerk positions and slerped orientations from start to goal, then a hold."""
    s = np.clip(np.arange(n) / n_move, 0.0, 1.0)
    s = s**3 * (10 - 15 * s + 6 * s * s)
    pos = start.position + s[:, None] * (goal.position - start.position)
    rot = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([start.quaternion, goal.quaternion])))
    return pos, rot(s).as_quat()


def _track(ik: ArmIK, judge, pos, quat) -> tuple[np.ndarray, list[dict]]:
    q = NEUTRAL_Q["right"].copy()
    per_tick = []
    for k in range(len(pos)):
        try:
            q = ik.track_arrays(pos[k], quat[k], q, DT, 1)
        except IKInfeasible:
            pass  # the executor holds the arm; the clearance must hold all the same
        judge.set_state({"left": NEUTRAL_Q["left"], "right": q}, OPENINGS)
        per_tick.append({c.pair_class: c for c in judge.clearances("right")})
    return q, per_tick


def test_plain_ik_drives_the_elbow_into_the_head(scene, head_target) -> None:
    result = ArmIK("right").solve_robust(head_target)
    assert result.converged
    cm = build_collision_model(scene)
    cm.set_state({"left": NEUTRAL_Q["left"], "right": result.q}, OPENINGS)
    body = {c.pair_class: c for c in cm.clearances("right")}["body"]
    assert body.distance < -0.02, body  # 5-6 cm deep with this pose
    assert {body.body_a, body.body_b} == {"collision_head_link_1", "right_upper_elbow"}


def test_aware_ik_keeps_the_body_margin_on_the_way_to_the_head(scene, head_target) -> None:
    ik, judge = _aware(scene)
    pos, quat = _path(scene.neutral_pose("right"), head_target, 200, 300)
    q, ticks = _track(ik, judge, pos, quat)
    body = np.array([t["body"].distance for t in ticks])
    worst = int(np.argmin(body))
    assert body[worst] >= BODY_MARGIN - 1e-3, (
        f"tick {worst}: {ticks[worst]['body'].body_a} and {ticks[worst]['body'].body_b} at "
        f"{body[worst] * 1000:.1f} mm"
    )
    # the margin is active (the arm really went around the head, not away from it) ...
    assert body.min() < BODY_MARGIN + 5e-3
    # ... and the grip site still arrives
    dp, _ = ik.fk(q).distance_to(head_target)
    assert dp < 5e-3, f"final position error {dp * 1000:.1f} mm"
    for t in ticks:
        for c in t.values():
            assert c.distance >= c.margin - 1e-3, c


@settings(max_examples=8, deadline=None, derandomize=True)
@given(
    st.floats(0.25, 0.60),  # x
    st.floats(-0.30, 0.05),  # y: across the robot's mid-plane towards the head
    st.floats(-0.05, 0.45),  # z
    st.floats(-1.0, 1.0),  # yaw offset of the orientation
)
def test_aware_ik_never_goes_below_its_margins_near_the_head(
    scene, head_target, x: float, y: float, z: float, yaw: float
) -> None:
    ik, judge = _aware(scene)
    rot = Rotation.from_euler("z", yaw) * Rotation.from_quat(head_target.quaternion)
    goal = Pose(np.array([x, y, z]), rot.as_quat())
    pos, quat = _path(scene.neutral_pose("right"), goal, 100, 150)
    _, ticks = _track(ik, judge, pos, quat)
    for k, t in enumerate(ticks):
        for c in t.values():
            assert c.distance >= c.margin - 1e-3, (
                f"tick {k}: {c.body_a} and {c.body_b} at {c.distance * 1000:.1f} mm, "
                f"{c.pair_class} margin {c.margin * 1000:.0f} mm"
            )


def test_aware_ik_keeps_the_tool_out_of_the_table(scene, head_target) -> None:
    """Regression: _PairLimit dropped a pair's row when its closest points coincided
    (distance exactly 0); with a 0 margin the damper drove the drill onto the table, the
    row vanished and one 10 ms step sank it 14.5 mm in."""
    ik, judge = _aware(scene)
    goal = Pose(np.array([0.5, 0.0, 0.0]), head_target.quaternion)  # the tool below the top
    pos, quat = _path(scene.neutral_pose("right"), goal, 100, 150)
    _, ticks = _track(ik, judge, pos, quat)
    tool_table = np.array([t["tool_table"].distance for t in ticks])
    assert tool_table.min() >= -1e-3, f"{tool_table.min() * 1000:.1f} mm"


def test_solve_keeps_the_margin_that_plain_solve_breaks(scene, head_target) -> None:
    """Regression: ArmIK.solve (dt=1, no step bound) took its first step straight through
    the head (-15 cm): at neutral the elbow-head pair is exactly at margin +
    DETECTION_DISTANCE, so no damper row was added and one unbounded step crossed the band."""
    ik, judge = _aware(scene)
    result = ik.solve(head_target, NEUTRAL_Q["right"], max_iterations=200)
    judge.set_state({"left": NEUTRAL_Q["left"], "right": result.q}, OPENINGS)
    body = {c.pair_class: c for c in judge.clearances("right")}["body"]
    assert body.distance >= BODY_MARGIN - 1e-3, body


def test_plain_and_aware_ik_agree_on_forward_kinematics(scene) -> None:
    ik, _ = _aware(scene)
    plain = ArmIK("right")
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = NEUTRAL_Q["right"] + rng.uniform(-0.3, 0.3, 7)
        a, b = ik.fk(q), plain.fk(q)
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)
        assert a.distance_to(b)[1] < 1e-9


def test_posture_target_must_be_seven_joints(scene) -> None:
    ik, _ = _aware(scene)
    with pytest.raises(ValidationError, match=r"\(7,\)"):
        ik.set_posture(np.zeros(6))
    ik.set_posture(np.full(7, np.nan))  # NaN: neutral
    ik.set_posture(NEUTRAL_Q["right"] + 0.1)
