"""Scene composition: compiles without warnings, P, cameras, the held tool."""

from __future__ import annotations

import importlib.util

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import ValidationError
from tooluse.frames import Pose, yaw_pose
from tooluse.sim.scene import SceneOptions, build_scene, look_at_quaternion

from . import STANDIN, standin_add_tool

HAVE_TOOLS = importlib.util.find_spec("tooluse.sim.tools") is not None


def _run(scene, seconds: float) -> None:
    for _ in range(round(seconds / scene.model.opt.timestep)):
        mujoco.mj_step(scene.model, scene.data)


def _assert_clean(scene) -> None:
    assert scene.warnings() == {}
    _run(scene, 0.4)
    assert scene.warnings() == {}
    assert np.all(np.isfinite(scene.data.qpos))


def test_robot_only_scene_compiles_without_warnings() -> None:
    scene = build_scene(None)
    _assert_clean(scene)
    assert scene.names.tool_body == -1


@pytest.mark.parametrize("tool_arm", ["right", "left"])
def test_standin_tool_scene_holds_the_tool(tool_arm: str) -> None:
    scene = build_scene("glue-pen", tool_arm, tool_spec=STANDIN, tool_adder=standin_add_tool)
    _assert_clean(scene)
    # welded at grip_from_tool, fingers closed on the 24 mm handle
    held = scene.tool_target_pose()
    assert held is not None
    dp, da = held.distance_to(scene.body_pose(scene.names.tool_body))
    assert dp < 4e-4 and da < np.deg2rad(0.5)
    assert scene.gripper_opening(tool_arm) < 0.3
    other = "left" if tool_arm == "right" else "right"
    assert scene.gripper_opening(other) > 0.95  # press_mode "close": starts open
    # the holding arm did not sag away from neutral
    assert scene.grip_pose(tool_arm).distance_to(scene.neutral_pose(tool_arm))[0] < 3e-3


@pytest.mark.skipif(not HAVE_TOOLS, reason="tooluse.sim.tools (tools engineer) not present")
@pytest.mark.parametrize("tool", ["glue-pen", "drill", "tacker"])
def test_real_tool_scenes_compile_without_warnings(tool: str) -> None:
    scene = build_scene(tool, "right")
    _assert_clean(scene)
    assert scene.tool_target_pose().distance_to(scene.body_pose(scene.names.tool_body))[0] < 1e-3


def test_action_point_site_has_the_pose_of_p() -> None:
    p = yaw_pose([0.7, 0.1, -0.15], np.deg2rad(30.0))
    scene = build_scene(None, action_point=p)
    got = scene.site_pose("action_point")
    dp, da = got.distance_to(p)
    assert dp < 1e-9 and da < 1e-7
    # the marker lies on the workpiece's top face, centred on P, sized as asked
    marker = scene.model.geom("marker")
    assert marker.size[0] == pytest.approx(SceneOptions().marker_size / 2)
    # the workpiece reaches down to the table top
    slab = scene.model.geom("workpiece_slab")
    assert 2 * slab.size[2] == pytest.approx(p.position[2] - SceneOptions().table_top_z)


def test_table_height_and_marker_size_are_options() -> None:
    opt = SceneOptions(table_top_z=-0.12, marker_size=0.06)
    scene = build_scene(None, action_point=Pose.from_xyz_rpy([0.7, 0.0, -0.1]), options=opt)
    top = scene.model.geom("table_top")
    top_z = scene.data.geom_xpos[top.id][2] + top.size[2]
    assert top_z == pytest.approx(-0.12)
    assert scene.model.geom("marker").size[0] == pytest.approx(0.03)


def test_marker_texture_must_exist(tmp_path) -> None:
    with pytest.raises(ValidationError, match="marker_texture"):
        build_scene(None, options=SceneOptions(marker_texture=str(tmp_path / "none.png")))


def test_marker_texture_is_used(tmp_path) -> None:
    import imageio.v3 as iio

    tag = np.zeros((64, 64, 3), dtype=np.uint8)
    tag[16:48, 16:48] = 255
    path = tmp_path / "tag.png"
    iio.imwrite(path, tag)
    scene = build_scene(None, options=SceneOptions(marker_texture=str(path)))
    mat = scene.model.material("marker_mat")
    assert scene.model.ntex >= 2 and mat.texid[mujoco.mjtTextureRole.mjTEXROLE_RGB] >= 0


def test_action_point_below_the_table_is_rejected() -> None:
    with pytest.raises(ValidationError, match="above the table top"):
        build_scene(None, action_point=Pose.from_xyz_rpy([0.7, 0.0, -0.5]))


@pytest.mark.parametrize("camera", ["head_camera", "side_camera"])
def test_cameras_see_the_action_point(camera: str) -> None:
    p = Pose.from_xyz_rpy([0.75, 0.05, -0.15])
    scene = build_scene(None, action_point=p)
    cam = scene.model.camera(camera).id
    pos = scene.data.cam_xpos[cam]
    rot = scene.data.cam_xmat[cam].reshape(3, 3)
    local = rot.T @ (p.position - pos)  # camera frame: looks along -z, y up
    assert local[2] < 0
    fovy = np.deg2rad(scene.model.cam_fovy[cam])
    half_h = np.tan(fovy / 2)
    aspect = 640 / 480
    assert abs(local[1] / -local[2]) < half_h
    assert abs(local[0] / -local[2]) < half_h * aspect


def test_head_camera_sits_at_the_head() -> None:
    scene = build_scene(None)
    head = scene.data.xpos[scene.model.body("head").id]
    cam = scene.data.cam_xpos[scene.model.camera("head_camera").id]
    assert np.linalg.norm(cam - head) < 0.35 and cam[2] > head[2]


def test_reset_restores_the_initial_state() -> None:
    scene = build_scene("glue-pen", tool_spec=STANDIN, tool_adder=standin_add_tool)
    q0 = scene.data.qpos.copy()
    scene.data.ctrl[:] = 0.0
    _run(scene, 0.2)
    assert not np.allclose(scene.data.qpos, q0)
    scene.reset()
    np.testing.assert_array_equal(scene.data.qpos, q0)


def test_body_groups_cover_the_collision_groups() -> None:
    scene = build_scene("glue-pen", tool_spec=STANDIN, tool_adder=standin_add_tool)
    groups = {g for g in scene.body_groups if g is not None}
    assert groups == {"left_arm", "right_arm", "left_gripper", "right_gripper", "torso", "tool",
                      "table", "workpiece"}


@given(
    st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    st.tuples(*[st.floats(-2.0, 2.0)] * 3),
)
def test_look_at_points_the_camera_at_the_target(eye, target) -> None:
    eye, target = np.asarray(eye), np.asarray(target)
    d = target - eye
    assume(np.linalg.norm(d) > 0.1 and np.linalg.norm(d[:2]) > 0.05 * np.linalg.norm(d))
    w, x, y, z = look_at_quaternion(eye, target)
    rot = Rotation.from_quat([x, y, z, w]).as_matrix()
    # a MuJoCo camera looks along its -z axis with y up
    np.testing.assert_allclose(-rot[:, 2], d / np.linalg.norm(d), atol=1e-9)
    assert rot[2, 1] > 0  # image up points upwards
    assert abs(rot[2, 0]) < 1e-9  # no roll: image x stays horizontal
