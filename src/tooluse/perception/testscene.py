"""A small stand-alone MuJoCo scene for perception: a table, a marker plane and a camera.

It stands in for the Baxter scene in tests and benchmarks: the marker plane sits on a
mocap body, so :meth:`MarkerScene.set_action_point` moves it without recompiling. The
default camera looks at the workspace from about where Baxter's head camera is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tooluse.frames import FloatArray, Pose
from tooluse.perception.aruco import (
    DEFAULT_DICTIONARY,
    DEFAULT_MARKER_ID,
    DEFAULT_MARKER_SIZE,
    MarkerTexture,
    add_marker_texture,
)

#: Default camera position (m, base frame), the point it looks at and its fovy (deg): as
#: the Baxter scene's head camera (tooluse.sim.scene), without the robot in the way.
DEFAULT_CAMERA_POSITION: tuple[float, float, float] = (0.20, 0.0, 0.96)
DEFAULT_CAMERA_TARGET: tuple[float, float, float] = (0.75, 0.0, -0.18)
DEFAULT_CAMERA_FOVY = 45.0
#: Height of the table top in the base frame (m); put markers 1 mm above it.
TABLE_TOP_Z = -0.18

MARKER_BODY = "workpiece"
MARKER_GEOM = "workpiece/marker"
CAMERA_NAME = "head_camera"


def look_at_quaternion_wxyz(position: ArrayLike, target: ArrayLike) -> FloatArray:
    """MuJoCo (wxyz) orientation of a camera at ``position`` looking at ``target``, z up."""
    from scipy.spatial.transform import Rotation

    pos = np.asarray(position, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - pos
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    # MuJoCo camera axes in the world: x right, y up, z backwards.
    matrix = np.stack([right, up, -forward], axis=1)
    x, y, z, w = Rotation.from_matrix(matrix).as_quat()
    return np.array([w, x, y, z])


@dataclass
class MarkerScene:
    """The compiled scene: ``model``, ``data`` and what was put on the marker plane."""

    model: Any
    data: Any
    marker: MarkerTexture | None
    camera: str = CAMERA_NAME

    def set_action_point(self, pose: Pose) -> None:
        """Move the marker plane (the action point P) to ``pose`` and update the state."""
        import mujoco

        mocap = int(self.model.body_mocapid[self.model.body(MARKER_BODY).id])
        self.data.mocap_pos[mocap] = pose.position
        x, y, z, w = pose.quaternion
        self.data.mocap_quat[mocap] = [w, x, y, z]
        mujoco.mj_forward(self.model, self.data)


def marker_test_scene(
    action_point: Pose,
    *,
    marker_id: int | None = DEFAULT_MARKER_ID,
    marker_size: float = DEFAULT_MARKER_SIZE,
    dictionary: str = DEFAULT_DICTIONARY,
    camera_position: ArrayLike = DEFAULT_CAMERA_POSITION,
    camera_target: ArrayLike = DEFAULT_CAMERA_TARGET,
    fovy: float = DEFAULT_CAMERA_FOVY,
    resolution: tuple[int, int] | None = None,
    extra_markers: tuple[tuple[int, Pose], ...] = (),
) -> MarkerScene:
    """Build the test scene with the marker plane at ``action_point``.

    ``marker_id=None`` leaves the plane blank (no marker). ``extra_markers`` adds more
    static marker planes ``(id, pose)`` of the same size (to test ambiguity).
    ``resolution`` (width, height) is written into the camera's ``resolution``.
    """
    import mujoco

    spec = mujoco.MjSpec()
    spec.modelname = "perception_test"
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    world = spec.worldbody
    world.add_light(pos=[0.4, 0.0, 1.5], dir=[0.2, 0.0, -1.0], diffuse=[0.6, 0.6, 0.6])
    table = world.add_geom()
    table.name = "table"
    table.type = mujoco.mjtGeom.mjGEOM_BOX
    table.size = [0.45, 0.6, 0.02]
    table.pos = [0.75, -0.1, TABLE_TOP_Z - 0.02]
    table.rgba = [0.55, 0.42, 0.3, 1.0]

    body = world.add_body()
    body.name = MARKER_BODY
    body.mocap = True
    body.pos = action_point.position.tolist()
    x, y, z, w = action_point.quaternion
    body.quat = [w, x, y, z]
    geom = body.add_geom()
    geom.name = MARKER_GEOM
    geom.type = mujoco.mjtGeom.mjGEOM_PLANE
    geom.size = [0.05, 0.05, 0.01]
    geom.rgba = [0.9, 0.9, 0.9, 1.0]
    geom.contype = 0
    geom.conaffinity = 0

    marker = None
    if marker_id is not None:
        marker = add_marker_texture(
            spec, MARKER_GEOM, marker_id=marker_id, marker_size=marker_size, dictionary=dictionary
        )
    for k, (extra_id, pose) in enumerate(extra_markers):
        g = world.add_geom()
        g.name = f"extra_marker_{k}"
        g.type = mujoco.mjtGeom.mjGEOM_PLANE
        g.size = [0.05, 0.05, 0.01]
        g.pos = pose.position.tolist()
        ex, ey, ez, ew = pose.quaternion
        g.quat = [ew, ex, ey, ez]
        g.contype = 0
        g.conaffinity = 0
        add_marker_texture(
            spec, g.name, marker_id=extra_id, marker_size=marker_size, dictionary=dictionary
        )

    cam = world.add_camera()
    cam.name = CAMERA_NAME
    cam.pos = np.asarray(camera_position, dtype=np.float64).tolist()
    cam.quat = look_at_quaternion_wxyz(camera_position, camera_target).tolist()
    cam.fovy = float(fovy)
    if resolution is not None:
        cam.resolution = [int(resolution[0]), int(resolution[1])]
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return MarkerScene(model=model, data=data, marker=marker)


__all__ = [
    "CAMERA_NAME",
    "DEFAULT_CAMERA_FOVY",
    "DEFAULT_CAMERA_POSITION",
    "DEFAULT_CAMERA_TARGET",
    "MARKER_BODY",
    "MARKER_GEOM",
    "TABLE_TOP_Z",
    "MarkerScene",
    "look_at_quaternion_wxyz",
    "marker_test_scene",
]
