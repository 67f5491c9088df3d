"""Camera model: intrinsics from fovy, MuJoCo -> OpenCV extrinsics, against MuJoCo's render."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.perception.camera import (
    MUJOCO_CAMERA_FROM_OPENCV_CAMERA,
    CameraModel,
    camera_from_mujoco,
    intrinsics_from_fovy,
    render_camera,
)
from tooluse.perception.testscene import look_at_quaternion_wxyz


def test_intrinsics_from_fovy_formula() -> None:
    k = intrinsics_from_fovy(640, 480, 45.0)
    f = 240.0 / math.tan(math.radians(22.5))
    np.testing.assert_allclose(k, [[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]])


@pytest.mark.parametrize("fovy", [0.0, 180.0, -5.0, float("nan")])
def test_intrinsics_reject_bad_fovy(fovy: float) -> None:
    with pytest.raises(ValidationError, match="fovy"):
        intrinsics_from_fovy(640, 480, fovy)


def test_mujoco_to_opencv_axes() -> None:
    # OpenCV looks along +z, MuJoCo along -z; y flips (down vs up); x stays right.
    r = MUJOCO_CAMERA_FROM_OPENCV_CAMERA
    np.testing.assert_allclose(r @ [0, 0, 1], [0, 0, -1])
    np.testing.assert_allclose(r @ [0, 1, 0], [0, -1, 0])
    np.testing.assert_allclose(r @ [1, 0, 0], [1, 0, 0])


quaternions = st.tuples(*[st.floats(-1, 1) for _ in range(4)]).filter(
    lambda q: np.linalg.norm(q) > 0.1
)


@given(
    q=quaternions,
    t=st.tuples(*[st.floats(-2, 2) for _ in range(3)]),
    u=st.floats(0, 639),
    v=st.floats(0, 479),
    depth=st.floats(0.05, 10.0),
    fovy=st.floats(10.0, 120.0),
)
def test_project_inverts_back_projection(
    q: tuple[float, ...], t: tuple[float, ...], u: float, v: float, depth: float, fovy: float
) -> None:
    quat = np.asarray(q) / np.linalg.norm(q)
    cam = CameraModel.from_fovy(640, 480, fovy, Pose(np.asarray(t), quat))
    ray = np.linalg.solve(cam.matrix, [u, v, 1.0]) * depth  # camera frame, z = depth
    world = cam.world_from_camera.apply(ray)
    pixels, depths = cam.project(world)
    np.testing.assert_allclose(pixels[0], [u, v], atol=1e-6)
    np.testing.assert_allclose(depths[0], depth, rtol=1e-9)


def test_points_behind_camera_have_nan_pixels() -> None:
    cam = CameraModel.from_fovy(64, 48, 45.0, Pose.identity())
    pixels, depth = cam.project([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    assert depth[0] < 0 and np.all(np.isnan(pixels[0]))
    np.testing.assert_allclose(pixels[1], [31.5, 23.5])


def _dot_scene(eye: np.ndarray, target: np.ndarray, points: np.ndarray) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.visual.headlight.ambient = [0, 0, 0]
    spec.visual.headlight.diffuse = [0, 0, 0]
    spec.visual.headlight.specular = [0, 0, 0]
    for p in points:
        g = spec.worldbody.add_geom()
        g.type = mujoco.mjtGeom.mjGEOM_SPHERE
        g.size = [0.004, 0, 0]
        g.pos = p.tolist()
        g.rgba = [1, 1, 1, 1]
        mat = spec.add_material()
        mat.name = f"glow{len(spec.materials)}"
        mat.emission = 1.0
        g.material = mat.name
    cam = spec.worldbody.add_camera()
    cam.name = "cam"
    cam.pos = eye.tolist()
    cam.quat = look_at_quaternion_wxyz(eye, target).tolist()
    cam.fovy = 50.0
    return spec.compile()


def test_projection_matches_mujoco_render() -> None:
    """Centroids of small glowing spheres in MuJoCo's own render land where we project them."""
    eye = np.array([0.1, -0.2, 0.6])
    target = np.array([0.6, 0.1, -0.1])
    rng = np.random.default_rng(3)
    direction = (target - eye) / np.linalg.norm(target - eye)
    points = []
    while len(points) < 3:  # well separated points in view
        p = target + rng.uniform(-0.15, 0.15, 3)
        if all(np.linalg.norm(p - o) > 0.08 for o in points):
            points.append(p)
    model = _dot_scene(eye, target, np.array(points))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    image, cam = render_camera(model, data, "cam", 640, 480)
    expected, depth = cam.project(np.array(points))
    assert np.all(depth > 0)
    grey = image.astype(float).mean(axis=2)
    vv, uu = np.mgrid[0:480, 0:640]
    for p, e in zip(points, expected, strict=True):
        window = (np.abs(uu - e[0]) < 12) & (np.abs(vv - e[1]) < 12)
        w = grey * window
        assert w.sum() > 0, f"no sphere pixels near {e} for point {p}"
        centroid = np.array([(w * uu).sum(), (w * vv).sum()]) / w.sum()
        np.testing.assert_allclose(centroid, e, atol=0.25)
    # and the camera pose: MuJoCo's -z axis is OpenCV's +z, towards the target
    optical_axis = cam.world_from_camera.rotation.apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(optical_axis, direction, atol=1e-9)


def test_camera_from_mujoco_errors() -> None:
    spec = mujoco.MjSpec()
    cam = spec.worldbody.add_camera()
    cam.name = "sensor_cam"
    cam.sensor_size = [0.01, 0.008]
    cam.focal_length = [0.01, 0.01]
    cam.resolution = [640, 480]
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with pytest.raises(ValidationError, match="no camera named 'head_camera'"):
        camera_from_mujoco(model, data, "head_camera")
    with pytest.raises(ValidationError, match="only fovy cameras"):
        camera_from_mujoco(model, data, "sensor_cam")


def test_camera_resolution_from_model() -> None:
    spec = mujoco.MjSpec()
    cam = spec.worldbody.add_camera()
    cam.name = "c"
    cam.resolution = [320, 200]
    cam.quat = list(np.roll(Rotation.from_euler("x", 0.3).as_quat(), 1))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = camera_from_mujoco(model, data, "c")
    assert (camera.width, camera.height) == (320, 200)
    # world_from_camera = world_from_mjcam @ diag(1, -1, -1)
    expected = Rotation.from_euler("x", 0.3).as_matrix() @ MUJOCO_CAMERA_FROM_OPENCV_CAMERA
    np.testing.assert_allclose(camera.world_from_camera.rotation.as_matrix(), expected, atol=1e-9)
