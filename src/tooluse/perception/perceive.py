"""Perceive the action point P in a simulated scene: render the head camera, find the marker.

Works with the Baxter scene (:func:`tooluse.sim.scene.build_scene`, marker geom
``"marker"`` and site ``"action_point"``) and with the stand-alone
:func:`~tooluse.perception.testscene.marker_test_scene`. The Baxter scene takes its marker
texture from a PNG (``SceneOptions.marker_texture``): :func:`marker_scene_options` writes
an ArUco PNG and returns the options to build the scene with.
"""

from __future__ import annotations

import dataclasses
import hashlib
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tooluse._atomic import atomic_path
from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.perception.aruco import (
    DEFAULT_DICTIONARY,
    DEFAULT_MARKER_ALBEDO,
    DEFAULT_MARKER_ID,
    DEFAULT_MARKER_SIZE,
    DEFAULT_PIXELS_PER_MODULE,
    DEFAULT_QUIET_ZONE_MODULES,
    MarkerNotFoundError,
    detect_action_point,
    get_dictionary,
    marker_image,
    marker_plane_side,
)
from tooluse.perception.camera import CameraRenderer

#: Marker geom names looked for, in order (Baxter scene, test scene).
MARKER_GEOM_NAMES = ("marker", "workpiece/marker")
#: Site holding the true action point, when the scene has one.
ACTION_POINT_SITE = "action_point"
#: Standard deviation (grey levels of 255) of the sensor noise added when ``rng`` is given.
DEFAULT_IMAGE_NOISE = 2.0


def write_marker_png(
    path: str | Path,
    marker_id: int = DEFAULT_MARKER_ID,
    *,
    dictionary: str = DEFAULT_DICTIONARY,
    albedo: float = DEFAULT_MARKER_ALBEDO,
    pixels_per_module: int = DEFAULT_PIXELS_PER_MODULE,
    quiet_zone_modules: int = DEFAULT_QUIET_ZONE_MODULES,
) -> Path:
    """Write the marker (black square, quiet zone) as an RGB PNG, white scaled by ``albedo``.

    The PNG's top edge is the marker's top (marker ``+y``). Written atomically.
    """
    import imageio.v3 as iio

    if not 0.0 < float(albedo) <= 1.0:
        raise ValidationError(f"albedo must be in (0, 1], got {albedo!r}")
    grey = marker_image(
        marker_id,
        dictionary=dictionary,
        pixels_per_module=pixels_per_module,
        quiet_zone_modules=quiet_zone_modules,
    )
    rgb = np.repeat(np.rint(grey * float(albedo)).astype(np.uint8)[:, :, None], 3, axis=2)
    target = Path(path)
    with atomic_path(target) as tmp:
        iio.imwrite(tmp, rgb, extension=".png")
    return target


def marker_scene_options(
    options: Any | None = None,
    *,
    marker_id: int = DEFAULT_MARKER_ID,
    marker_size: float = DEFAULT_MARKER_SIZE,
    dictionary: str = DEFAULT_DICTIONARY,
    directory: str | Path | None = None,
) -> Any:
    """``SceneOptions`` for :func:`tooluse.sim.scene.build_scene` with an ArUco marker.

    Writes the marker PNG (into ``directory``, default the system temp dir; the name
    depends on id, dictionary and layout, so repeated calls reuse it) and returns a copy of
    ``options`` with ``marker_texture`` set and ``marker_size`` the full plane side, so
    the black square is ``marker_size`` wide.
    """
    from tooluse.sim.scene import SceneOptions

    opt = options if options is not None else SceneOptions()
    get_dictionary(dictionary)
    key = f"{dictionary}-{int(marker_id)}-{DEFAULT_PIXELS_PER_MODULE}-"
    key += f"{DEFAULT_QUIET_ZONE_MODULES}-{DEFAULT_MARKER_ALBEDO}"
    digest = hashlib.sha1(key.encode()).hexdigest()[:8]
    folder = Path(directory) if directory is not None else Path(tempfile.gettempdir())
    png = folder / f"tooluse-aruco-{dictionary}-{int(marker_id)}-{digest}.png"
    if not png.is_file():
        write_marker_png(png, marker_id, dictionary=dictionary)
    side = marker_plane_side(marker_size, dictionary=dictionary)
    return dataclasses.replace(opt, marker_texture=str(png), marker_size=side)


@dataclasses.dataclass(frozen=True)
class MarkerGeometry:
    """Where the marker is in a scene: its geom, black-square size and mounting offset."""

    geom: int
    marker_size: float
    marker_from_action_point: Pose


