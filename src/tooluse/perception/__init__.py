"""See the action point: find the workpiece's ArUco marker in the head camera image.

* :mod:`tooluse.perception.camera`: pinhole cameras from MuJoCo (intrinsics from ``fovy``,
  extrinsics in OpenCV's optical frame) and an off-screen renderer;
* :mod:`tooluse.perception.aruco`: the marker texture, detection and pose estimation;
* :mod:`tooluse.perception.perceive`: :func:`perceive_action_point` for a whole scene;
* :mod:`tooluse.perception.testscene`: a small stand-alone scene (table, marker, camera).

OpenCV (``pip install 'tooluse[perception]'``) is imported only when a marker is made or
detected.
"""

from tooluse.perception.aruco import (
    DEFAULT_DICTIONARY,
    DEFAULT_MARKER_ID,
    DEFAULT_MARKER_SIZE,
    AmbiguousMarkerError,
    MarkerBehindCameraError,
    MarkerDetection,
    MarkerNotFoundError,
    MarkerTexture,
    add_marker_texture,
    detect_action_point,
    draw_detection,
    marker_image,
    marker_plane_side,
)
from tooluse.perception.camera import (
    DEFAULT_RESOLUTION,
    CameraModel,
    CameraRenderer,
    camera_from_mujoco,
    intrinsics_from_fovy,
    render_camera,
)
from tooluse.perception.perceive import (
    add_image_noise,
    look_joint_positions,
    marker_geometry,
    marker_scene_options,
    perceive_action_point,
    true_action_point,
    write_marker_png,
)

__all__ = [
    "DEFAULT_DICTIONARY",
    "DEFAULT_MARKER_ID",
    "DEFAULT_MARKER_SIZE",
    "DEFAULT_RESOLUTION",
    "AmbiguousMarkerError",
    "CameraModel",
    "CameraRenderer",
    "MarkerBehindCameraError",
    "MarkerDetection",
    "MarkerNotFoundError",
    "MarkerTexture",
    "add_image_noise",
    "add_marker_texture",
    "camera_from_mujoco",
    "detect_action_point",
    "draw_detection",
    "intrinsics_from_fovy",
    "look_joint_positions",
    "marker_geometry",
    "marker_image",
    "marker_plane_side",
    "marker_scene_options",
    "perceive_action_point",
    "render_camera",
    "true_action_point",
    "write_marker_png",
]
