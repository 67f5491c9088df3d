"""Tools: geometry and masses, names, and buttons that register only when pushed right."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.sim import robot
from tooluse.sim.tools import (
    APPROACH_DISTANCE,
    TOOL_SPECS,
    add_tool,
    mirror_pose,
    tool_spec,
)

TOOLS = ("glue-pen", "drill", "tacker")


def _wxyz(q: np.ndarray) -> list[float]:
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


# --------------------------------------------------------------------------- specs
@pytest.mark.parametrize(
    ("tool", "mass", "length", "mode"),
    [("glue-pen", 0.1, (0.18, 0.24), "close"), ("drill", 1.2, (0.25, 0.32), "close"),
     ("tacker", 0.6, (0.17, 0.23), "open")],
)
def test_specs_have_realistic_mass_length_and_press_mode(
    tool: str, mass: float, length: tuple[float, float], mode: str
) -> None:
    spec = TOOL_SPECS[tool]
    assert spec.mass == pytest.approx(mass, rel=0.05)
    assert length[0] <= spec.length <= length[1]
    assert spec.press_mode == mode
    assert 0 < spec.release_threshold < spec.press_threshold < spec.button_travel


@pytest.mark.parametrize("tool", TOOLS)
def test_add_tool_compiles_with_the_agreed_names_and_mass(tool: str) -> None:
    spec = mujoco.MjSpec()
    names = add_tool(spec, spec.worldbody, tool, Pose.identity(), freejoint=True)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert names.body == "tool/body" and names.tip_site == "tool/tip"
    assert names.grasp_site == "tool/grasp" and names.button_joint == "tool/button"
    assert model.site("tool/button").id >= 0
    assert model.joint("tool/button").type == mujoco.mjtJoint.mjJNT_SLIDE
    assert model.jnt_range[model.joint("tool/button").id][1] == pytest.approx(
        TOOL_SPECS[tool].button_travel
    )
    assert model.body_subtreemass[model.body("tool/body").id] == pytest.approx(
        TOOL_SPECS[tool].mass
    )
    tip = data.site_xpos[model.site("tool/tip").id]
    np.testing.assert_allclose(tip, TOOL_SPECS[tool].tool_from_tip.position, atol=1e-9)
    assert not any(w.number for w in data.warning)


def test_add_tool_rejects_unknown_tools_and_duplicate_names() -> None:
    spec = mujoco.MjSpec()
    with pytest.raises(ValidationError, match="tool must be one of"):
        add_tool(spec, spec.worldbody, "hammer", Pose.identity())
    add_tool(spec, spec.worldbody, "drill", Pose.identity())
    with pytest.raises(ValidationError, match="another prefix"):
        add_tool(spec, spec.worldbody, "drill", Pose.identity())


@pytest.mark.parametrize("tool", TOOLS)
def test_tool_in_use_puts_the_tip_above_p_pointing_down(tool: str) -> None:
    for arm in ("right", "left"):
        s = tool_spec(tool, arm)
        tip = s.action_from_tool @ s.tool_from_tip
        np.testing.assert_allclose(tip.position, [0, 0, s.hover_height], atol=1e-12)
        np.testing.assert_allclose(tip.rotation.apply([0, 0, 1]), [0, 0, -1], atol=1e-12)
        # the button arm comes in from the robot (drill, tacker) or from its own side and
        # above (glue pen); the approach point is APPROACH_DISTANCE back along that axis
        side = -1.0 if arm == "right" else 1.0
        c, sn = np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30))
        want = [0.0, side * c, -sn] if tool == "glue-pen" else [1.0, 0.0, 0.0]
        press = s.action_from_tool @ s.tool_from_press
        approach = s.action_from_tool @ s.tool_from_approach
        axis = press.rotation.apply([0, 0, 1])
        np.testing.assert_allclose(axis, want, atol=1e-12)
        np.testing.assert_allclose(press.position - approach.position,
                                   APPROACH_DISTANCE * axis, atol=1e-12)
        # the fingers close along the button's axis
        finger = press.rotation.apply([1, 0, 0])
        button = s.action_from_tool.rotation.apply(s.press_direction)
        assert abs(abs(float(finger @ button)) - 1.0) < 1e-9


@pytest.mark.parametrize("tool", TOOLS)
def test_left_tool_arm_is_the_mirror_image(tool: str) -> None:
    right, left = tool_spec(tool, "right"), tool_spec(tool, "left")
    for a, b in ((right.action_from_tool @ right.tool_from_press,
                  left.action_from_tool @ left.tool_from_press),
                 (right.action_from_tool @ right.tool_from_grasp,
                  left.action_from_tool @ left.tool_from_grasp)):
        np.testing.assert_allclose(b.position, a.position * [1, -1, 1], atol=1e-12)
        # mirrored approach axis
        np.testing.assert_allclose(b.rotation.apply([0, 0, 1]),
                                   a.rotation.apply([0, 0, 1]) * [1, -1, 1], atol=1e-12)


@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
        lambda q: np.linalg.norm(q) > 0.1
    ),
    st.booleans(),
)
def test_mirror_pose_is_an_involution_and_mirrors_positions(
    xyz: list[float], quat: list[float], gripper: bool
) -> None:
    q = np.asarray(quat) / np.linalg.norm(quat)
    pose = Pose(np.asarray(xyz), q)
    once = mirror_pose(pose, gripper=gripper)
    np.testing.assert_allclose(once.position, pose.position * [1, -1, 1], atol=1e-12)
    twice = mirror_pose(once, gripper=gripper)
    dp, da = twice.distance_to(pose)
    assert dp < 1e-12 and da < 1e-6
    # the mirrored z axis is the mirror of the z axis
    np.testing.assert_allclose(once.rotation.apply([0, 0, 1]),
                               pose.rotation.apply([0, 0, 1]) * [1, -1, 1], atol=1e-9)


# --------------------------------------------------------------------------- a box finger
def _finger_scene(tool: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    add_tool(spec, spec.worldbody, tool, Pose.identity())  # welded to the world
    finger = spec.worldbody.add_body(name="finger", mocap=True, pos=[0.0, 0.0, 1.0])
    finger.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.004, 0.004, 0.015])
    model = spec.compile()
    return model, mujoco.MjData(model)


def _sweep(model: mujoco.MjModel, data: mujoco.MjData, start: np.ndarray, end: np.ndarray,
           quat_wxyz: list[float], duration: float = 0.4) -> tuple[float, bool]:
    """Move the mocap finger from start to end (tool frame).

    Returns the largest travel and whether the finger touched the button cap.
    """
    jid = model.joint("tool/button").id
    cap = model.geom("tool/button_cap").id
    steps = int(duration / model.opt.timestep)
    best = 0.0
    touched = False
    for k in range(steps + 100):
        s = min(1.0, k / steps)
        data.mocap_pos[0] = start + (end - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)
        data.mocap_quat[0] = quat_wxyz
        mujoco.mj_step(model, data)
        best = max(best, float(data.qpos[model.jnt_qposadr[jid]]))
        touched |= any(cap in (c.geom1, c.geom2) for c in data.contact[: data.ncon])
    return best, touched


def _cap_frame(tool: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    b = TOOL_SPECS[tool].button
    normal = np.asarray(b.normal)
    top = np.asarray(b.rest_position) + normal * b.half_size[2]
    tangent = np.asarray(b.tangent)
    return top, normal, tangent, b.half_size[0]


@pytest.mark.parametrize("tool", TOOLS)
def test_a_finger_pushing_along_the_axis_registers_a_press(tool: str) -> None:
    model, data = _finger_scene(tool)
    top, normal, _, _ = _cap_frame(tool)
    half = 0.015  # finger box half length along its z
    rot = Rotation.align_vectors([normal], [[0.0, 0.0, 1.0]])[0].as_quat()
    start = top + normal * (half + 0.01)
    end = top + normal * (half - 0.007)  # 7 mm past the cap's rest face
    travel, touched = _sweep(model, data, start, end, _wxyz(rot))
    assert touched
    assert travel >= TOOL_SPECS[tool].press_threshold


@pytest.mark.parametrize("tool", TOOLS)
def test_a_finger_brushing_the_cap_from_the_side_does_not_press(tool: str) -> None:
    model, data = _finger_scene(tool)
    top, normal, tangent, half_t = _cap_frame(tool)
    rot = Rotation.align_vectors([normal], [[0.0, 0.0, 1.0]])[0].as_quat()
    # finger beside the cap, its lower end 4 mm below the cap face; push 2 mm into the
    # cap's side, then slide along the side (perpendicular to the press axis)
    side = top + normal * (0.015 - 0.004)
    start = side + tangent * (half_t + 0.004 + 0.02)
    touch = side + tangent * (half_t + 0.004 - 0.002)
    other = np.cross(normal, tangent)
    travel_in, touched_in = _sweep(model, data, start, touch, _wxyz(rot))
    travel_along, touched_along = _sweep(model, data, touch, touch + other * 0.02, _wxyz(rot))
    assert touched_in and touched_along
    assert max(travel_in, travel_along) < TOOL_SPECS[tool].release_threshold


# --------------------------------------------------------------------------- a real gripper
def _gripper_scene(tool: str) -> tuple[mujoco.MjModel, mujoco.MjData, Pose]:
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    add_tool(spec, spec.worldbody, tool, Pose.identity())
    hand = spec.worldbody.add_body(name="hand", mocap=True)
    gripper = mujoco.MjSpec.from_file(str(robot.GRIPPER_XML))
    for mesh in gripper.meshes:
        mesh.file = str((robot.GRIPPER_XML.parent / (gripper.meshdir or "") / mesh.file).resolve())
    gripper.meshdir = ""
    for sensor in list(gripper.sensors):
        gripper.delete(sensor)
    hand.add_frame().attach_body(gripper.body("gripper_base"), "g/", "")
    for f in ("l", "r"):  # as in tooluse.sim.robot: each finger servo gets its joint's range
        spec.actuator(f"g/gripper_{f}_finger_joint").ctrlrange = spec.joint(
            f"g/{f}_finger_joint"
        ).range
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sid = model.site("g/grip_site").id
    grip = Pose(data.site_xpos[sid].copy(),
                Rotation.from_matrix(data.site_xmat[sid].reshape(3, 3)).as_quat())
    hand_from_grip = Pose(data.xpos[model.body("hand").id].copy(),
                          np.array([0.0, 0.0, 0.0, 1.0])).inverse() @ grip
    return model, data, hand_from_grip


def _press_with_gripper(
    tool: str, roll: float, start: float | None = None
) -> tuple[float, float, int]:
    """Approach the press pose (rolled by ``roll`` about the approach axis), press, release.

    ``start`` is the gripper opening on the way in (default: the tool's press mode's).
    Returns (largest travel while pressing, travel after releasing, tool contacts on the
    way in).
    """
    model, data, hand_from_grip = _gripper_scene(tool)
    spec = TOOL_SPECS[tool]
    press = spec.tool_from_press @ Pose(np.zeros(3), Rotation.from_euler("z", roll).as_quat())
    approach = press @ Pose(np.array([0.0, 0.0, -APPROACH_DISTANCE]), np.array([0, 0, 0, 1.0]))
    acts = [model.actuator(f"g/gripper_{f}_finger_joint").id for f in ("l", "r")]
    joints = [model.joint(f"g/{f}_finger_joint").qposadr[0] for f in ("l", "r")]
    if start is None:
        start = 1.0 if spec.press_mode == "close" else 0.0
    data.qpos[joints] = robot.finger_positions(start)
    data.ctrl[acts] = robot.finger_positions(start)
    jid = model.jnt_qposadr[model.joint("tool/button").id]
    tool_geoms = {model.geom(n).id for n in range(model.ngeom)
                  if model.geom(n).name.startswith("tool/")}

    def place(p: Pose) -> None:
        h = p @ hand_from_grip.inverse()
        data.mocap_pos[0] = h.position
        data.mocap_quat[0] = _wxyz(h.quaternion)

    steps = int(0.6 / model.opt.timestep)
    contacts = 0
    for k in range(steps):
        s = k / steps
        s = 10 * s**3 - 15 * s**4 + 6 * s**5
        place(Pose(approach.position + (press.position - approach.position) * s,
                   press.quaternion))
        mujoco.mj_step(model, data)
        contacts = max(contacts, sum(
            1 for c in data.contact[: data.ncon]
            if (c.geom1 in tool_geoms) != (c.geom2 in tool_geoms)
        ))
    data.ctrl[acts] = robot.finger_positions(1.0 - start)
    pressed = 0.0
    for _ in range(int(0.6 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        pressed = max(pressed, float(data.qpos[jid]))
    data.ctrl[acts] = robot.finger_positions(start)
    for _ in range(int(0.6 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return pressed, float(data.qpos[jid]), contacts


@pytest.mark.parametrize("tool", TOOLS)
def test_the_gripper_at_the_press_pose_presses_and_releases(tool: str) -> None:
    pressed, after, contacts = _press_with_gripper(tool, 0.0)
    spec = TOOL_SPECS[tool]
    assert pressed >= spec.press_threshold
    assert after < spec.release_threshold
    assert contacts == 0  # the approach itself touches nothing


@pytest.mark.parametrize("tool", TOOLS)
def test_a_gripper_turned_90_degrees_does_not_press(tool: str) -> None:
    pressed, _, contacts = _press_with_gripper(tool, np.pi / 2)
    assert pressed < TOOL_SPECS[tool].release_threshold
    if tool != "tacker":  # open jaws across the barrel/handle hit it on the way in
        assert contacts > 0


def test_an_open_gripper_collides_with_the_tacker_on_the_way_into_the_hand_hole() -> None:
    # (the mocap hand is kinematic and forces its way on, so only the contact is checked)
    _, _, contacts = _press_with_gripper("tacker", 0.0, start=1.0)
    assert contacts > 0
    _, _, clean = _press_with_gripper("tacker", 0.0)
    assert clean == 0


# --------------------------------------------------------------------------- in the scene
@pytest.mark.parametrize("tool", TOOLS)
def test_the_tool_stays_in_the_moving_gripper(tool: str) -> None:
    from tooluse.sim.scene import build_scene

    scene = build_scene(tool)
    model, data = scene.model, scene.data
    acts = scene.names.arm_actuators["right"]
    q0 = data.ctrl[acts].copy()
    worst = 0.0
    start = scene.grip_pose("right").position
    moved = 0.0
    steps = int(1.0 / model.opt.timestep)
    for k in range(steps):
        s = np.sin(np.pi * k / steps)
        data.ctrl[acts] = q0 + s * np.array([0.4, -0.3, 0.0, 0.3, 0.0, 0.3, 0.8])
        mujoco.mj_step(model, data)
        if k % 25 == 0:
            dp, _ = scene.body_pose("tool/body").distance_to(scene.tool_target_pose())
            worst = max(worst, dp)
            moved = max(moved, float(np.linalg.norm(scene.grip_pose("right").position - start)))
    assert moved > 0.1
    assert worst < 1e-3
    assert float(data.qpos[scene.names.button_qpos]) < TOOL_SPECS[tool].release_threshold
