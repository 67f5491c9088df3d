"""``tooluse sim run | teach | render | info | tool check``: the simulated Baxter, from the
command line.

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
        "tool, plan checked before moving and replanned where it cannot be tracked), "
        "'aware-noreplan' (the same without replanning) or 'paper' (plain IK, base-frame "
        "return)."
    ),
]


TeacherName = Annotated[
    str,
    typer.Option("--teacher", help="Who demonstrates: 'scripted' (the script, as in the paper) "
                 "or 'human' (a person's variability: docs/teacher.md)."),
]
TeacherLevel = Annotated[
    str | None,
    typer.Option("--level", help="Human teacher: 'low', 'typical' (default) or 'high'."),
]
TeacherConfig = Annotated[
    Path | None,
    typer.Option("--teacher-config", metavar="FILE",
                 help="Human teacher: a TOML file of parameters (docs/teacher.md)."),
]


def resolve_teacher_option(teacher: str, level: str | None, config: Path | None) -> Any:
    """The human teacher's parameters for ``--teacher human``, None for ``scripted``."""
    if teacher not in ("scripted", "human"):
        raise ValidationError(f"--teacher must be 'scripted' or 'human', got {teacher!r}")
    if teacher == "scripted":
        if level is not None or config is not None:
            raise ValidationError("--level and --teacher-config are for --teacher human; the "
                                  "scripted teacher has no parameters")
        return None
    from tooluse.sim.human_teacher import LEVELS, resolve_teacher_params

    if level is not None and level not in LEVELS:
        raise ValidationError(f"--level must be one of {list(LEVELS)}, got {level!r}")
    return resolve_teacher_params(level, config)


ToolSpecFile = Annotated[
    Path | None,
    typer.Option("--tool-spec", metavar="FILE",
                 help="Tool spec file (.toml or .json) of a tool of your own (docs/tools.md)."),
]

tool_app = typer.Typer(name="tool", help="Tool spec files: check one.", no_args_is_help=True)
sim_app.add_typer(tool_app, name="tool")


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


def resolve_tool_option(
    tool: str | None, tool_spec: Path | None, what: str = "--tool"
) -> Any | None:
    """The one :class:`~tooluse.sim.toolspec.ToolSpec` named by ``--tool`` and/or
    ``--tool-spec`` (None when neither is given). A tool without a built-in spec needs
    ``--tool-spec``; when both are given, the spec must describe that tool."""
    from tooluse._schema import TOOLS, check_tool
    from tooluse.sim.tools import check_not_builtin, resolve_tool
    from tooluse.sim.toolspec import load_tool_spec

    if tool is not None:
        check_tool(what, tool)
    if tool_spec is not None:
        spec = check_not_builtin(load_tool_spec(tool_spec), "--tool-spec")
        if tool is not None and spec.name != tool:
            raise ValidationError(
                f"--tool-spec {str(tool_spec)!r} describes the tool {spec.name!r}, but {what} "
                f"is {tool!r}; pass the spec of {tool!r}"
            )
        return spec
    if tool is None:
        return None
    if tool not in TOOLS:
        raise ValidationError(
            f"the simulator has no spec for the tool {tool!r} ({what}); it knows "
            f"{list(TOOLS)} by name. Describe {tool!r} in a tool spec file (docs/tools.md) "
            "and pass it with --tool-spec FILE"
        )
    return resolve_tool(tool)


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
    tool_spec: ToolSpecFile = None,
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
    tool = resolve_tool_option(model.tool, tool_spec, what="the model's tool")
    scene = build_scene(tool, model.tool_arm, p)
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
    if episode is not None:
        _print_replanning(console, episode)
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


def _print_replanning(console: Any, episode: Any) -> None:
    """One line per joint-space transit the executor replanned the plan with."""
    check = (episode.metadata.get("execution") or {}).get("plan_check") or {}
    for tr in check.get("transits", []):
        console.print(
            f"replanned: the {tr['arm']} arm's step {tr['step']} moves in joint space from "
            f"t={tr['t_start']:.2f} s to t={tr['t_end']:.2f} s of the plan (a collision-free "
            f"path of {len(tr['waypoints'] or [])} waypoints, {tr['delay']:.2f} s slower)",
            highlight=False, markup=False, soft_wrap=True,
        )


