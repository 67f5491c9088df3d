"""Tests of tooluse.sim (robot side); ``standin_tool`` is a small tool for them.

The stand-in keeps these tests independent of ``tooluse.sim.tools``: a box handle held by
the tool arm, a tip site and a spring button on a slide joint, with the names that
``add_tool`` agrees to create (body ``tool/body``, sites ``tool/tip``, ``tool/grasp``,
``tool/button``, joint ``tool/button``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np

from tooluse.frames import Pose


@dataclass(frozen=True)
class StandInSpec:
    name: str
    mass: float
    press_mode: str
    grip_from_tool: Pose
    tool_from_tip: Pose
    tool_from_press: Pose
    tool_from_approach: Pose
    button_travel: float
    press_threshold: float
    release_threshold: float


STANDIN = StandInSpec(
    name="glue-pen",
    mass=0.2,
    press_mode="close",
    grip_from_tool=Pose.identity(),
    tool_from_tip=Pose.from_xyz_rpy([0.0, 0.0, 0.12]),
    tool_from_press=Pose.from_xyz_rpy([0.0, 0.03, 0.06], [np.pi / 2, 0.0, 0.0]),
    tool_from_approach=Pose.from_xyz_rpy([0.0, 0.10, 0.06], [np.pi / 2, 0.0, 0.0]),
    button_travel=0.006,
    press_threshold=0.004,
    release_threshold=0.001,
)


def standin_add_tool(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    tool: str,
    pose: Pose,
    prefix: str = "tool/",
    freejoint: bool = False,
) -> dict[str, str]:
    q = pose.quaternion
    body = parent.add_body(
        name=f"{prefix}body", pos=pose.position.tolist(), quat=[q[3], q[0], q[1], q[2]]
    )
    if freejoint:
        body.add_freejoint(name=f"{prefix}free")
    # a 24 mm wide handle between the fingers (closing axis = grip x), body along grip z
    body.add_geom(
        name=f"{prefix}handle", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.012, 0.012, 0.06],
        pos=[0.0, 0.0, 0.03], rgba=[0.2, 0.5, 0.9, 1.0], mass=0.15,
    )
    body.add_site(name=f"{prefix}tip", pos=[0.0, 0.0, 0.12], size=[0.004, 0.004, 0.004])
    body.add_site(name=f"{prefix}grasp", pos=[0.0, 0.0, 0.0], size=[0.004, 0.004, 0.004])
    button = body.add_body(name=f"{prefix}button_body", pos=[0.0, 0.016, 0.06])
    joint = button.add_joint(
        name=f"{prefix}button", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, -1.0, 0.0],
        range=[0.0, 0.006],
    )
    joint.stiffness = [300.0, 0.0, 0.0]
    joint.damping = [2.0, 0.0, 0.0]
    button.add_geom(
        name=f"{prefix}button_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.008, 0.004, 0.008], rgba=[0.9, 0.2, 0.2, 1.0], mass=0.01,
    )
    button.add_site(name=f"{prefix}button", pos=[0.0, 0.0, 0.0], size=[0.003, 0.003, 0.003])
    return {"body": f"{prefix}body", "tip": f"{prefix}tip", "button": f"{prefix}button"}


def keyframe_plan(
    neutral: dict[str, Pose],
    keys: dict[str, list[tuple[float, Pose, float]]],
    steps: tuple,
    *,
    tool: str = "glue-pen",
    tool_arm: str = "right",
    rate: float = 100.0,
    method: str = "sequential-cartesian",
):
    """A Plan through minimum-jerk keyframes ``(t, pose, gripper)`` per arm.

    An arm without keys holds its neutral pose (gripper from its first key or open).
    """
    from scipy.spatial.transform import Rotation, Slerp

    from tooluse.plan import ArmPlan, Plan

    t_end = max(k[-1][0] for k in keys.values())
    times = np.arange(0.0, t_end + 1e-9, 1.0 / rate)
    n = len(times)
    arms = {}
    for arm in ("left", "right"):
        ks = keys.get(arm) or [(0.0, neutral[arm], 1.0 if arm != tool_arm else 0.0)]
        if ks[-1][0] < t_end:
            ks = [*ks, (t_end, ks[-1][1], ks[-1][2])]
        pos = np.tile(ks[0][1].position, (n, 1))
        quat = np.tile(ks[0][1].quaternion, (n, 1))
        grip = np.full(n, ks[0][2])
        for (ta, pa, ga), (tb, pb, gb) in itertools.pairwise(ks):
            m = (times >= ta) & (times <= tb)
            s = (times[m] - ta) / (tb - ta)
            s = s**3 * (10 - 15 * s + 6 * s * s)
            pos[m] = pa.position + (pb.position - pa.position) * s[:, None]
            slerp = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([pa.quaternion, pb.quaternion])))
            quat[m] = slerp(s).as_quat()
            grip[m] = ga + (gb - ga) * s
        arms[arm] = ArmPlan(pos, quat, np.zeros((n, 3)), np.zeros((n, 3)), grip)
    return Plan(times, arms, steps, Pose.identity(), tool, tool_arm, method=method)


def shifted(pose: Pose, offset) -> Pose:
    return Pose(pose.position + np.asarray(offset, dtype=np.float64), pose.quaternion)
