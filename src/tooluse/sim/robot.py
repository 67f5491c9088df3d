"""The simulated Baxter: arms, two Rethink electric grippers, actuators, gravity compensation.

The model comes from robosuite 1.5.2's assets (MIT; copied and decimated into
``tooluse/sim/assets`` by ``scripts/prepare_assets.py``, licence kept beside them) and is
modified here with :class:`mujoco.MjSpec`:

* the ``base`` body sits at the world origin, so the world frame *is* Baxter's ``base``
  frame (x forward, y left, z up), as on the real robot;
* a Rethink electric gripper is attached to each ``{arm}_hand`` with the prefix
  ``"{arm}_gripper/"``; its ``grip_site`` (between the finger pads) is the end-effector
  frame: z points out of the gripper (approach), x is the fingers' closing axis;
* robosuite's torque motors are replaced by joint position servos (:data:`ARM_KP`,
  :data:`ARM_KV`), the finger servos are kept;
* arm and gripper bodies are gravity-compensated (as Baxter's own controller does);
* the torso gets primitive collision geoms (a box column and a box chest) instead of
  its mesh, whose convex hull is much bigger than the torso.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from tooluse._schema import ARMS, check_arm
from tooluse.frames import FloatArray

ASSET_DIR = Path(__file__).resolve().parent / "assets"
BAXTER_XML = ASSET_DIR / "baxter" / "robot.xml"
GRIPPER_XML = ASSET_DIR / "rethink_gripper" / "gripper.xml"

_JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
#: The 7 arm joint names per arm, proximal to distal (Baxter's names).
ARM_JOINTS: dict[str, tuple[str, ...]] = {
    arm: tuple(f"{arm}_{j}" for j in _JOINT_SUFFIXES) for arm in ARMS
}
#: Sign that mirrors a right-arm joint angle onto the left arm (about the x-z plane).
_MIRROR = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
_RIGHT_NEUTRAL = np.array([0.403, -0.636, 0.114, 1.432, 0.735, 1.205, -0.269])
#: Neutral (default) joint configuration per arm: robosuite's Baxter default, left mirrored.
NEUTRAL_Q: dict[str, FloatArray] = {"right": _RIGHT_NEUTRAL, "left": _RIGHT_NEUTRAL * _MIRROR}
for _q in NEUTRAL_Q.values():
    _q.setflags(write=False)

#: Name prefix of each arm's gripper elements.
GRIPPER_PREFIX: dict[str, str] = {arm: f"{arm}_gripper/" for arm in ARMS}
#: End-effector site per arm (between the finger pads).
GRIP_SITE: dict[str, str] = {arm: f"{arm}_gripper/grip_site" for arm in ARMS}
#: Body carrying the grip site (identity offset), used for welds.
GRIP_BODY: dict[str, str] = {arm: f"{arm}_gripper/eef" for arm in ARMS}
#: Finger slide joints per arm: (l_finger, r_finger).
FINGER_JOINTS: dict[str, tuple[str, str]] = {
    arm: (f"{arm}_gripper/l_finger_joint", f"{arm}_gripper/r_finger_joint") for arm in ARMS
}
#: l_finger joint position when fully closed / fully open (r_finger is the negative).
FINGER_CLOSED = -0.0115
FINGER_OPEN = 0.020833
#: Actuator names: arm servos ``"{joint}_pos"``, finger servos as in the gripper file.
ARM_ACTUATORS: dict[str, tuple[str, ...]] = {
    arm: tuple(f"{j}_pos" for j in ARM_JOINTS[arm]) for arm in ARMS
}
FINGER_ACTUATORS: dict[str, tuple[str, str]] = {
    arm: (
        f"{arm}_gripper/gripper_l_finger_joint",
        f"{arm}_gripper/gripper_r_finger_joint",
    )
    for arm in ARMS
}

#: Joint position-servo stiffness (N m/rad) per joint s0..w2; about (2 pi 8 Hz)^2 times the
#: joint-space inertia at the neutral pose (see docs/simulation.md).
ARM_KP = np.array([6700.0, 5400.0, 2200.0, 1500.0, 240.0, 220.0, 130.0])
#: Joint servo damping (N m s/rad): near-critical for the same inertia.
ARM_KV = np.array([270.0, 220.0, 90.0, 60.0, 10.0, 9.0, 5.0])
#: Torque limits of the servos (N m), Baxter's published peak torques.
ARM_TORQUE = np.array([50.0, 50.0, 50.0, 50.0, 15.0, 15.0, 15.0])

#: Bodies of each arm (for collision groups and gravity compensation).
ARM_BODIES: dict[str, tuple[str, ...]] = {
    arm: tuple(
        f"{arm}_{b}"
        for b in (
            "upper_shoulder",
            "lower_shoulder",
            "upper_elbow",
            "lower_elbow",
            "upper_forearm",
            "lower_forearm",
            "wrist",
            "hand",
        )
    )
    for arm in ARMS
}


def _absolute_mesh_paths(spec: mujoco.MjSpec, xml: Path) -> None:
    base = xml.parent / (spec.meshdir or "")
    for mesh in spec.meshes:
        mesh.file = str((base / mesh.file).resolve())
    spec.meshdir = ""


def finger_positions(opening: float) -> tuple[float, float]:
    """Finger joint targets ``(l, r)`` for a normalised opening (0 closed .. 1 open)."""
    o = _clip01(float(opening))
    left = FINGER_CLOSED + o * (FINGER_OPEN - FINGER_CLOSED)
    return left, -left


def opening_from_fingers(q_left: float, q_right: float) -> float:
    """Normalised opening (0 closed .. 1 open) from the two finger joint positions."""
    mean = 0.5 * (q_left - q_right)
    return _clip01(float((mean - FINGER_CLOSED) / (FINGER_OPEN - FINGER_CLOSED)))


def _clip01(x: float) -> float:
    """``np.clip(x, 0, 1)`` for one float (NaN stays NaN), without numpy's call overhead."""
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


