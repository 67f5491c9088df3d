"""ArUco marker texture, detection and pose estimation on rendered scenes."""

from __future__ import annotations

import math
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.errors import MissingDependencyError, PerceptionError, ValidationError
from tooluse.frames import Pose, yaw_pose
from tooluse.perception import aruco
from tooluse.perception.aruco import (
    AmbiguousMarkerError,
    MarkerBehindCameraError,
    MarkerNotFoundError,
    add_marker_texture,
    detect_action_point,
    draw_detection,
    marker_image,
    marker_object_points,
    marker_plane_side,
    refine_corners_by_edges,
)
from tooluse.perception.camera import CameraModel, render_camera
from tooluse.perception.testscene import TABLE_TOP_Z, marker_test_scene

SIZE = 0.07
Z = TABLE_TOP_Z + 0.001


def _render(scene, width: int = 1280, height: int = 960):  # type: ignore[no-untyped-def]
    return render_camera(scene.model, scene.data, "head_camera", width, height)


def test_marker_image_layout() -> None:
    img = marker_image(7, pixels_per_module=10, quiet_zone_modules=1)
    assert img.shape == (80, 80) and img.dtype == np.uint8
    assert np.all(img[:10] == 255) and np.all(img[:, -10:] == 255)  # quiet zone
    assert np.all(img[10:20, 10:70] == 0)  # black border module
    assert marker_plane_side(0.06) == pytest.approx(0.08)


def test_marker_image_rejects_bad_ids_and_dictionaries() -> None:
    with pytest.raises(ValidationError, match=r"\[0, 49\]"):
        marker_image(50)
    with pytest.raises(ValidationError, match="unknown ArUco dictionary 'DICT_5X5'"):
        marker_image(0, dictionary="DICT_5X5")


@pytest.mark.parametrize(
    "pose",
    [
        yaw_pose([0.70, -0.15, Z], math.radians(20.0)),
        yaw_pose([0.58, -0.40, Z], math.radians(-30.0)),
        Pose.from_xyz_rpy([0.80, 0.02, Z + 0.05], [0.15, -0.1, 2.5]),
    ],
    ids=["centre", "near-right", "tilted-far"],
)
def test_detection_recovers_the_rendered_pose(pose: Pose) -> None:
    scene = marker_test_scene(pose, marker_id=0, marker_size=SIZE)
    image, cam = _render(scene)
    found = detect_action_point(image, cam, 0, SIZE)
    dp, da = found.pose.distance_to(pose)
    assert dp < 1.5e-3 and math.degrees(da) < 0.5, (dp, math.degrees(da))
    assert found.reprojection_error < 0.2
    projected, _ = cam.project(pose.apply(marker_object_points(SIZE)))
    np.testing.assert_allclose(found.corners, projected, atol=0.15)


def test_edge_refinement_removes_the_range_bias() -> None:
    """Without it, corners sit inside the rounded corners and the range comes out long."""
    pose = yaw_pose([0.75, -0.10, Z], 0.3)
    scene = marker_test_scene(pose, marker_size=SIZE)
    image, cam = _render(scene, 640, 480)
    refined = detect_action_point(image, cam, 0, SIZE)
    raw = detect_action_point(image, cam, 0, SIZE, refine_edges=False)
    err_refined = refined.pose.distance_to(pose)[0]
    err_raw = raw.pose.distance_to(pose)[0]
    assert err_refined < 0.5 * err_raw, (err_refined, err_raw)


def test_blank_marker_plane_raises_not_found() -> None:
    scene = marker_test_scene(yaw_pose([0.7, -0.15, Z]), marker_id=None)
    image, cam = _render(scene, 640, 480)
    with pytest.raises(MarkerNotFoundError, match="no marker was seen"):
        detect_action_point(image, cam, 0, SIZE)


def test_wrong_marker_id_raises_not_found_naming_what_was_seen() -> None:
    scene = marker_test_scene(yaw_pose([0.7, -0.15, Z]), marker_id=3)
    image, cam = _render(scene, 640, 480)
    with pytest.raises(MarkerNotFoundError, match=r"id 0 .*ids \[3\]"):
        detect_action_point(image, cam, 0, SIZE)
    assert detect_action_point(image, cam, 3, SIZE).marker_id == 3


def test_two_markers_of_the_same_id_are_ambiguous() -> None:
    scene = marker_test_scene(
        yaw_pose([0.7, -0.15, Z]), marker_id=5, extra_markers=((5, yaw_pose([0.7, 0.05, Z])),)
    )
    image, cam = _render(scene, 640, 480)
    with pytest.raises(AmbiguousMarkerError, match="2 ArUco markers with id 5"):
        detect_action_point(image, cam, 5, SIZE)


def test_pose_behind_the_camera_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = marker_test_scene(yaw_pose([0.7, -0.15, Z]))
    image, cam = _render(scene, 640, 480)
    cv2 = aruco._cv2()

    def flipped(*args, **kwargs):  # type: ignore[no-untyped-def]
        n, rvecs, tvecs, errs = real(*args, **kwargs)
        return n, rvecs, tuple(-np.asarray(t) for t in tvecs), errs

    real = cv2.solvePnPGeneric
    monkeypatch.setattr(cv2, "solvePnPGeneric", flipped)
    with pytest.raises(MarkerBehindCameraError, match="behind camera"):
        detect_action_point(image, cam, 0, SIZE)