def _geom_pose(model: Any, data: Any, geom: int) -> Pose:
    matrix = np.eye(4)
    matrix[:3, :3] = np.asarray(data.geom_xmat[geom]).reshape(3, 3)
    matrix[:3, 3] = data.geom_xpos[geom]
    face = Pose.from_matrix(matrix)
    import mujoco

    if int(model.geom_type[geom]) == int(mujoco.mjtGeom.mjGEOM_BOX):
        # the marker is on the box's +z face
        face = face @ Pose(np.array([0.0, 0.0, float(model.geom_size[geom][2])]), _IDENTITY_Q)
    return face


_IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])


def marker_geometry(
    scene: Any, marker_size: float | None = None, dictionary: str = DEFAULT_DICTIONARY
) -> MarkerGeometry:
    """The marker geom of ``scene``, the black square's size and ``marker_from_action_point``.

    The size is ``marker_size`` if given, else the test scene's recorded size, else the
    plane side times 6/8 for a 4x4 ``dictionary`` (the layout :func:`marker_scene_options`
    writes: 6 modules with the black border, plus one white module on each side). The mounting
    offset is the scene's ``"action_point"`` site seen from the marker face (identity
    without the site): known by construction, like a calibrated marker mount.
    """
    import mujoco

    model, data = scene.model, scene.data
    geom = -1
    for name in MARKER_GEOM_NAMES:
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if geom >= 0:
            break
    if geom < 0:
        raise ValidationError(
            f"the scene has no marker geom (looked for {list(MARKER_GEOM_NAMES)}); build it "
            "with tooluse.sim.scene.build_scene or marker_test_scene"
        )
    if marker_size is None:
        recorded = getattr(scene, "marker", None)
        if recorded is not None and hasattr(recorded, "marker_size"):
            marker_size = float(recorded.marker_size)
        else:
            side = 2.0 * float(model.geom_size[geom][0])
            marker_size = side / marker_plane_side(1.0, dictionary=dictionary)
    face = _geom_pose(model, data, geom)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, ACTION_POINT_SITE)
    if site >= 0:
        matrix = np.eye(4)
        matrix[:3, :3] = np.asarray(data.site_xmat[site]).reshape(3, 3)
        matrix[:3, 3] = data.site_xpos[site]
        offset = face.inverse() @ Pose.from_matrix(matrix)
    else:
        offset = Pose.identity()
    return MarkerGeometry(geom=int(geom), marker_size=float(marker_size),
                          marker_from_action_point=offset)


def true_action_point(scene: Any) -> Pose:
    """The simulator's ground truth P: the ``"action_point"`` site, else the marker face."""
    geometry = marker_geometry(scene)
    return _geom_pose(scene.model, scene.data, geometry.geom) @ geometry.marker_from_action_point


class MarkerOccludedError(MarkerNotFoundError):
    """The marker is not detected because something stands between it and the camera."""


#: Geom groups MuJoCo renders by default (0, 1, 2): the ones a ray test should see.
_VISIBLE_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)


def marker_occluders(scene: Any, camera: str = "head_camera", view: Any = None) -> list[str]:
    """Bodies that block the line of sight from ``camera`` to the marker's centre or corners.

    Rays (``mj_ray``, rendered geom groups 0-2 only) go from the camera to five points of
    the black square; a ray that hits another geom first names that geom's body. Empty
    when the marker is in plain view (it may still be outside the image). ``view`` is the
    ``MjData`` to test (default the scene's).
    """
    import mujoco

    from tooluse.perception.aruco import marker_object_points
    from tooluse.perception.camera import camera_id

    model = scene.model
    data = scene.data if view is None else view
    geometry = marker_geometry(scene)
    cid = camera_id(model, camera)
    origin = np.asarray(data.cam_xpos[cid], dtype=np.float64).copy()
    face = _geom_pose(model, data, geometry.geom)
    points = face.apply(np.vstack([[0.0, 0.0, 0.0], marker_object_points(geometry.marker_size)]))
    marker_body = int(model.geom_bodyid[geometry.geom])
    hidden: list[str] = []
    hit = np.zeros(1, dtype=np.int32)
    for point in points:
        vec = point - origin
        dist = float(np.linalg.norm(vec))
        frac = mujoco.mj_ray(model, data, origin, vec / dist, _VISIBLE_GROUPS, 1, -1, hit)
        geom = int(hit[0])
        if frac < 0 or geom < 0 or frac >= dist - 1e-3:
            continue
        body = int(model.geom_bodyid[geom])
        if geom == geometry.geom or body == marker_body:
            continue
        name = model.body(body).name or f"body {body}"
        if name not in hidden:
            hidden.append(name)
    return hidden


