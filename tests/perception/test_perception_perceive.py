"""perceive_action_point on the Baxter scene and the ``perceive`` command."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from tooluse.frames import yaw_pose
from tooluse.perception import perceive as perceive_mod
from tooluse.perception.aruco import MarkerNotFoundError
from tooluse.perception.perceive import (
    MarkerOccludedError,
    marker_geometry,
    marker_scene_options,
    perceive_action_point,
    true_action_point,
    write_marker_png,
)
from tooluse.sim.scene import build_scene

VISIBLE = yaw_pose([0.70, -0.10, -0.05], math.radians(20.0))
#: Under the right arm at its neutral pose, seen from the head camera.
HIDDEN = yaw_pose([0.80, -0.30, -0.05])


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("markers")
    return build_scene(
        None, action_point=VISIBLE, options=marker_scene_options(directory=folder)
    )


def test_marker_png_and_options(tmp_path: Path) -> None:
    import imageio.v3 as iio

    png = write_marker_png(tmp_path / "m.png", 4)
    image = iio.imread(png)
    assert image.shape == (256, 256, 3)
    assert image.max() == round(0.6 * 255) and image.min() == 0  # albedo-scaled white
    options = marker_scene_options(marker_id=4, marker_size=0.06, directory=tmp_path)
    assert options.marker_size == pytest.approx(0.08)
    assert Path(options.marker_texture).is_file()


def test_perceive_recovers_p_in_the_baxter_scene(scene) -> None:  # type: ignore[no-untyped-def]
    truth = true_action_point(scene)
    assert truth.distance_to(VISIBLE)[0] < 1e-9  # the site is P
    assert marker_geometry(scene).marker_size == pytest.approx(0.07)
    pose, info = perceive_action_point(scene, 0)
    dp, da = pose.distance_to(truth)
    assert dp < 1e-3 and math.degrees(da) < 0.3, (dp, math.degrees(da))
    assert info["image_size"] == [1280, 960] and info["camera"] == "head_camera"
    assert info["noise_std"] == 0.0 and info["reprojection_error_px"] < 0.1
    assert "image" not in info


def test_noise_is_seeded(scene) -> None:  # type: ignore[no-untyped-def]
    a, info = perceive_action_point(scene, 0, np.random.default_rng(7), width=640, height=480)
    b, _ = perceive_action_point(scene, 0, np.random.default_rng(7), width=640, height=480)
    c, _ = perceive_action_point(scene, 0, np.random.default_rng(8), width=640, height=480)
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)
    assert info["noise_std"] == 2.0
    assert a.distance_to(true_action_point(scene))[0] < 3e-3


def test_occluded_marker_names_the_arm(tmp_path: Path) -> None:
    hidden = build_scene(None, action_point=HIDDEN, options=marker_scene_options(
        directory=tmp_path))
    with pytest.raises(MarkerOccludedError, match="hidden from 'head_camera' by right_"):
        perceive_action_point(hidden, 0, width=640, height=480)


def test_untextured_scene_says_how_to_fix() -> None:
    plain = build_scene(None, action_point=VISIBLE)
    with pytest.raises(MarkerNotFoundError, match="marker_scene_options"):
        perceive_action_point(plain, 0, width=640, height=480)


def test_perceive_command(tmp_path: Path) -> None:
    from tooluse.cli import perception as cli_perception

    app = typer.Typer()
    sim = typer.Typer()
    app.add_typer(sim, name="sim")
    cli_perception.register(app)
    out = tmp_path / "seen.png"
    result = CliRunner().invoke(app, [
        "sim", "perceive", "--action-point", "0.7", "-0.1", "-0.05", "--yaw", "15",
        "--width", "640", "--height", "480", "--output", str(out),
    ])
    assert result.exit_code == 0, result.output
    assert "detected P" in result.output and "true P" in result.output
    assert out.is_file() and out.stat().st_size > 10_000
    # a hidden marker: a clear error without --look, detected with it
    hidden = ["sim", "perceive", "--action-point", "0.8", "-0.3", "-0.05",
              "--width", "640", "--height", "480", "--output", str(out)]
    failed = CliRunner().invoke(app, hidden)
    assert isinstance(failed.exception, MarkerOccludedError)
    looked = CliRunner().invoke(app, [*hidden, "--look"])
    assert looked.exit_code == 0, looked.output
    # without a sim group it becomes a top-level command
    top = typer.Typer()
    top.command("noop")(lambda: None)
    cli_perception.register(top)
    names = [c.name for c in top.registered_commands]
    assert "perceive" in names


def test_perceive_module_exports() -> None:
    assert set(perceive_mod.__all__) >= {"perceive_action_point", "marker_scene_options"}


def test_look_pose_clears_the_view_and_leaves_the_scene_alone(tmp_path: Path) -> None:
    hidden = build_scene("drill", action_point=HIDDEN, options=marker_scene_options(
        directory=tmp_path))
    qpos = hidden.data.qpos.copy()
    tool_before = hidden.data.xpos[hidden.names.tool_body].copy()
    look = perceive_mod.look_joint_positions()
    view = perceive_mod.view_state(hidden, look)
    # the held drill follows the body it is welded to: same relative pose, moved away
    tool = hidden.names.tool_body
    anchor = int(hidden.model.eq_obj1id[hidden.names.weld])

    def rel(data):  # type: ignore[no-untyped-def]
        def pose(b: int):  # type: ignore[no-untyped-def]
            return perceive_mod._body_pose(data, b)

        return pose(anchor).inverse() @ pose(tool)

    dp, da = rel(view).distance_to(rel(hidden.data))
    assert dp < 1e-9 and da < 1e-9
    assert np.linalg.norm(view.xpos[tool] - tool_before) > 0.1
    pose, _ = perceive_action_point(hidden, 0, width=640, height=480, joint_positions=look)
    assert pose.distance_to(true_action_point(hidden))[0] < 3e-3
    np.testing.assert_array_equal(hidden.data.qpos, qpos)
    with pytest.raises(ValueError, match="not a hinge or slide joint"):
        perceive_mod.view_state(hidden, {"elbow": 0.0})
