"""``tooluse sim perceive``: see the action point with the head camera.

Builds the Baxter scene with an ArUco marker at the given P, renders the head camera,
detects the marker and prints the detected P beside the true one; writes the annotated
image (marker outline, detected axes thick, true axes thin).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from tooluse._paths import check_output_path
from tooluse._schema import TOOLS
from tooluse._validate import check_seed
from tooluse.errors import ValidationError


def register(app: typer.Typer) -> None:
    """Add ``perceive`` to the ``sim`` group if it is registered, else at the top level."""
    for group in app.registered_groups:
        if group.name == "sim" and group.typer_instance is not None:
            group.typer_instance.command("perceive")(perceive)
            return
    app.command("perceive")(perceive)


def perceive(
    action_point: Annotated[
        tuple[float, float, float],
        typer.Option(help="True action point P: x y z (m, base frame), marker centre."),
    ] = (0.70, -0.15, -0.05),
    yaw: Annotated[float, typer.Option(help="Yaw of P about the base z axis (deg).")] = 0.0,
    marker_id: Annotated[int, typer.Option(help="ArUco id (DICT_4X4_50) on the workpiece.")] = 0,
    marker_size: Annotated[
        float, typer.Option(help="Side of the black marker square (m).")
    ] = 0.07,
    tool: Annotated[
        str, typer.Option(help=f"Tool in the tool arm: none, one of {', '.join(TOOLS)}, or "
                          "the tool of --tool-spec.")
    ] = "none",
    width: Annotated[int, typer.Option(help="Image width (pixels).")] = 1280,
    height: Annotated[int, typer.Option(help="Image height (pixels).")] = 960,
    noise: Annotated[
        float, typer.Option(help="Sensor noise std (grey levels of 255); 0 = clean render.")
    ] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of the sensor noise.")] = 0,
    look: Annotated[
        bool,
        typer.Option(help="Swing the arms out of the view for the picture (look pose)."),
    ] = False,
    output: Annotated[
        Path, typer.Option(help="Where to write the annotated head-camera image (PNG).")
    ] = Path("perceive.png"),
    tool_spec: Annotated[
        Path | None,
        typer.Option("--tool-spec", metavar="FILE",
                     help="Tool spec file of a tool of your own (docs/tools.md)."),
    ] = None,
) -> None:
    """Render the head camera, detect the workpiece marker, compare with the true P."""
    import imageio.v3 as iio
    import numpy as np
    from rich.console import Console

    from tooluse._atomic import atomic_path
    from tooluse.frames import yaw_pose
    from tooluse.perception.aruco import _cv2, draw_detection
    from tooluse.perception.perceive import (
        look_joint_positions,
        marker_scene_options,
        perceive_action_point,
        true_action_point,
    )
    from tooluse.sim.scene import build_scene

    _cv2()  # fail before building anything when OpenCV is missing
    check_output_path(output, what="--output", suffixes=(".png",))
    from tooluse.cli.sim import resolve_tool_option

    held = resolve_tool_option(None if tool == "none" else tool, tool_spec)
    if noise < 0:
        raise ValidationError(f"--noise must be >= 0 grey levels, got {noise!r}")
    check_seed("--seed", seed)
    pose = yaw_pose(list(action_point), math.radians(yaw))
    scene = build_scene(
        held,
        action_point=pose,
        options=marker_scene_options(marker_id=marker_id, marker_size=marker_size),
    )
    rng = np.random.default_rng(seed) if noise > 0 else None
    found, info = perceive_action_point(
        scene, marker_id, rng, marker_size=marker_size, width=width, height=height,
        noise_std=noise, return_image=True,
        joint_positions=look_joint_positions() if look else None,
    )
    truth = true_action_point(scene)
    dp, da = found.distance_to(truth)
    console = Console(soft_wrap=True)
    yaw_found = math.degrees(found.rotation.as_euler("xyz")[2])
    yaw_true = math.degrees(truth.rotation.as_euler("xyz")[2])
    for label, p, y in (("true P    ", truth, yaw_true), ("detected P", found, yaw_found)):
        xyz = ", ".join(f"{v:+.4f}" for v in p.position)
        console.print(f"{label}: xyz [{xyz}] m, yaw {y:+.2f} deg", highlight=False)
    console.print(
        f"error      : {dp * 1000:.2f} mm, {math.degrees(da):.3f} deg; reprojection "
        f"{info['reprojection_error_px']:.3f} px; render {info['render_time_s'] * 1000:.0f} ms"
        f" + detect {info['detect_time_s'] * 1000:.0f} ms"
    )
    camera = info["camera_model"]
    detection = info["detection"]
    annotated = draw_detection(info["image"], camera, detection, truth=truth)
    with atomic_path(output) as tmp:
        iio.imwrite(tmp, annotated, extension=".png")
    console.print(f"annotated image: {output}", markup=False)
