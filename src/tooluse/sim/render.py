"""Offscreen pictures of the scene and videos of episodes (head camera and side view).

Rendering uses MuJoCo's offscreen OpenGL context: set ``MUJOCO_GL=egl`` (or ``osmesa``)
on a machine without a display (importing ``tooluse`` sets ``egl`` when neither it nor a
display is set, before MuJoCo picks its backend). Renderers are
closed explicitly after use.

Videos replay an :class:`~tooluse.sim.episode.Episode` kinematically: each frame sets the
recorded joint angles, finger openings, button travel and the tool's pose (from the
recorded tip pose) and calls ``mj_forward``; no physics is run.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from tooluse._atomic import atomic_path
from tooluse._schema import ARMS
from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.sim.episode import Episode
from tooluse.sim.robot import finger_positions
from tooluse.sim.scene import Scene

CAMERAS = ("head_camera", "side_camera")
MIN_IMAGE_SIDE = 16  #: px, the smallest image side rendered


def _check_camera(scene: Scene, camera: str) -> None:
    try:
        scene.model.camera(camera)
    except KeyError as exc:
        names = [scene.model.camera(i).name for i in range(scene.model.ncam)]
        raise ValidationError(f"camera {camera!r} is not in the scene; use one of {names}") from exc


def _renderer(scene: Scene, width: int, height: int, antialias: bool = True) -> mujoco.Renderer:
    """An offscreen renderer; ``antialias`` False makes its buffer without multisampling
    (the model's ``vis.quality.offsamples`` is 0 while the context is made, then restored:
    the renderer keeps the buffer it was made with)."""
    gl = scene.model.vis.global_
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < MIN_IMAGE_SIDE:
            raise ValidationError(
                f"image {name} must be a whole number of pixels >= {MIN_IMAGE_SIDE}, got "
                f"{v!r}")
    if width > gl.offwidth or height > gl.offheight:
        raise ValidationError(
            f"image size {width}x{height} exceeds the offscreen buffer "
            f"{gl.offwidth}x{gl.offheight}; render smaller images"
        )
    quality = scene.model.vis.quality
    samples = int(quality.offsamples)
    if not antialias:
        quality.offsamples = 0
    try:
        return mujoco.Renderer(scene.model, height=height, width=width)
    finally:
        quality.offsamples = samples


def render_frame(
    scene: Scene, camera: str = "head_camera", width: int = 640, height: int = 480
) -> np.ndarray:
    """An RGB image (height, width, 3) uint8 of the scene's current state from ``camera``."""
    _check_camera(scene, camera)
    renderer = _renderer(scene, width, height)
    try:
        renderer.update_scene(scene.data, camera)
        return renderer.render().copy()
    finally:
        renderer.close()


def save_frame(
    scene: Scene,
    path: str | os.PathLike[str],
    camera: str = "head_camera",
    width: int = 640,
    height: int = 480,
) -> Path:
    """Write the current state as a PNG (atomically) and return its path."""
    import imageio.v3 as iio

    image = render_frame(scene, camera, width, height)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, image, extension=".png")
    return Path(path)


def set_replay_state(scene: Scene, episode: Episode, index: int) -> None:
    """Pose the scene as in sample ``index`` of ``episode`` (kinematics only)."""
    tip_from_tool = (scene.tool_spec.tool_from_tip.inverse()
                     if scene.tool_spec is not None else None)
    _set_replay_state(scene, episode, index, tip_from_tool)


def _set_replay_state(scene: Scene, episode: Episode, index: int,
                      tip_from_tool: Pose | None) -> None:
    """:func:`set_replay_state` with the tool's ``tip_from_tool`` computed once."""
    model, data, names = scene.model, scene.data, scene.names
    for arm in ARMS:
        data.qpos[names.arm_qpos[arm]] = episode.joint_positions[arm][index]
        data.qpos[names.finger_qpos[arm]] = finger_positions(
            float(episode.gripper_opening[arm][index])
        )
    if names.tool_body >= 0 and tip_from_tool is not None:
        world_from_tool = episode.tip_pose(index) @ tip_from_tool
        q = world_from_tool.quaternion
        data.qpos[names.tool_qpos:names.tool_qpos + 3] = world_from_tool.position
        data.qpos[names.tool_qpos + 3:names.tool_qpos + 7] = [q[3], q[0], q[1], q[2]]
        data.qpos[names.button_qpos] = episode.button_travel[index]
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)


def render_episode(
    scene: Scene,
    episode: Episode,
    path: str | os.PathLike[str],
    *,
    cameras: Sequence[str] = CAMERAS,
    fps: float = 10.0,
    width: int = 480,
    height: int = 360,
    antialias: bool = True,
) -> Path:
    """Write a video of ``episode`` (``.mp4`` via imageio-ffmpeg, or ``.gif``).

    The views of ``cameras`` are placed side by side; ``fps`` frames per simulated second.
    ``antialias`` False renders without multisampling (the model's
    ``vis.quality.offsamples``): jagged edges, about half the rendering time with a
    software OpenGL. The scene is reset afterwards.
    """
    import imageio.v2 as imageio

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValidationError(f"video path {str(out)!r} must end in .mp4 or .gif")
    if fps <= 0:
        raise ValidationError(f"fps must be positive, got {fps}")
    for cam in cameras:
        _check_camera(scene, cam)
    if len(episode) == 0:
        raise ValidationError("the episode has no samples to render")
    frame_times = np.arange(episode.times[0], episode.times[-1] + 1e-9, 1.0 / fps)
    indices = np.searchsorted(episode.times, frame_times).clip(0, len(episode) - 1)
    tip_from_tool = (scene.tool_spec.tool_from_tip.inverse()
                     if scene.tool_spec is not None else None)
    view = np.empty((height, width, 3), dtype=np.uint8)
    renderer = _renderer(scene, width, height, antialias)
    try:
        with atomic_path(out) as tmp:
            # the writers pick the container from the file name: write beside, then rename
            named = tmp.with_name(tmp.name + suffix)
            if suffix == ".mp4":
                writer = imageio.get_writer(
                    named, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                    macro_block_size=8, quality=7,
                )
            else:
                writer = imageio.get_writer(named, format="GIF", mode="I", duration=1.0 / fps,
                                            loop=0)
            try:
                for index in indices.tolist():
                    _set_replay_state(scene, episode, index, tip_from_tool)
                    # a new frame each time: a writer may keep the last one (GIF)
                    frame = np.empty((height, width * len(cameras), 3), dtype=np.uint8)
                    for k, cam in enumerate(cameras):
                        renderer.update_scene(scene.data, cam)
                        frame[:, k * width:(k + 1) * width] = renderer.render(out=view)
                    writer.append_data(frame)
            finally:
                writer.close()
            named.rename(tmp)
    finally:
        renderer.close()
        scene.reset()
    return out


__all__ = ["CAMERAS", "render_episode", "render_frame", "save_frame", "set_replay_state"]
