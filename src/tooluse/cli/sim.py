"""``tooluse sim run | teach | render``: the simulated Baxter from the command line.

Thin commands over :mod:`tooluse.sim`; user errors are
:class:`~tooluse.errors.ToolUseError` and end in one line (exit 2).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from tooluse._paths import check_output_path
from tooluse.errors import ValidationError

sim_app = typer.Typer(
    name="sim",
    help="Run, teach and render on the simulated Baxter (MuJoCo).",
    no_args_is_help=True,
)

ActionPoint = Annotated[
    tuple[float, float, float] | None,
    typer.Option("--action-point", help="Action point P: X Y Z in Baxter's base frame (m)."),
]
Yaw = Annotated[float, typer.Option("--yaw", help="Rotation of P about the base z axis (deg).")]
Execution = Annotated[
    str,
    typer.Option(
        help="'aware' (collision-aware IK, demonstrated posture, return that follows the "
        "tool, plan checked before moving) or 'paper' (plain IK, base-frame return)."
    ),
]


def register(app: typer.Typer) -> None:
    app.add_typer(sim_app, name="sim")


def _console() -> Any:
    from rich.console import Console

    return Console()


def _pose(xyz: tuple[float, float, float], yaw_deg: float) -> Any:
    from tooluse.frames import yaw_pose

    if not all(math.isfinite(v) for v in (*xyz, yaw_deg)):
        raise ValidationError(f"--action-point and --yaw must be finite, got {xyz} / {yaw_deg}")
    return yaw_pose(xyz, math.radians(yaw_deg))


def _check_tool(tool: str) -> str:
    from tooluse._schema import TOOLS

    if tool not in TOOLS:
        raise ValidationError(f"--tool must be one of {list(TOOLS)}, got {tool!r}")
    return tool


@sim_app.command("run")
def run(
    model_path: Annotated[Path, typer.Argument(metavar="MODEL.json", help="A learned model.")],
    action_point: ActionPoint = None,
    yaw: Yaw = 0.0,
    video: Annotated[
        Path | None, typer.Option("--video", help="Write a video (.mp4 or .gif).")
    ] = None,
    episode_path: Annotated[
        Path | None, typer.Option("--episode", help="Write the episode (.parquet).")
    ] = None,
    method: Annotated[
        str | None, typer.Option(help="Replay method (default: the model's).")
    ] = None,
    duration_scale: Annotated[float, typer.Option(help="Scale motion durations.")] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the run.")] = 0,
    execution: Execution = "aware",
) -> None:
    """Plan MODEL for P, execute it on the simulated Baxter and print the stage outcome.

    Exit code 0 when the run succeeds, 1 when a stage fails (2 for bad input).
    """
    from tooluse.errors import UnreachableError
    from tooluse.model import ToolUseModel
    from tooluse.sim.executor import ExecutorOptions, execute
    from tooluse.sim.monitor import Outcome, evaluate
    from tooluse.sim.scene import build_scene

    options = ExecutorOptions.for_execution(execution)

    if action_point is None:
        raise ValidationError("--action-point X Y Z is required (metres, base frame)")
    p = _pose(action_point, yaw)
    if episode_path is not None:
        check_output_path(episode_path, what="--episode", inputs=[model_path, video])
    if video is not None:
        check_output_path(video, what="--video", inputs=[model_path], suffixes=(".mp4", ".gif"))
    model = ToolUseModel.load(model_path)
    scene = build_scene(model.tool, model.tool_arm, p)
    starts = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    plan = model.plan(p, starts, duration_scale, method=method,
                      return_rule="base" if execution == "paper" else None)
    console = _console()
    episode = None
    try:
        episode = execute(scene, plan, seed=seed, options=options)
    except UnreachableError as exc:
        outcome = Outcome.unreachable(str(exc), getattr(exc, "reason", "unreachable"))
    else:
        outcome = evaluate(episode, scene.tool_spec)
    _print_outcome(console, outcome, plan.method)
    if episode is not None and episode_path is not None:
        episode.to_parquet(episode_path)
        console.print(f"episode written to {episode_path}", markup=False)
    if episode is not None and video is not None:
        from tooluse.sim.render import render_episode

        render_episode(scene, episode, video)
        console.print(f"video written to {video}", markup=False)
    if not outcome.success:
        raise typer.Exit(1)


def _print_outcome(console: Any, outcome: Any, method: str) -> None:
    from rich.table import Table

    table = Table(title=f"simulated run ({method})")
    table.add_column("stage")
    table.add_column("result")
    for stage, ok in outcome.stages.items():
        table.add_row(stage, "[green]ok[/]" if ok else "[red]failed[/]")
    console.print(table)
    if outcome.success:
        console.print("[bold green]success[/]")
    else:
        console.print(f"[bold red]failed:[/] {outcome.failure_reason}", highlight=False)
    if getattr(outcome, "message", ""):
        console.print(outcome.message, highlight=False, soft_wrap=True, markup=False)
    for key, value in dict(outcome.details).items():
        console.print(f"  {key}: {value:.4g}", highlight=False)


@sim_app.command("teach")
def teach(
    tool: Annotated[str, typer.Option("--tool", help="glue-pen, drill or tacker.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Demonstration (.parquet).")],
    action_point: ActionPoint = None,
    yaw: Yaw = 0.0,
    tool_arm: Annotated[str, typer.Option(help="Arm holding the tool.")] = "right",
    seed: Annotated[int, typer.Option(help="Seed of the teacher's variation.")] = 0,
    speed: Annotated[float, typer.Option(help="Teacher speed factor.")] = 1.0,
    execution: Execution = "aware",
) -> None:
    """Record a scripted kinesthetic demonstration on the simulated Baxter."""
    from tooluse._schema import check_arm
    from tooluse.sim import teacher

    _check_tool(tool)
    check_arm("--tool-arm", tool_arm)
    check_output_path(output, what="-o")
    if action_point is None:
        p = teacher.seen_action_point(tool, tool_arm)
    else:
        p = _pose(action_point, yaw)
    demo = teacher.teach(tool, p, tool_arm=tool_arm, seed=seed, speed=speed, execution=execution)
    demo.to_parquet(output)
    console = _console()
    duration = float(demo.times[-1] - demo.times[0])
    console.print(f"demonstration of {tool} ({duration:.1f} s, {len(demo.times)} samples) "
                  f"written to {output}", highlight=False, markup=False)
    monitor = demo.metadata.get("monitor") if isinstance(demo.metadata, dict) else None
    if monitor:
        reason = monitor.get("failure_reason")
        verdict = "success" if monitor.get("success") else f"failed: {reason}"
        console.print(f"teacher run: {verdict}", highlight=False)


@sim_app.command("render")
def render(
    output: Annotated[Path, typer.Option("-o", "--output", help="Image file (.png).")],
    tool: Annotated[
        str | None, typer.Option("--tool", help="glue-pen, drill, tacker (default: none).")
    ] = None,
    action_point: ActionPoint = None,
    yaw: Yaw = 0.0,
    tool_arm: Annotated[str, typer.Option(help="Arm holding the tool.")] = "right",
    camera: Annotated[str, typer.Option(help="head_camera or side_camera.")] = "head_camera",
    width: Annotated[int, typer.Option(help="Image width (px).")] = 640,
    height: Annotated[int, typer.Option(help="Image height (px).")] = 480,
) -> None:
    """Render the scene at its start (the tool in hand, arms at neutral) to a PNG."""
    from tooluse._schema import check_arm
    from tooluse.sim.render import save_frame
    from tooluse.sim.scene import build_scene

    if tool is not None:
        _check_tool(tool)
    check_arm("--tool-arm", tool_arm)
    check_output_path(output, what="-o", suffixes=(".png",))
    p = _pose(action_point, yaw) if action_point is not None else None
    scene = build_scene(tool, tool_arm, p)
    save_frame(scene, output, camera, width, height)
    _console().print(f"{camera} view written to {output}", highlight=False, markup=False)


__all__ = ["register", "sim_app"]