@sim_app.command("teach")
def teach(
    output: Annotated[Path, typer.Option("-o", "--output", help="Demonstration (.parquet).")],
    tool: Annotated[
        str | None,
        typer.Option("--tool", help="glue-pen, drill or tacker (or the name in --tool-spec)."),
    ] = None,
    tool_spec: ToolSpecFile = None,
    action_point: ActionPoint = None,
    yaw: Yaw = 0.0,
    tool_arm: Annotated[str, typer.Option(help="Arm holding the tool.")] = "right",
    seed: Annotated[int, typer.Option(help="Seed of the teacher's variation.")] = 0,
    speed: Annotated[float, typer.Option(help="Teacher speed factor.")] = 1.0,
    execution: Execution = "aware",
    demos: Annotated[int, typer.Option(
        help="Several demonstrations (different action points, seeds, speeds; 1 to 50): -o "
             "is a directory, demonstration 0 is the one of --demos 1.")] = 1,
    teacher_name: TeacherName = "scripted",
    level: TeacherLevel = None,
    teacher_config: TeacherConfig = None,
) -> None:
    """Record a kinesthetic demonstration (scripted or human-like) on the simulated Baxter."""
    from tooluse._schema import check_arm
    from tooluse.sim import teacher

    spec = resolve_tool_option(tool, tool_spec)
    if spec is None:
        raise ValidationError("pass --tool NAME (glue-pen, drill, tacker) or --tool-spec FILE")
    check_arm("--tool-arm", tool_arm)
    human = resolve_teacher_option(teacher_name, level, teacher_config)
    if human is not None and speed != 1.0:
        raise ValidationError(f"--speed is the scripted teacher's, got {speed} with --teacher "
                              "human; set the human teacher's speed in --teacher-config")
    if human is not None and (isinstance(seed, bool) or seed < 0):
        raise ValidationError(f"--seed must be >= 0 for the human teacher, got {seed}")
    if demos != 1:
        _teach_many(spec, output, action_point, yaw, tool_arm, seed, execution, demos, human)
        return
    check_output_path(output, what="-o")
    if action_point is None:
        p = teacher.seen_action_point(spec, tool_arm)
    else:
        p = _pose(action_point, yaw)
    if human is not None:
        from tooluse.sim.human_teacher import human_teach

        demo = human_teach(spec, p, tool_arm=tool_arm, seed=seed, params=human,
                           execution=execution)
    else:
        demo = teacher.teach(spec, p, tool_arm=tool_arm, seed=seed, speed=speed,
                             execution=execution)
    demo.to_parquet(output)
    console = _console()
    duration = float(demo.times[-1] - demo.times[0])
    console.print(f"demonstration of {spec.name} ({duration:.1f} s, {len(demo.times)} samples) "
                  f"written to {output}", highlight=False, markup=False)
    monitor = demo.metadata.get("monitor") if isinstance(demo.metadata, dict) else None
    if monitor:
        reason = monitor.get("failure_reason")
        verdict = "success" if monitor.get("success") else f"failed: {reason}"
        console.print(f"teacher run: {verdict}", highlight=False)
    _print_human(console, demo)


def _print_human(console: Any, demo: Any) -> None:
    meta = demo.metadata.get("human_teacher") if isinstance(demo.metadata, dict) else None
    if not isinstance(meta, dict):
        return
    intent = meta.get("intent") or {}
    console.print(
        f"human teacher ({meta.get('label')}): seed {meta.get('draw_seed')} after "
        f"{meta.get('redraws')} redraw(s); {intent.get('corrections', 0)} correction(s), "
        f"{intent.get('presses_given', 1)} press(es) for {intent.get('presses_meant', 1)}",
        highlight=False, markup=False)


def _teach_many(tool: Any, output: Path, action_point: Any, yaw: float, tool_arm: str,
                seed: int, execution: str, demos: int, human: Any = None) -> None:
    from tooluse.sim.teach_many import MAX_SEED, check_demo_count, teach_many_to

    check_demo_count("--demos", demos)
    if not 0 <= seed <= MAX_SEED:
        raise ValidationError(f"--seed must be an integer in [0, {MAX_SEED}], got {seed}")
    if output.suffix.lower() == ".parquet":
        raise ValidationError(f"with --demos {demos}, -o is a directory, got {str(output)!r}")
    # the folder's path (not a file, nor under one) and the longest file name it gets;
    # demonstrations are only added to it, none replaced
    check_output_path(output / f"{tool.name}-{demos - 1}.parquet", what=f"-o (--demos {demos})")
    seen = None if action_point is None else _pose(action_point, yaw)
    paths = teach_many_to(output, tool, demos, tool_arm=tool_arm, seed=seed,
                          execution=execution, seen=seen, teacher=human)
    console = _console()
    for p in paths:
        console.print(f"wrote {p}", highlight=False)
        if human is not None:
            from tooluse.demo import Demonstration

            _print_human(console, Demonstration.from_parquet(p))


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
    tool_spec: ToolSpecFile = None,
) -> None:
    """Render the scene at its start (the tool in hand, arms at neutral) to a PNG."""
    from tooluse._schema import check_arm
    from tooluse.sim.render import save_frame
    from tooluse.sim.scene import build_scene

    spec = resolve_tool_option(tool, tool_spec)
    check_arm("--tool-arm", tool_arm)
    check_output_path(output, what="-o", suffixes=(".png",))
    p = _pose(action_point, yaw) if action_point is not None else None
    scene = build_scene(spec, tool_arm, p)
    save_frame(scene, output, camera, width, height)
    _console().print(f"{camera} view written to {output}", highlight=False, markup=False)