def test_image_and_camera_must_match() -> None:
    cam = CameraModel.from_fovy(640, 480, 45.0, Pose.identity(), "c")
    with pytest.raises(ValidationError, match="320x240 pixels but camera 'c' is 640x480"):
        detect_action_point(np.zeros((240, 320, 3), np.uint8), cam)
    with pytest.raises(ValidationError, match="shape"):
        detect_action_point(np.zeros((480, 640, 2), np.uint8), cam)


def test_missing_opencv_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "cv2", None)
    cam = CameraModel.from_fovy(64, 48, 45.0, Pose.identity())
    with pytest.raises(MissingDependencyError, match=r"pip install 'tooluse\[perception\]'"):
        detect_action_point(np.zeros((48, 64), np.uint8), cam)
    assert issubclass(MarkerNotFoundError, PerceptionError)


def test_add_marker_texture_replaces_and_validates() -> None:
    spec = mujoco.MjSpec()
    g = spec.worldbody.add_geom()
    g.name = "m"
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = [0.01, 0.01, 0.001]
    first = add_marker_texture(spec, "m", marker_id=1, marker_size=0.06)
    second = add_marker_texture(spec, "m", marker_id=2, marker_size=0.09)
    assert first.texture == second.texture and len(spec.textures) == 1
    assert len(spec.materials) == 1
    assert spec.geom("m").size[0] == pytest.approx(marker_plane_side(0.09) / 2)
    spec.compile()
    with pytest.raises(ValidationError, match="no geom named 'nope'"):
        add_marker_texture(spec, "nope")
    s = spec.worldbody.add_geom()
    s.name = "ball"
    s.type = mujoco.mjtGeom.mjGEOM_SPHERE
    with pytest.raises(ValidationError, match="plane or box"):
        add_marker_texture(spec, "ball")


def test_draw_detection_marks_the_image() -> None:
    pose = yaw_pose([0.7, -0.15, Z], 0.4)
    scene = marker_test_scene(pose)
    image, cam = _render(scene, 640, 480)
    found = detect_action_point(image, cam, 0, SIZE)
    drawn = draw_detection(image, cam, found, truth=pose)
    assert drawn.shape == image.shape and drawn.dtype == np.uint8
    centre = found.corners.mean(axis=0).astype(int)
    patch = (slice(centre[1] - 40, centre[1] + 40), slice(centre[0] - 40, centre[0] + 40))
    assert np.any(drawn[patch] != image[patch])
    # the x axis is drawn red: some strongly red pixels near the marker
    red = (drawn[patch][..., 0] > 200) & (drawn[patch][..., 1] < 60) & (drawn[patch][..., 2] < 60)
    assert red.sum() > 20


def _square_image(corners: np.ndarray, size: int = 96) -> np.ndarray:
    """A white image with a black convex quadrilateral, edges antialiased over one pixel.

    Coverage of each pixel is ``clip(0.5 - d, 0, 1)`` with ``d`` the signed distance of its
    centre from the quadrilateral (max over the four edge lines): a symmetric ramp across
    every edge, as a box filter gives for axis-aligned edges; then a Gaussian blur.
    """
    from scipy.ndimage import gaussian_filter

    vv, uu = np.mgrid[0:size, 0:size].astype(float)
    centre = corners.mean(axis=0)
    d = np.full((size, size), -np.inf)
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        n = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        if np.dot(n, centre - a) > 0:
            n = -n  # outwards
        d = np.maximum(d, (uu - a[0]) * n[0] + (vv - a[1]) * n[1])
    coverage = gaussian_filter(np.clip(0.5 - d, 0.0, 1.0), 0.8)  # a lens-like blur
    return 230.0 - 200.0 * coverage


@settings(max_examples=25)
@given(
    cx=st.floats(40, 56),
    cy=st.floats(40, 56),
    half=st.floats(14, 24),
    angle=st.floats(-math.pi, math.pi),
    skew=st.floats(-0.15, 0.15),
    jitter=st.tuples(*[st.floats(-0.6, 0.6) for _ in range(8)]),
)
def test_edge_refinement_finds_true_corners(
    cx: float, cy: float, half: float, angle: float, skew: float, jitter: tuple[float, ...]
) -> None:
    """Corners of an antialiased quadrilateral, from starting guesses off by up to 0.6 px."""
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float) * half
    square[:, 0] += skew * square[:, 1]  # a perspective-like shear
    c, s = math.cos(angle), math.sin(angle)
    corners = square @ np.array([[c, s], [-s, c]]) + [cx, cy]
    image = _square_image(corners)
    guess = corners + np.asarray(jitter).reshape(4, 2)
    refined = refine_corners_by_edges(image, guess)
    # ~0.08 px is the worst seen for this image model (bilinear sampling of diagonal
    # ramps); the corner detectors it replaces are 0.3-0.5 px off on rendered markers.
    np.testing.assert_allclose(refined, corners, atol=0.12)