def add_image_noise(
    image: np.ndarray, rng: np.random.Generator, std: float = DEFAULT_IMAGE_NOISE
) -> np.ndarray:
    """``image`` (uint8) plus zero-mean Gaussian noise of ``std`` grey levels, clipped."""
    if not float(std) >= 0.0:
        raise ValidationError(f"noise std must be >= 0 grey levels, got {std!r}")
    noise = rng.standard_normal(size=image.shape, dtype=np.float32)
    noisy = image.astype(np.float32) + np.float32(std) * noise
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def _body_pose(data: Any, body: int) -> Pose:
    return Pose(np.asarray(data.xpos[body]).copy(), np.roll(np.asarray(data.xquat[body]), -1))


def _welded_free_bodies(model: Any, data: Any) -> list[tuple[int, int, Pose]]:
    """(free body, body it is welded to, anchor_from_free) for every active body weld."""
    import mujoco

    out = []
    for i in range(model.neq):
        if int(model.eq_type[i]) != int(mujoco.mjtEq.mjEQ_WELD) or not data.eq_active[i]:
            continue
        if int(model.eq_objtype[i]) != int(mujoco.mjtObj.mjOBJ_BODY):
            continue
        a, b = int(model.eq_obj1id[i]), int(model.eq_obj2id[i])
        for free, anchor in ((b, a), (a, b)):
            if model.body_jntnum[free] > 0 and int(
                model.jnt_type[model.body_jntadr[free]]
            ) == int(mujoco.mjtJoint.mjJNT_FREE):
                rel = _body_pose(data, anchor).inverse() @ _body_pose(data, free)
                out.append((free, anchor, rel))
                break
    return out


def view_state(scene: Any, joint_positions: Mapping[str, float] | None = None) -> Any:
    """A scratch ``MjData`` with the scene's state, optionally with some joints moved.

    ``joint_positions`` maps hinge/slide joint names to positions (rad or m) used for the
    picture only, e.g. arms swung out of the camera's view. The move is kinematic: free
    bodies welded to the robot (a held tool) keep their pose relative to what holds them;
    the scene's own ``data`` is never changed.
    """
    import mujoco

    model = scene.model
    view = mujoco.MjData(model)
    view.qpos[:] = scene.data.qpos
    view.mocap_pos[:] = scene.data.mocap_pos
    view.mocap_quat[:] = scene.data.mocap_quat
    view.eq_active[:] = scene.data.eq_active
    mujoco.mj_kinematics(model, view)
    if joint_positions:
        held = _welded_free_bodies(model, view)
        for name, value in joint_positions.items():
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0 or int(model.jnt_type[jid]) not in (
                int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
            ):
                raise ValidationError(
                    f"joint_positions names {name!r}, which is not a hinge or slide joint of "
                    "the scene; pass joint names such as 'right_s0'"
                )
            view.qpos[model.jnt_qposadr[jid]] = float(value)
        mujoco.mj_kinematics(model, view)
        for free, anchor, rel in held:
            pose = _body_pose(view, anchor) @ rel
            adr = int(model.jnt_qposadr[model.body_jntadr[free]])
            view.qpos[adr : adr + 3] = pose.position
            x, y, z, w = pose.quaternion
            view.qpos[adr + 3 : adr + 7] = [w, x, y, z]
        mujoco.mj_kinematics(model, view)
    mujoco.mj_camlight(model, view)
    return view


#: Shoulder swing (rad) of :func:`look_joint_positions`; clears the head camera's view of
#: the benchmark workspace with any of the three tools in hand (docs/perception.md).
LOOK_SWING = 0.9


def look_joint_positions(swing: float = LOOK_SWING) -> dict[str, float]:
    """A "look" pose for the picture: Baxter's neutral with each shoulder (``s0``) swung
    ``swing`` rad outwards, so neither arm nor a held tool hides the table.

    Pass it as ``perceive_action_point(..., joint_positions=look_joint_positions())``.
    """
    from tooluse.sim.robot import NEUTRAL_Q

    return {
        "right_s0": float(NEUTRAL_Q["right"][0]) - float(swing),
        "left_s0": float(NEUTRAL_Q["left"][0]) + float(swing),
    }


