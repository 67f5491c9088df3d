"""ArUco markers: make the marker texture, detect it, and turn its pose into the action point.

The marker frame
----------------
The marker frame is OpenCV's ArUco frame, which is also the scene's action-point frame:
origin at the centre of the black square, ``x`` towards the marker image's right edge,
``y`` towards its top edge (both in the marker plane) and ``z`` out of the printed face,
i.e. up out of the table when the marker lies face up. The texture made by
:func:`add_marker_texture` puts the image's top edge on the geom's ``+y`` side and its
right edge on ``+x``, so a marker plane whose pose is P has its marker frame equal to P.

``marker_size`` is always the side of the black square (the ArUco "marker length"), in
metres; the white quiet zone around it is extra.

OpenCV (``opencv-contrib-python``, the ``tooluse[perception]`` extra) is imported lazily:
without it, detection raises :class:`~tooluse.errors.MissingDependencyError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from tooluse.errors import MissingDependencyError, PerceptionError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.perception.camera import CameraModel

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

#: The ArUco dictionary used unless asked otherwise.
DEFAULT_DICTIONARY = "DICT_4X4_50"
#: The id of the workpiece marker unless asked otherwise.
DEFAULT_MARKER_ID = 0
#: Side of the black marker square (m); see docs/perception.md for why this size.
DEFAULT_MARKER_SIZE = 0.07
#: White quiet zone on each side of the black square, in marker modules (bits).
DEFAULT_QUIET_ZONE_MODULES = 1
#: Reflectance of the marker's white (multiplies the texture); see add_marker_texture.
DEFAULT_MARKER_ALBEDO = 0.6
#: Texture pixels per marker module (bit) in the generated texture.
DEFAULT_PIXELS_PER_MODULE = 32


class MarkerNotFoundError(PerceptionError):
    """No marker of the asked id is visible in the image."""


class AmbiguousMarkerError(PerceptionError):
    """More than one marker of the asked id is visible, so the action point is ambiguous."""


class MarkerBehindCameraError(PerceptionError):
    """The estimated marker pose lies behind the camera: the image or the camera is wrong."""


def _cv2() -> ModuleType:
    """Import OpenCV with the contrib ArUco module, or say how to install it."""
    try:
        import cv2
    except ImportError as exc:
        raise MissingDependencyError(
            "opencv-contrib-python", "perception", "ArUco marker detection"
        ) from exc
    if not hasattr(cv2, "aruco"):
        raise MissingDependencyError(
            "opencv-contrib-python", "perception", "ArUco marker detection (cv2.aruco)"
        )
    return cv2


def get_dictionary(dictionary: str = DEFAULT_DICTIONARY) -> Any:
    """The predefined OpenCV ArUco dictionary named ``dictionary`` (e.g. ``"DICT_4X4_50"``)."""
    cv2 = _cv2()
    code = getattr(cv2.aruco, dictionary, None) if dictionary.startswith("DICT_") else None
    if not isinstance(code, int):
        known = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
        raise ValidationError(
            f"unknown ArUco dictionary {dictionary!r}; use one of {', '.join(known)}"
        )
    return cv2.aruco.getPredefinedDictionary(code)


def _check_marker_id(marker_id: int, dictionary: str, aruco_dict: Any) -> int:
    count = int(aruco_dict.bytesList.shape[0])
    if int(marker_id) != marker_id or not 0 <= int(marker_id) < count:
        raise ValidationError(
            f"marker_id must be an integer in [0, {count - 1}] for {dictionary}, got {marker_id!r}"
        )
    return int(marker_id)


def _check_positive(name: str, value: float) -> float:
    v = float(value)
    if not (v > 0.0 and math.isfinite(v)):
        raise ValidationError(f"{name} must be a positive length in metres, got {value!r}")
    return v


def marker_image(
    marker_id: int = DEFAULT_MARKER_ID,
    *,
    dictionary: str = DEFAULT_DICTIONARY,
    pixels_per_module: int = DEFAULT_PIXELS_PER_MODULE,
    quiet_zone_modules: int = DEFAULT_QUIET_ZONE_MODULES,
) -> np.ndarray:
    """The marker as a square uint8 grey image, black square plus white quiet zone.

    The black square (data bits + one-module black border) is
    ``(bits + 2) * pixels_per_module`` pixels wide, with ``quiet_zone_modules`` white
    modules on each side.
    """
    cv2 = _cv2()
    aruco_dict = get_dictionary(dictionary)
    marker_id = _check_marker_id(marker_id, dictionary, aruco_dict)
    if int(pixels_per_module) < 1 or int(quiet_zone_modules) < 0:
        raise ValidationError(
            f"pixels_per_module must be >= 1 and quiet_zone_modules >= 0, got "
            f"{pixels_per_module!r} and {quiet_zone_modules!r}"
        )
    modules = int(aruco_dict.markerSize) + 2
    side = modules * int(pixels_per_module)
    square = cv2.aruco.generateImageMarker(aruco_dict, marker_id, side, borderBits=1)
    pad = int(quiet_zone_modules) * int(pixels_per_module)
    image = np.full((side + 2 * pad, side + 2 * pad), 255, dtype=np.uint8)
    image[pad : pad + side, pad : pad + side] = square
    return image


def marker_plane_side(
    marker_size: float,
    *,
    dictionary: str = DEFAULT_DICTIONARY,
    quiet_zone_modules: int = DEFAULT_QUIET_ZONE_MODULES,
) -> float:
    """The full side (m) of a marker plane whose black square is ``marker_size`` wide."""
    size = _check_positive("marker_size", marker_size)
    modules = int(get_dictionary(dictionary).markerSize) + 2
    return size * (modules + 2 * int(quiet_zone_modules)) / modules


@dataclass(frozen=True)
class MarkerTexture:
    """What :func:`add_marker_texture` put on the spec."""

    geom: str
    texture: str
    material: str
    marker_id: int
    marker_size: float
    plane_side: float
    dictionary: str


def add_marker_texture(
    spec: mujoco.MjSpec,
    geom: str,
    *,
    marker_id: int = DEFAULT_MARKER_ID,
    marker_size: float = DEFAULT_MARKER_SIZE,
    dictionary: str = DEFAULT_DICTIONARY,
    quiet_zone_modules: int = DEFAULT_QUIET_ZONE_MODULES,
    pixels_per_module: int = DEFAULT_PIXELS_PER_MODULE,
    resize: bool = True,
    prefix: str | None = None,
    albedo: float = DEFAULT_MARKER_ALBEDO,
) -> MarkerTexture:
    """Put (or replace) an ArUco marker texture on the plane or box geom ``geom`` of ``spec``.

    The texture covers the geom's ``+z`` face once (plane, or the top face of a box), its
    image top towards the geom's ``+y`` and its right edge towards ``+x``, so the marker
    frame is the geom frame (moved up by the half-thickness for a box). With
    ``resize=True`` the geom's half-sizes in x and y become half of
    :func:`marker_plane_side`, so the black square is exactly ``marker_size`` wide.
    The material is matte, grey ``albedo`` (the texture's white is multiplied by it):
    printed paper does not reflect all light, and a pure white texture under MuJoCo's
    default lights (head light plus scene lights) clips at 255, which shrinks the black
    square's rendered edges by ~0.2 px and biases the range by ~0.5 %. Calling it again
    with another id or size replaces texture and material.
    Recompile the spec afterwards (``spec.compile()`` or ``spec.recompile``).
    """
    import mujoco

    target = spec.geom(geom)
    if target is None:
        names = [g.name for g in spec.geoms if g.name]
        raise ValidationError(
            f"the spec has no geom named {geom!r}; named geoms: {names[:20] or 'none'}; "
            "pass the name of the workpiece's marker plane"
        )
    plane = mujoco.mjtGeom.mjGEOM_PLANE
    box = mujoco.mjtGeom.mjGEOM_BOX
    if target.type not in (plane, box):
        raise ValidationError(
            f"geom {geom!r} is of type {target.type}; the marker needs a plane or box geom"
        )
    size = _check_positive("marker_size", marker_size)
    albedo = float(albedo)
    if not 0.0 < albedo <= 1.0:
        raise ValidationError(f"albedo must be in (0, 1], got {albedo!r}")
    image = marker_image(
        marker_id,
        dictionary=dictionary,
        pixels_per_module=pixels_per_module,
        quiet_zone_modules=quiet_zone_modules,
    )
    rgb = np.ascontiguousarray(np.repeat(image[:, :, None], 3, axis=2))
    base = prefix if prefix is not None else f"{geom}/aruco"
    texture_name, material_name = f"{base}/texture", f"{base}/material"
    old_texture = spec.texture(texture_name)
    if old_texture is not None:
        spec.delete(old_texture)
    old_material = spec.material(material_name)
    if old_material is not None:
        spec.delete(old_material)
    texture = spec.add_texture()
    texture.name = texture_name
    texture.type = mujoco.mjtTexture.mjTEXTURE_2D
    texture.width = rgb.shape[1]
    texture.height = rgb.shape[0]
    texture.nchannel = 3
    texture.data = rgb.tobytes()
    material = spec.add_material()
    material.name = material_name
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = texture_name
    material.texrepeat = [1.0, 1.0]
    material.texuniform = False
    material.specular = 0.0
    material.shininess = 0.0
    material.reflectance = 0.0
    shade = [albedo, albedo, albedo, 1.0]
    material.rgba = shade
    target.material = material_name
    target.rgba = shade  # a geom rgba other than MuJoCo's default overrides the material's
    side = marker_plane_side(size, dictionary=dictionary, quiet_zone_modules=quiet_zone_modules)
    if resize:
        half = side / 2.0
        target.size = [half, half, float(target.size[2])]
    return MarkerTexture(
        geom=geom,
        texture=texture_name,
        material=material_name,
        marker_id=int(marker_id),
        marker_size=size,
        plane_side=side,
        dictionary=dictionary,
    )


def marker_object_points(marker_size: float) -> FloatArray:
    """The four corners of the black square in the marker frame, in ArUco's order.

    Top-left, top-right, bottom-right, bottom-left of the marker image:
    ``(-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0)``.
    """
    h = _check_positive("marker_size", marker_size) / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass(frozen=True)
class MarkerDetection:
    """One detected marker and the action point it gives.

    ``pose`` is the marker frame in the world (robot base) frame, i.e. the action point P;
    ``camera_from_marker`` the same pose in the camera's OpenCV optical frame;
    ``reprojection_error`` the RMS distance (pixels) between the detected corners and the
    corners reprojected from ``camera_from_marker``; ``corners`` the refined corners
    ``(4, 2)`` in ArUco's order; ``alternative_error`` the RMS error of the other IPPE
    solution (the planar flip), large when the pose is well determined.
    """

    pose: Pose
    camera_from_marker: Pose
    reprojection_error: float
    alternative_error: float
    corners: FloatArray
    marker_id: int
    marker_size: float


def _grey(image: ArrayLike, camera: CameraModel) -> FloatArray:
    """The image as float grey levels 0..255 (RGB weighted as in ITU-R BT.601)."""
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] in (3, 4):
        grey = arr[:, :, :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    elif arr.ndim == 2:
        grey = arr.astype(np.float64)
    else:
        raise ValidationError(
            f"image must have shape (H, W), (H, W, 3) or (H, W, 4), got {arr.shape}"
        )
    if arr.shape[:2] != (camera.height, camera.width):
        raise ValidationError(
            f"image is {arr.shape[1]}x{arr.shape[0]} pixels but camera {camera.name!r} is "
            f"{camera.width}x{camera.height}; pass the camera model the image was taken with"
        )
    if not np.all(np.isfinite(grey)):
        raise ValidationError("image has non-finite pixel values")
    if arr.dtype != np.uint8 and grey.max() <= 1.0:
        grey = grey * 255.0
    return np.clip(grey, 0.0, 255.0)


def refine_corners_by_edges(
    grey: ArrayLike, corners: ArrayLike, *, modules: int = 6, min_contrast: float = 20.0
) -> FloatArray:
    """Corners of the black square from straight lines fitted to its four sides.

    Corner detectors are biased at the blurred, rounded corner of a rendered (or imaged)
    square: ``cornerSubPix`` lands a few tenths of a pixel inside it, which on a marker
    50 pixels wide is a 1 % range error. Here each side is sampled away from its corners
    (15 %..85 % of its length); across the side, the edge position is the area under the
    normalised intensity profile (exact for any symmetric blur of a step), sampled by
    bilinear interpolation within 0.7 module of the edge (so neither data bits inside nor
    the background beyond the quiet zone enter); a total-least-squares line is fitted to
    each side's edge points and adjacent lines are intersected. Under a pinhole camera
    without distortion the sides are exactly straight.

    Returns the refined ``(4, 2)`` corners in the same order, or the input corners when a
    side has too little contrast to refine.
    """
    from scipy.ndimage import map_coordinates

    g = np.asarray(grey, dtype=np.float64)
    c = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    centre = c.mean(axis=0)
    points: list[FloatArray] = []
    directions: list[FloatArray] = []
    step = 0.25
    for i in range(4):
        a, b = c[i], c[(i + 1) % 4]
        length = float(np.linalg.norm(b - a))
        if length < 4.0:
            return c
        d = (b - a) / length
        n = np.array([-d[1], d[0]])
        if np.dot(n, (a + b) / 2.0 - centre) < 0.0:
            n = -n  # outwards: from the black border to the white quiet zone
        reach = max(1.5, 0.7 * length / modules)
        s = np.arange(-reach, reach + 1e-9, step)
        t = np.linspace(0.15, 0.85, max(8, int(0.7 * length)))
        base = a[None, :] + t[:, None] * (b - a)[None, :]  # (T, 2)
        xy = base[:, None, :] + s[None, :, None] * n[None, None, :]  # (T, S, 2)
        values = map_coordinates(
            g, [xy[..., 1].ravel(), xy[..., 0].ravel()], order=1, mode="nearest"
        ).reshape(xy.shape[:2])
        k = max(2, len(s) // 8)
        dark = values[:, :k].mean(axis=1)
        light = values[:, -k:].mean(axis=1)
        contrast = light - dark
        good = contrast >= min_contrast
        if good.sum() < 4:
            return c
        frac = np.clip((light[good, None] - values[good]) / contrast[good, None], 0.0, 1.0)
        # Black occupies [-reach, edge]: its width is the area under frac (midpoint rule).
        edge = -reach - step / 2.0 + frac.sum(axis=1) * step
        pts = base[good] + edge[:, None] * n[None, :]
        mean = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - mean)
        points.append(mean)
        directions.append(vt[0])
    refined = np.empty((4, 2))
    for i in range(4):
        p1, d1 = points[(i - 1) % 4], directions[(i - 1) % 4]
        p2, d2 = points[i], directions[i]
        system = np.stack([d1, -d2], axis=1)
        if abs(np.linalg.det(system)) < 1e-9:
            return c
        t1 = np.linalg.solve(system, p2 - p1)[0]
        refined[i] = p1 + t1 * d1
    if np.max(np.linalg.norm(refined - c, axis=1)) > 2.0:
        return c  # a refinement this far off means the profile model did not hold
    return refined


def _detector(aruco_dict: Any) -> Any:
    cv2 = _cv2()
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementMaxIterations = 100
    params.cornerRefinementMinAccuracy = 0.01
    return cv2.aruco.ArucoDetector(aruco_dict, params)


def detect_action_point(
    image: ArrayLike,
    camera: CameraModel,
    marker_id: int = DEFAULT_MARKER_ID,
    marker_size: float = DEFAULT_MARKER_SIZE,
    *,
    dictionary: str = DEFAULT_DICTIONARY,
    refine_edges: bool = True,
) -> MarkerDetection:
    """Detect marker ``marker_id`` in ``image`` and return the action point P it carries.

    The ArUco detector (subpixel corner refinement) finds the marker; ``solvePnP`` with
    ``SOLVEPNP_IPPE_SQUARE`` gives its pose in the camera frame (the lower-error of the
    two planar solutions), which ``camera.world_from_camera`` takes into the robot base
    frame. With ``refine_edges`` (the default) the detector's corners are refined by
    :func:`refine_corners_by_edges` before ``solvePnP``.

    Raises:
        MarkerNotFoundError: no marker of that id is visible (the message lists the ids
            that were seen).
        AmbiguousMarkerError: several markers of that id are visible.
        MarkerBehindCameraError: the estimated pose is behind the camera.
        MissingDependencyError: OpenCV with ArUco is not installed.
    """
    cv2 = _cv2()
    aruco_dict = get_dictionary(dictionary)
    marker_id = _check_marker_id(marker_id, dictionary, aruco_dict)
    size = _check_positive("marker_size", marker_size)
    grey = _grey(image, camera)
    grey_u8 = np.ascontiguousarray(np.rint(grey).astype(np.uint8))
    corners, ids, rejected = _detector(aruco_dict).detectMarkers(grey_u8)
    seen = [] if ids is None else [int(i) for i in np.asarray(ids).ravel()]
    matches = [c for c, i in zip(corners, seen, strict=True) if i == marker_id]
    if not matches:
        others = f"markers seen: ids {sorted(set(seen))}" if seen else "no marker was seen"
        raise MarkerNotFoundError(
            f"no ArUco marker with id {marker_id} ({dictionary}) in the {camera.width}x"
            f"{camera.height} image from camera {camera.name!r}; {others} "
            f"({len(rejected)} rejected candidates); check the marker id and that the "
            "workpiece is in the camera's view"
        )
    if len(matches) > 1:
        centres = [np.asarray(c).reshape(4, 2).mean(axis=0).round(1).tolist() for c in matches]
        raise AmbiguousMarkerError(
            f"{len(matches)} ArUco markers with id {marker_id} are visible (centres at pixels "
            f"{centres}); the action point is ambiguous: give each workpiece its own id"
        )
    image_points = np.asarray(matches[0], dtype=np.float64).reshape(4, 2)
    if refine_edges:
        image_points = refine_corners_by_edges(
            grey, image_points, modules=int(aruco_dict.markerSize) + 2
        )
    object_points = marker_object_points(size)
    count, rvecs, tvecs, errors = cv2.solvePnPGeneric(
        object_points,
        image_points,
        camera.matrix,
        camera.distortion,
        flags=cv2.SOLVEPNP_IPPE_SQUARE,
    )
    if count < 1:
        raise PerceptionError(
            f"solvePnP found no pose for marker {marker_id} with corners "
            f"{image_points.round(1).tolist()}; the corners may be degenerate"
        )
    errs = np.asarray(errors, dtype=np.float64).ravel()
    best = int(np.argmin(errs))
    rvec = np.asarray(rvecs[best], dtype=np.float64).reshape(3)
    tvec = np.asarray(tvecs[best], dtype=np.float64).reshape(3)
    if tvec[2] <= 0.0:
        raise MarkerBehindCameraError(
            f"the pose of marker {marker_id} comes out {tvec[2]:.3f} m behind camera "
            f"{camera.name!r}; the image may be mirrored or the camera model wrong"
        )
    rotation, _ = cv2.Rodrigues(rvec)
    camera_from_marker = np.eye(4)
    camera_from_marker[:3, :3] = rotation
    camera_from_marker[:3, 3] = tvec
    cam_pose = Pose.from_matrix(camera_from_marker)
    alternative = float(np.delete(errs, best).min()) if len(errs) > 1 else math.inf
    return MarkerDetection(
        pose=camera.world_from_camera @ cam_pose,
        camera_from_marker=cam_pose,
        reprojection_error=float(errs[best]),
        alternative_error=alternative,
        corners=image_points,
        marker_id=marker_id,
        marker_size=size,
    )


def draw_detection(
    image: ArrayLike,
    camera: CameraModel,
    detection: MarkerDetection,
    *,
    axis_length: float | None = None,
    truth: Pose | None = None,
) -> np.ndarray:
    """A copy of ``image`` (RGB) with the marker outline and its axes drawn on it.

    Axes (``cv2.drawFrameAxes``): x red, y green, z blue, ``axis_length`` defaulting to
    the marker size. With ``truth``, the true action point's axes are drawn thinner.
    """
    cv2 = _cv2()
    arr = np.asarray(image)
    if arr.ndim == 2:
        canvas = np.repeat(arr[:, :, None], 3, axis=2).astype(np.uint8)
    else:
        canvas = np.ascontiguousarray(arr[:, :, :3]).astype(np.uint8)
    canvas = np.ascontiguousarray(canvas.copy())
    length = detection.marker_size if axis_length is None else float(axis_length)
    corners = [detection.corners.reshape(1, 4, 2).astype(np.float32)]
    ids = np.array([[detection.marker_id]], dtype=np.int32)
    cv2.aruco.drawDetectedMarkers(canvas, corners, ids, borderColor=(255, 255, 0))

    def axes(camera_from_frame: Pose, thickness: int) -> None:
        rvec, _ = cv2.Rodrigues(camera_from_frame.rotation.as_matrix())
        tvec = camera_from_frame.position.reshape(3, 1)
        # The canvas is RGB; drawFrameAxes draws x in (0, 0, 255) BGR: swap channels around it.
        bgr = np.ascontiguousarray(canvas[:, :, ::-1])
        cv2.drawFrameAxes(bgr, camera.matrix, camera.distortion, rvec, tvec, length, thickness)
        canvas[:] = bgr[:, :, ::-1]

    if truth is not None:
        axes(camera.world_from_camera.inverse() @ truth, 1)
    axes(detection.camera_from_marker, 3)
    return canvas


__all__ = [
    "DEFAULT_DICTIONARY",
    "DEFAULT_MARKER_ID",
    "DEFAULT_MARKER_SIZE",
    "DEFAULT_PIXELS_PER_MODULE",
    "DEFAULT_QUIET_ZONE_MODULES",
    "AmbiguousMarkerError",
    "MarkerBehindCameraError",
    "MarkerDetection",
    "MarkerNotFoundError",
    "MarkerTexture",
    "add_marker_texture",
    "detect_action_point",
    "draw_detection",
    "get_dictionary",
    "marker_image",
    "marker_object_points",
    "marker_plane_side",
    "refine_corners_by_edges",
]
