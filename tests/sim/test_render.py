"""Offscreen rendering: PNG frames and episode videos."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from tooluse.errors import ValidationError
from tooluse.plan import PlanStep
from tooluse.sim.executor import execute
from tooluse.sim.render import render_episode, render_frame, save_frame
from tooluse.sim.scene import build_scene

from . import STANDIN, keyframe_plan, shifted, standin_add_tool


@pytest.fixture(scope="module")
def scene():
    return build_scene("glue-pen", "right", tool_spec=STANDIN, tool_adder=standin_add_tool)


@pytest.mark.parametrize("camera", ["head_camera", "side_camera"])
def test_png_is_written_and_not_blank(scene, tmp_path, camera: str) -> None:
    path = save_frame(scene, tmp_path / f"{camera}.png", camera, width=320, height=240)
    image = iio.imread(path)
    assert image.shape == (240, 320, 3)
    assert image.std() > 10  # not one flat colour
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50


def test_head_camera_sees_the_marker(scene) -> None:
    image = render_frame(scene, "head_camera", 320, 240).astype(float)
    # the plain marker is near-white; the table around it is brown
    white = (image.min(axis=2) > 200).mean()
    assert white > 0.002


def test_unknown_camera_is_a_clear_error(scene) -> None:
    with pytest.raises(ValidationError, match="head_camera"):
        render_frame(scene, "nope")


def test_episode_video_is_written(scene, tmp_path) -> None:
    n = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    goal = shifted(n["right"], (0.0, 0.05, 0.05))
    keys = {"right": [(0.0, n["right"], 0.0), (0.6, goal, 0.0)]}
    plan = keyframe_plan(n, keys, (PlanStep("right", "motion", "mp0", 0.0, 0.6, 0.0),))
    ep = execute(scene, plan)
    path = render_episode(scene, ep, tmp_path / "ep.gif", fps=5, width=160, height=120)
    frames = iio.imread(path, index=None)
    assert frames.shape[0] >= 3 and frames.shape[2] == 2 * 160  # two views side by side
    assert not np.array_equal(frames[0], frames[-1])  # the arm moved
    mp4 = render_episode(scene, ep, tmp_path / "ep.mp4", fps=5, width=160, height=120)
    assert mp4.stat().st_size > 1000
    with pytest.raises(ValidationError, match=r"\.mp4 or \.gif"):
        render_episode(scene, ep, tmp_path / "ep.avi")


def test_cli_render_writes_a_png(tmp_path) -> None:
    from typer.testing import CliRunner

    from tooluse.cli.sim import sim_app

    out = tmp_path / "frame.png"
    result = CliRunner().invoke(
        sim_app, ["render", "-o", str(out), "--width", "160", "--height", "120"]
    )
    assert result.exit_code == 0, result.output
    assert iio.imread(out).shape == (120, 160, 3)
    bad = CliRunner().invoke(sim_app, ["render", "-o", str(tmp_path / "f.jpg")])
    assert bad.exit_code != 0


class _FrameSink:
    """Stands in for imageio's writer: keeps copies of the frames it is given."""

    def __init__(self, frames: list[np.ndarray]) -> None:
        self.frames = frames

    def append_data(self, frame: np.ndarray) -> None:
        self.frames.append(frame.copy())

    def close(self) -> None:
        pass


def _frames(scene, ep, monkeypatch, tmp_path, **kw) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    import imageio.v2 as imageio

    frames: list[np.ndarray] = []

    def get_writer(path, **_: object) -> _FrameSink:  # type: ignore[no-untyped-def]
        path.write_bytes(b"")
        return _FrameSink(frames)

    monkeypatch.setattr(imageio, "get_writer", get_writer)
    render_episode(scene, ep, tmp_path / "ep.mp4", fps=5, width=160, height=120, **kw)
    return frames


def _reference_frames(scene, ep, offsamples: int) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    """The frames as render_episode made them before the speed work (a renderer per
    call, set_replay_state, a copy per view, concatenated), at ``offsamples``."""
    import mujoco

    from tooluse.sim.render import CAMERAS, set_replay_state

    times = np.arange(ep.times[0], ep.times[-1] + 1e-9, 1.0 / 5)
    indices = np.searchsorted(ep.times, times).clip(0, len(ep) - 1)
    old = scene.model.vis.quality.offsamples
    scene.model.vis.quality.offsamples = offsamples
    renderer = mujoco.Renderer(scene.model, height=120, width=160)
    scene.model.vis.quality.offsamples = old
    out = []
    try:
        for index in indices:
            set_replay_state(scene, ep, int(index))
            views = []
            for cam in CAMERAS:
                renderer.update_scene(scene.data, cam)
                views.append(renderer.render().copy())
            out.append(np.concatenate(views, axis=1))
    finally:
        renderer.close()
        scene.reset()
    return out


def test_video_frames_are_the_plain_loops_and_antialias_only_changes_edges(
    scene, tmp_path, monkeypatch
) -> None:
    n = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    goal = shifted(n["right"], (0.0, 0.05, 0.05))
    keys = {"right": [(0.0, n["right"], 0.0), (0.6, goal, 0.0)]}
    plan = keyframe_plan(n, keys, (PlanStep("right", "motion", "mp0", 0.0, 0.6, 0.0),))
    ep = execute(scene, plan)
    samples = int(scene.model.vis.quality.offsamples)
    assert samples > 0  # the scene antialiases by default
    smooth = _frames(scene, ep, monkeypatch, tmp_path)
    jagged = _frames(scene, ep, monkeypatch, tmp_path, antialias=False)
    assert scene.model.vis.quality.offsamples == samples  # restored
    want_smooth = _reference_frames(scene, ep, samples)
    want_jagged = _reference_frames(scene, ep, 0)
    assert len(smooth) == len(want_smooth) == len(jagged) >= 3
    for got, want in zip(smooth, want_smooth, strict=True):
        assert np.array_equal(got, want)
    for got, want in zip(jagged, want_jagged, strict=True):
        assert np.array_equal(got, want)
    # the same picture, only the edges differ
    diff = np.any(smooth[0] != jagged[0], axis=2)
    assert 0 < diff.mean() < 0.2
