"""Pinhole cameras from MuJoCo: intrinsics from ``fovy``, extrinsics in OpenCV's convention.

MuJoCo renders a perspective camera from its vertical field of view ``fovy`` (degrees) and
the image size, with square pixels and the optical axis through the image centre, so

    fy = fx = (height / 2) / tan(fovy / 2),   cx = (width - 1) / 2,   cy = (height - 1) / 2

in OpenCV's pixel coordinates (pixel ``(u, v)`` has its centre at integer ``u, v``, so the
centre of a ``width``-pixel row is at ``(width - 1) / 2``).

A MuJoCo camera looks along its ``-z`` axis with ``+y`` up in the image; OpenCV's optical
frame has ``x`` right, ``y`` down and ``z`` forward. The two differ by a half turn about
``x``: ``mujoco_camera_from_opencv_camera = diag(1, -1, -1)``. :class:`CameraModel` keeps
``world_from_camera`` in the OpenCV convention, the one ``solvePnP`` answers in.

MuJoCo is imported only inside the functions that need it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from tooluse.errors import ValidationError
from tooluse.frames import FloatArray, Pose, check_shape

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

#: Rotation taking OpenCV optical-frame coordinates into MuJoCo camera-frame coordinates.
MUJOCO_CAMERA_FROM_OPENCV_CAMERA: FloatArray = np.diag([1.0, -1.0, -1.0])
MUJOCO_CAMERA_FROM_OPENCV_CAMERA.setflags(write=False)

#: Image size used when the MuJoCo camera does not set ``resolution`` (width, height).
DEFAULT_RESOLUTION: tuple[int, int] = (1280, 960)


def intrinsics_from_fovy(width: int, height: int, fovy_deg: float) -> FloatArray:
    """The 3x3 intrinsic matrix of a MuJoCo camera of vertical field of view ``fovy_deg``."""
    _check_size(width, height)
    if not (0.0 < float(fovy_deg) < 180.0) or not math.isfinite(float(fovy_deg)):
        raise ValidationError(
            f"fovy must be in (0, 180) degrees, got {fovy_deg!r}; pass the camera's vertical "
            "field of view in degrees"
        )
    f = (height / 2.0) / math.tan(math.radians(float(fovy_deg)) / 2.0)
    return np.array(
        [[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]]
    )


def _check_size(width: int, height: int) -> None:
    for name, value in (("width", width), ("height", height)):
        if int(value) != value or int(value) < 2:
            raise ValidationError(f"image {name} must be an integer >= 2, got {value!r}")


@dataclass(frozen=True)
class CameraModel:
    """A distortion-free pinhole camera: intrinsics in pixels and its pose in the world.

    ``world_from_camera`` is the pose of the OpenCV optical frame (x right, y down,
    z forward) in the world (robot base) frame.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    world_from_camera: Pose
    name: str = ""

    def __post_init__(self) -> None:
        _check_size(self.width, self.height)
        for field in ("fx", "fy"):
            value = float(getattr(self, field))
            if not (value > 0.0 and math.isfinite(value)):
                raise ValidationError(f"CameraModel.{field} must be > 0 pixels, got {value!r}")
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    @classmethod
    def from_fovy(
        cls, width: int, height: int, fovy_deg: float, world_from_camera: Pose, name: str = ""
    ) -> CameraModel:
        k = intrinsics_from_fovy(width, height, fovy_deg)
        return cls(width, height, k[0, 0], k[1, 1], k[0, 2], k[1, 2], world_from_camera, name)

    @property
    def matrix(self) -> FloatArray:
        """The 3x3 intrinsic matrix ``K``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def distortion(self) -> FloatArray:
        """Lens distortion coefficients (MuJoCo renders none)."""
        return np.zeros(5)

    def to_camera(self, points_world: ArrayLike) -> FloatArray:
        """World points ``(N, 3)`` in the OpenCV optical frame of this camera."""
        pts = np.atleast_2d(check_shape("points", np.atleast_2d(points_world), (None, 3)))
        return self.world_from_camera.inverse().apply(pts)

    def project(self, points_world: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Pixel coordinates ``(N, 2)`` and depths ``(N,)`` (m, along the optical axis).

        Points with depth <= 0 are behind the camera; their pixels are NaN.
        """
        cam = self.to_camera(points_world)
        depth = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx * cam[:, 0] / depth + self.cx
            v = self.fy * cam[:, 1] / depth + self.cy
        pixels = np.stack([u, v], axis=1)
        pixels[depth <= 0.0] = np.nan
        return pixels, depth


def camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    """The index of ``camera`` (name or index) in ``model``, or a clear error."""
    import mujoco

    if isinstance(camera, str):
        index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if index < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ValidationError(
                f"the model has no camera named {camera!r}; cameras: {names or 'none'}; "
                "add the camera to the scene or pass one of these names"
            )
        return int(index)
    index = int(camera)
    if not 0 <= index < model.ncam:
        raise ValidationError(
            f"camera index {camera} is out of range: the model has {model.ncam} cameras"
        )
    return index


def camera_resolution(model: mujoco.MjModel, camera: str | int) -> tuple[int, int]:
    """The camera's ``resolution`` (width, height) if the model sets one, else the default."""
    cid = camera_id(model, camera)
    width, height = (int(v) for v in model.cam_resolution[cid])
    if width > 1 and height > 1:
        return width, height
    return DEFAULT_RESOLUTION


def camera_from_mujoco(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: str | int,
    width: int | None = None,
    height: int | None = None,
) -> CameraModel:
    """The :class:`CameraModel` of a MuJoCo camera for the current state of ``data``.

    ``data`` must be up to date (after ``mj_forward`` or ``mj_kinematics`` +
    ``mj_camlight``), the same state the renderer draws. ``width``/``height`` default to
    the camera's ``resolution`` or :data:`DEFAULT_RESOLUTION`.
    """
    cid = camera_id(model, camera)
    if width is None or height is None:
        default_w, default_h = camera_resolution(model, cid)
        width = default_w if width is None else width
        height = default_h if height is None else height
    name = model.camera(cid).name
    if np.any(np.asarray(model.cam_sensorsize[cid]) > 0.0):
        raise ValidationError(
            f"camera {name!r} sets sensorsize/focal intrinsics; only fovy cameras are "
            "supported: give the camera a fovy instead"
        )
    if int(np.asarray(model.cam_projection)[cid]) != 0:
        raise ValidationError(
            f"camera {name!r} is orthographic; marker pose estimation needs a perspective camera"
        )
    world_from_mjcam = np.asarray(data.cam_xmat[cid], dtype=np.float64).reshape(3, 3)
    matrix = np.eye(4)
    matrix[:3, :3] = world_from_mjcam @ MUJOCO_CAMERA_FROM_OPENCV_CAMERA
    matrix[:3, 3] = data.cam_xpos[cid]
    return CameraModel.from_fovy(
        int(width), int(height), float(model.cam_fovy[cid]), Pose.from_matrix(matrix), name
    )


class CameraRenderer:
    """Render one MuJoCo camera to RGB images; a context manager that frees its GL context.

    The model's offscreen buffer is enlarged if it is smaller than the asked size (a visual
    setting only: it does not change the physics).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: str | int,
        width: int | None = None,
        height: int | None = None,
    ) -> None:
        import mujoco

        self.model = model
        self.camera = camera_id(model, camera)
        default_w, default_h = camera_resolution(model, self.camera)
        self.width = int(default_w if width is None else width)
        self.height = int(default_h if height is None else height)
        _check_size(self.width, self.height)
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), self.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), self.height)
        self._renderer: Any = mujoco.Renderer(model, height=self.height, width=self.width)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """An ``(height, width, 3)`` uint8 RGB image of the camera's view, top row first."""
        if self._renderer is None:
            raise ValidationError("this CameraRenderer is closed; create a new one")
        self._renderer.update_scene(data, camera=self.camera)
        return np.array(self._renderer.render(), copy=True)

    def camera_model(self, data: mujoco.MjData) -> CameraModel:
        """The :class:`CameraModel` matching the images this renderer draws."""
        return camera_from_mujoco(self.model, data, self.camera, self.width, self.height)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_camera(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: str | int,
    width: int | None = None,
    height: int | None = None,
) -> tuple[np.ndarray, CameraModel]:
    """Render ``camera`` once; return the RGB image and its :class:`CameraModel`."""
    with CameraRenderer(model, camera, width, height) as renderer:
        return renderer.render(data), renderer.camera_model(data)


__all__ = [
    "DEFAULT_RESOLUTION",
    "MUJOCO_CAMERA_FROM_OPENCV_CAMERA",
    "CameraModel",
    "CameraRenderer",
    "camera_from_mujoco",
    "camera_id",
    "camera_resolution",
    "intrinsics_from_fovy",
    "render_camera",
]