def perceive_action_point(
    scene: Any,
    marker_id: int = DEFAULT_MARKER_ID,
    rng: np.random.Generator | None = None,
    *,
    marker_size: float | None = None,
    camera: str = "head_camera",
    width: int | None = None,
    height: int | None = None,
    noise_std: float = DEFAULT_IMAGE_NOISE,
    dictionary: str = DEFAULT_DICTIONARY,
    refine_edges: bool = True,
    renderer: CameraRenderer | None = None,
    joint_positions: Mapping[str, float] | None = None,
    return_image: bool = False,
) -> tuple[Pose, dict[str, Any]]:
    """Render ``camera`` in the scene's current state, detect the marker, return P and info.

    ``rng`` (a ``numpy.random.Generator``) adds Gaussian sensor noise of ``noise_std``
    grey levels to the image; ``rng=None`` detects on the clean render. The returned pose
    is the detected marker pose composed with the marker's mounting offset (see
    :func:`marker_geometry`), in the robot base frame. ``renderer`` reuses an open
    :class:`CameraRenderer` (faster in loops; its size wins over ``width``/``height``);
    otherwise one is opened and closed here.
    ``joint_positions`` (joint name -> position) poses the robot for the picture only
    (see :func:`view_state`): the arms at Baxter's neutral pose hide part of the table.
    The scene's ``data`` is not changed.

    ``info`` holds plain values: ``reprojection_error_px``, ``alternative_error_px``,
    ``corners_px`` (4x2 list), ``marker_id``, ``marker_size_m``, ``camera``,
    ``image_size`` [w, h], ``render_time_s``, ``detect_time_s``, ``noise_std`` (0 without
    rng) and, with ``return_image``, ``image`` (the RGB array detected on) and
    ``camera_model`` (the :class:`~tooluse.perception.camera.CameraModel`).

    Raises the :mod:`tooluse.perception.aruco` errors (all :class:`PerceptionError`) when
    the marker is missing, ambiguous or behind the camera.
    """

    geometry = marker_geometry(scene, marker_size, dictionary)
    t0 = time.perf_counter()
    view = view_state(scene, joint_positions)
    own = renderer is None
    active = renderer if renderer is not None else CameraRenderer(
        scene.model, camera, width, height
    )
    try:
        image = active.render(view)
        cam = active.camera_model(view)
    finally:
        if own:
            active.close()
    t_rendered = time.perf_counter()
    if rng is not None:
        image = add_image_noise(image, rng, noise_std)
    t1 = time.perf_counter()
    try:
        detection = detect_action_point(
            image, cam, marker_id, geometry.marker_size, dictionary=dictionary,
            refine_edges=refine_edges,
        )
    except MarkerNotFoundError as exc:
        occluders = marker_occluders(scene, camera, view)
        if occluders:
            raise MarkerOccludedError(
                f"{exc}. The marker is hidden from {camera!r} by {', '.join(occluders)}: "
                "move the arm (or the camera) out of the line of sight before perceiving"
            ) from exc
        options = getattr(scene, "options", None)
        if options is not None and getattr(options, "marker_texture", "") is None:
            raise MarkerNotFoundError(
                f"{exc}. The scene's marker has no texture: build it with "
                "options=tooluse.perception.marker_scene_options(...)"
            ) from exc
        raise
    t2 = time.perf_counter()
    pose = detection.pose @ geometry.marker_from_action_point
    info: dict[str, Any] = {
        "reprojection_error_px": detection.reprojection_error,
        "alternative_error_px": detection.alternative_error,
        "corners_px": detection.corners.tolist(),
        "marker_id": detection.marker_id,
        "marker_size_m": detection.marker_size,
        "camera": cam.name,
        "image_size": [cam.width, cam.height],
        "render_time_s": t_rendered - t0,
        "detect_time_s": t2 - t1,
        "noise_std": float(noise_std) if rng is not None else 0.0,
    }
    if return_image:
        info["image"] = image
        info["camera_model"] = cam
        info["detection"] = detection
    return pose, info


__all__ = [
    "ACTION_POINT_SITE",
    "DEFAULT_IMAGE_NOISE",
    "LOOK_SWING",
    "MARKER_GEOM_NAMES",
    "MarkerGeometry",
    "MarkerOccludedError",
    "add_image_noise",
    "look_joint_positions",
    "marker_geometry",
    "marker_occluders",
    "marker_scene_options",
    "perceive_action_point",
    "true_action_point",
    "view_state",
    "write_marker_png",
]
