"""The Baxter model: joint names, neutral pose, grippers, actuators, assets."""

from __future__ import annotations

import mujoco
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tooluse.sim import robot
from tooluse.sim.scene import neutral_grip_pose


def test_robot_spec_has_two_arms_with_position_servos_and_grippers() -> None:
    model = robot.build_robot_spec().compile()
    for arm in ("left", "right"):
        for joint, act in zip(robot.ARM_JOINTS[arm], robot.ARM_ACTUATORS[arm], strict=True):
            a = model.actuator(act)
            assert model.joint(a.trnid[0]).name == joint
            assert a.biastype[0] == mujoco.mjtBias.mjBIAS_AFFINE  # a position servo
            assert a.gainprm[0] > 0 and a.biasprm[1] == -a.gainprm[0]
        for name in robot.FINGER_ACTUATORS[arm]:
            model.actuator(name)
        model.site(robot.GRIP_SITE[arm])
        for body in robot.ARM_BODIES[arm]:
            assert model.body_gravcomp[model.body(body).id] == 1.0
    assert model.nu == 18
    assert not any(model.actuator(i).name.startswith("torq_") for i in range(model.nu))


def test_base_frame_is_the_world_origin() -> None:
    model = robot.build_robot_spec().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.xpos[model.body("base").id], 0.0)
    # the arm mounts sit where Baxter's URDF puts them in base (x fwd, y left, z up)
    np.testing.assert_allclose(
        data.xpos[model.body("left_arm_mount").id], [0.024645, 0.219645, 0.118588], atol=1e-6
    )


def test_neutral_poses_mirror_each_other() -> None:
    left, right = neutral_grip_pose("left"), neutral_grip_pose("right")
    np.testing.assert_allclose(left.position, right.position * [1, -1, 1], atol=1e-6)
    mirror = np.diag([1.0, -1.0, 1.0])
    r_left = left.rotation.as_matrix()
    r_right = right.rotation.as_matrix()
    # the approach axes (z) mirror through the x-z plane; the finger axes (x) mirror up to
    # sign (the gripper is symmetric under a half turn about its z axis)
    np.testing.assert_allclose(mirror @ r_right[:, 2], r_left[:, 2], atol=1e-6)
    np.testing.assert_allclose(np.abs(mirror @ r_right[:, 0] @ r_left[:, 0]), 1.0, atol=1e-6)
    # neutral is in front of the robot, above the table
    assert 0.4 < right.position[0] < 0.9 and right.position[1] < -0.1


@given(st.floats(0.0, 1.0))
def test_finger_mapping_round_trips(opening: float) -> None:
    ql, qr = robot.finger_positions(opening)
    assert robot.FINGER_CLOSED - 1e-12 <= ql <= robot.FINGER_OPEN + 1e-12
    assert qr == -ql
    assert abs(robot.opening_from_fingers(ql, qr) - opening) < 1e-9


def test_finger_mapping_opens_the_gripper() -> None:
    model = robot.build_robot_spec().compile()
    data = mujoco.MjData(model)
    gaps = []
    for opening in (0.0, 1.0):
        l, r = robot.finger_positions(opening)
        data.qpos[model.joint(robot.FINGER_JOINTS["right"][0]).qposadr[0]] = l
        data.qpos[model.joint(robot.FINGER_JOINTS["right"][1]).qposadr[0]] = r
        mujoco.mj_kinematics(model, data)
        pl = data.geom_xpos[model.geom("right_gripper/l_fingerpad_g0").id]
        pr = data.geom_xpos[model.geom("right_gripper/r_fingerpad_g0").id]
        gaps.append(np.linalg.norm(pl - pr))
    assert gaps[0] < 0.03 < 0.08 < gaps[1]


def test_assets_are_small_and_licensed() -> None:
    files = [p for p in robot.ASSET_DIR.rglob("*") if p.is_file()]
    assert sum(p.stat().st_size for p in files) < 4e6
    licence = (robot.ASSET_DIR / "LICENSE.robosuite.txt").read_text()
    assert "MIT License" in licence
    assert (robot.ASSET_DIR / "baxter" / "robot.xml").is_file()