def _add_torso_collision(spec: mujoco.MjSpec) -> None:
    torso = spec.body("torso")
    common = {"contype": 1, "conaffinity": 1, "group": 3, "rgba": [0.6, 0.2, 0.2, 0.3]}
    # the pedestal column below the arm mounts and the chest between them
    col = torso.add_geom(name="torso_column_col", type=mujoco.mjtGeom.mjGEOM_BOX, **common)
    col.size = [0.13, 0.14, 0.30]
    col.pos = [-0.06, 0.0, -0.25]
    chest = torso.add_geom(name="torso_chest_col", type=mujoco.mjtGeom.mjGEOM_BOX, **common)
    chest.size = [0.12, 0.12, 0.28]
    chest.pos = [-0.08, 0.0, 0.30]


def build_robot_spec() -> mujoco.MjSpec:
    """Baxter with two grippers, position servos and gravity compensation, as an MjSpec.

    The returned spec is a fresh object: callers add the scene (table, tool, cameras).
    """
    spec = mujoco.MjSpec.from_file(str(BAXTER_XML))
    _absolute_mesh_paths(spec, BAXTER_XML)
    spec.modelname = "tooluse_baxter"
    spec.body("base").pos = [0.0, 0.0, 0.0]
    for cam in list(spec.cameras):
        if cam.name in ("robotview", "right_eye_in_hand", "left_eye_in_hand"):
            spec.delete(cam)
    _add_torso_collision(spec)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for arm in ARMS:
        gripper = mujoco.MjSpec.from_file(str(GRIPPER_XML))
        _absolute_mesh_paths(gripper, GRIPPER_XML)
        for sensor in list(gripper.sensors):
            gripper.delete(sensor)
        for site in list(gripper.sites):
            if site.name in ("grip_site_cylinder", "ee_x", "ee_y", "ee_z"):
                gripper.delete(site)
            else:
                site.group = 4
        frame = spec.body(f"{arm}_hand").add_frame()
        frame.attach_body(gripper.body("gripper_base"), GRIPPER_PREFIX[arm], "")
    for arm in ARMS:
        # robosuite gives both finger servos the l-finger's control range; use each joint's
        for act_name, joint_name in zip(FINGER_ACTUATORS[arm], FINGER_JOINTS[arm], strict=True):
            spec.actuator(act_name).ctrlrange = spec.joint(joint_name).range
    for geom in spec.geoms:
        # collision geoms go to group 3 (hidden in renders), visuals stay in group 1
        if (geom.contype or geom.conaffinity) and geom.group == 0:
            geom.group = 3
    for site in spec.sites:
        site.group = 4
    for arm in ARMS:
        for k, joint in enumerate(ARM_JOINTS[arm]):
            j = spec.joint(joint)
            j.damping = [0.5, 0.0, 0.0]
            act = spec.add_actuator(name=ARM_ACTUATORS[arm][k], target=joint)
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.set_to_position(kp=float(ARM_KP[k]), kv=float(ARM_KV[k]))
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = j.range
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-float(ARM_TORQUE[k]), float(ARM_TORQUE[k])]
        for body in ARM_BODIES[arm]:
            spec.body(body).gravcomp = 1.0
        for body in spec.body(f"{arm}_hand").find_all(mujoco.mjtObj.mjOBJ_BODY):
            body.gravcomp = 1.0
    return spec


def joint_qpos_indices(model: mujoco.MjModel, arm: str) -> np.ndarray:
    """qpos addresses of the 7 arm joints of ``arm``."""
    check_arm("arm", arm)
    return np.array([model.joint(j).qposadr[0] for j in ARM_JOINTS[arm]], dtype=np.int64)


def joint_dof_indices(model: mujoco.MjModel, arm: str) -> np.ndarray:
    """qvel (dof) addresses of the 7 arm joints of ``arm``."""
    check_arm("arm", arm)
    return np.array([model.joint(j).dofadr[0] for j in ARM_JOINTS[arm]], dtype=np.int64)


__all__ = [
    "ARM_ACTUATORS",
    "ARM_BODIES",
    "ARM_JOINTS",
    "ARM_KP",
    "ARM_KV",
    "ARM_TORQUE",
    "ASSET_DIR",
    "FINGER_ACTUATORS",
    "FINGER_CLOSED",
    "FINGER_JOINTS",
    "FINGER_OPEN",
    "GRIPPER_PREFIX",
    "GRIP_BODY",
    "GRIP_SITE",
    "NEUTRAL_Q",
    "build_robot_spec",
    "finger_positions",
    "joint_dof_indices",
    "joint_qpos_indices",
    "opening_from_fingers",
]