@sim_app.command("info")
def info() -> None:
    """What the simulator runs on here: versions, the renderer, the compiled pair queries
    (tooluse.sim.native) and the machine (for bug reports and comparing machines)."""
    import os
    import platform
    import sys
    from importlib import metadata

    from rich.table import Table

    from tooluse.sim import native

    def version(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    table = Table(title="tooluse sim info")
    table.add_column("what")
    table.add_column("value")
    table.add_row("python", f"{platform.python_version()} ({sys.executable})")
    for name in ("tooluse", "mujoco", "mink", "daqp", "numpy", "scipy"):
        table.add_row(name, version(name))
    table.add_row("machine", f"{platform.machine()}, {os.cpu_count()} cores, "
                  f"{platform.processor() or platform.platform()}")
    table.add_row("renderer (MUJOCO_GL)", os.environ.get("MUJOCO_GL", "(unset: MuJoCo's default)"))
    table.add_row("compiled pair queries", native.status())
    table.add_row("their cache", str(native.cache_dir()))
    _console().print(table)


@tool_app.command("check")
def tool_check(
    spec_file: Annotated[Path, typer.Argument(metavar="FILE", help="Tool spec (.toml, .json).")],
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="Picture of the tool at its grasp (.png); "
                     "default: FILE with .png."),
    ] = None,
    width: Annotated[int, typer.Option(help="Image width (px).")] = 960,
    height: Annotated[int, typer.Option(help="Image height (px).")] = 480,
) -> None:
    """Validate a tool spec, compile it, press its button with a free gripper and render it
    beside the gripper at its grasp.

    Exit code 0 when the spec is sound, 1 when the press check finds a problem, 2 for a spec
    that does not validate (the message names the field).
    """
    from tooluse.sim.tool_check import check_tool, render_tool
    from tooluse.sim.toolspec import load_tool_spec

    spec = load_tool_spec(spec_file)
    console = _console()
    result = check_tool(spec)
    out = output if output is not None else spec_file.with_suffix(".png")
    if out.suffix.lower() != ".png":
        raise ValidationError(f"-o {str(out)!r} must be a .png file")
    render_tool(spec, out, width, height)
    console.print(f"tool spec {str(spec_file)!r}: tool {spec.name!r} ({spec.press_mode} to "
                  f"press), {spec.mass:.3f} kg, {len(spec.parts)} parts", highlight=False,
                  soft_wrap=True)
    console.print(f"  compiles in MuJoCo: yes (compiled mass {result.mass:.3f} kg)",
                  highlight=False)
    console.print(f"  press check: button travel {result.max_travel * 1000:.1f} mm pressed "
                  f"(threshold {spec.press_threshold * 1000:.1f}), "
                  f"{max(result.final_travel, 0.0) * 1000:.1f} mm released "
                  f"(threshold {spec.release_threshold * 1000:.1f}), "
                  f"{result.approach_contacts} contacts on the way in", highlight=False,
                  soft_wrap=True)
    console.print(f"  tip in use: {math.degrees(result.tip_tilt):.1f} deg from P's -z, "
                  f"{spec.hover_height * 1000:.0f} mm above P; extent about the button "
                  f"{result.radius * 1000:.0f} mm", highlight=False, soft_wrap=True)
    console.print(f"  picture: {out}", highlight=False)
    for problem in result.problems:
        console.print(f"[bold red]problem:[/] {problem}", highlight=False, soft_wrap=True)
    if not result.ok:
        raise typer.Exit(1)
    console.print("[bold green]ok[/]")


__all__ = ["register", "resolve_tool_option", "sim_app", "tool_app"]
