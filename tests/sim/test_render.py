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
