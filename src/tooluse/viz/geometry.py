"""The simulator's geometry for the viewer: visual geoms per body and body poses per sample.

The scene is the simulator's own (:func:`tooluse.sim.scene.build_scene`: Baxter with its
decimated meshes from ``tooluse/sim/assets``, the tool's primitives, table and
workpiece). Each body's visual geoms (groups 0-2, not the hidden collision group 3) are
read from the compiled model once; per sample, the body poses come from MuJoCo's forward
kinematics of the recorded joints, finger openings, tool pose and button travel (no
physics), as :func:`tooluse.sim.render.set_replay_state` does for videos.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from tooluse._schema import ARMS
from tooluse.frames import FloatArray, Pose
from tooluse.sim.robot import finger_positions
from tooluse.sim.scene import TOOL_PREFIX, Scene

#: Geom groups drawn (MuJoCo's visual groups; collision geoms are in group 3).
VISUAL_GROUPS = (0, 1, 2)


@dataclass(frozen=True)
class Geom:
    """One visual geom in its body's frame."""

    name: str
    kind: str  #: "mesh", "box", "cylinder", "capsule", "sphere", "ellipsoid"
    body_from_geom: Pose
    size: FloatArray  #: MuJoCo's size (3,)
    rgba: FloatArray  #: (4,) 0..1
    vertices: FloatArray | None = None  #: (V, 3) for meshes, geom frame
    faces: np.ndarray | None = None  #: (F, 3) int for meshes
    normals: FloatArray | None = None  #: (V, 3)


_KINDS = {
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
}


def _xyzw(wxyz: FloatArray) -> FloatArray:
    return np.asarray([wxyz[1], wxyz[2], wxyz[3], wxyz[0]], dtype=np.float64)


def _vertex_normals(vertices: FloatArray, faces: np.ndarray) -> FloatArray:
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    out = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(out, faces[:, k], n)
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return np.asarray(out / np.where(length > 0, length, 1.0))


def body_category(name: str) -> str:
    """``"tool"`` for the tool's bodies, ``"fixture"`` for table/workpiece, else ``"robot"``."""
    if name.startswith(TOOL_PREFIX):
        return "tool"
    if name in ("world", "table") or name.startswith("workpiece"):
        return "fixture"
    return "robot"


def visual_geoms(model: mujoco.MjModel) -> dict[str, list[Geom]]:
    """Body name -> its visual geoms (bodies without any are left out)."""
    out: dict[str, list[Geom]] = {}
    for g in range(model.ngeom):
        kind = _KINDS.get(int(model.geom_type[g]))
        if kind is None or int(model.geom_group[g]) not in VISUAL_GROUPS:
            continue  # planes and the hidden collision geoms
        matid = int(model.geom_matid[g])
        rgba = np.array(model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[g], dtype=float)
        if rgba[3] <= 0.0:
            continue
        body = model.body(int(model.geom_bodyid[g])).name
        name = model.geom(g).name or f"geom{g}"
        pose = Pose(model.geom_pos[g].copy(), _xyzw(model.geom_quat[g]))
        verts = faces = normals = None
        if kind == "mesh":
            m = int(model.geom_dataid[g])
            v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
            f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
            verts = np.asarray(model.mesh_vert[v0:v0 + nv], dtype=np.float64)
            faces = np.asarray(model.mesh_face[f0:f0 + nf], dtype=np.int64)
            normals = _vertex_normals(verts, faces)
        out.setdefault(body, []).append(
            Geom(name, kind, pose, model.geom_size[g].copy(), rgba, verts, faces, normals)
        )
    return out


@dataclass(frozen=True)
class BodyTrack:
    """World poses of every body with visual geoms, per sample."""

    names: tuple[str, ...]
    positions: FloatArray  #: (T, B, 3)
    quaternions: FloatArray  #: (T, B, 4) xyzw

    def index(self, name: str) -> int:
        return self.names.index(name)


def pose_bodies(
    scene: Scene,
    n: int,
    *,
    joints: Mapping[str, FloatArray] | None = None,
    openings: Mapping[str, FloatArray] | None = None,
    world_from_tool: tuple[FloatArray, FloatArray] | None = None,
    button_travel: FloatArray | None = None,
    bodies: tuple[str, ...] = (),
) -> BodyTrack:
    """Forward kinematics of ``n`` samples; arrays given are indexed per sample.

    ``joints``: arm -> (n, 7) rad; ``openings``: arm -> (n,) 0..1; ``world_from_tool``:
    positions (n, 3) and xyzw quaternions (n, 4) of the tool body; ``button_travel`` (n,)
    m. What is not given stays at the scene's settled start. The scene is reset after.
    """
    model, data, names = scene.model, scene.data, scene.names
    ids = [model.body(b).id for b in bodies]
    pos = np.empty((n, len(ids), 3))
    quat = np.empty((n, len(ids), 4))
    scene.reset()
    try:
        for i in range(n):
            for arm in ARMS:
                if joints is not None and arm in joints:
                    data.qpos[names.arm_qpos[arm]] = joints[arm][i]
                if openings is not None and arm in openings:
                    data.qpos[names.finger_qpos[arm]] = finger_positions(float(openings[arm][i]))
            if world_from_tool is not None and names.tool_qpos >= 0:
                p, q = world_from_tool[0][i], world_from_tool[1][i]
                data.qpos[names.tool_qpos:names.tool_qpos + 3] = p
                data.qpos[names.tool_qpos + 3:names.tool_qpos + 7] = [q[3], q[0], q[1], q[2]]
            if button_travel is not None and names.button_qpos >= 0:
                data.qpos[names.button_qpos] = button_travel[i]
            mujoco.mj_kinematics(model, data)
            pos[i] = data.xpos[ids]
            quat[i] = np.roll(data.xquat[ids], -1, axis=1)
    finally:
        scene.reset()
    return BodyTrack(tuple(bodies), pos, quat)


def camera_pose(scene: Scene, camera: str) -> tuple[Pose, float]:
    """World pose of ``camera`` (MuJoCo's: x right, y up, looking along -z) and its fovy (deg)."""
    cid = scene.model.camera(camera).id
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, scene.data.cam_xmat[cid])
    return Pose(scene.data.cam_xpos[cid].copy(), _xyzw(quat)), float(scene.model.cam_fovy[cid])


__all__ = ["BodyTrack", "Geom", "body_category", "camera_pose", "pose_bodies", "visual_geoms"]
