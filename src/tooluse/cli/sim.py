"""``tooluse sim run | teach | render | info | tool list | show | new | check``: the simulated
Baxter, from the command line.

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

tool_app = typer.Typer(name="tool", help="Tool spec files: list the built-in ones, show one, "
                       "start a new one, check one.", no_args_is_help=True)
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
    from tooluse._schema import TOOLS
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
    record = model.metadata.get("tool_spec")
    if tool_spec is None and isinstance(record, dict) and model.tool not in TOOLS:
        raise ValidationError(
            f"the model was made with the tool spec of {model.tool!r} from "
            f"{str(record.get('source') or '?')[:200]!r}; the simulator needs it: pass it "
            "with --tool-spec FILE"
        )
    tool = resolve_tool_option(model.tool, tool_spec, what="the model's tool")
    check_recorded_spec(model.metadata.get("tool_spec"), tool, tool_spec, "the model")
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


def check_recorded_spec(record: Any, spec: Any, tool_spec: Path | None, what: str) -> None:
    """A model or plan that records the tool spec it was made with (``metadata
    ["tool_spec"]``: name and digest) runs only with that spec: ``spec`` (from --tool-spec,
    or the built-in tool of that name) must have the recorded digest. Files that record no
    spec (older ones) are not checked."""
    from tooluse.sim.toolspec import tool_spec_digest

    if not isinstance(record, dict) or not isinstance(record.get("digest"), str):
        return
    digest = tool_spec_digest(spec)
    if digest == record["digest"]:
        return
    source = str(record.get("source") or "?")[:200]
    taught = (f"{what} was made with the tool spec of {record.get('name')!r} from {source!r} "
              f"(digest {record['digest'][:12]})")
    if tool_spec is None:
        raise ValidationError(
            f"{taught}, not the built-in {spec.name!r} (digest {digest[:12]}); pass that spec "
            "with --tool-spec FILE"
        )
    raise ValidationError(
        f"{taught}, but --tool-spec {str(tool_spec)!r} describes another tool (digest "
        f"{digest[:12]}); pass the spec it was made with (or teach and learn again)"
    )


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
    keep_failed: Annotated[bool, typer.Option(
        "--keep-failed",
        help="Write the demonstration even when the teacher's own run fails (marked a "
             "failed demonstration in its metadata; tooluse learn refuses it without "
             "--allow-failed).")] = False,
) -> None:
    """Record a kinesthetic demonstration (scripted or human-like) on the simulated Baxter.

    Exit code 0 when the teacher's run succeeds (the demonstration is written), 1 when it
    fails (nothing written unless --keep-failed; the human teacher fails only when every
    draw up to its max_redraws failed), 2 for bad input.
    """
    from tooluse._schema import check_arm
    from tooluse.errors import DemonstrationError, UnreachableError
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
        if keep_failed:
            raise ValidationError(f"--keep-failed is for one demonstration, got --demos {demos}")
        _teach_many(spec, output, action_point, yaw, tool_arm, seed, execution, demos, human)
        return
    check_output_path(output, what="-o")
    if action_point is None:
        p = teacher.seen_action_point(spec, tool_arm)
    else:
        p = _pose(action_point, yaw)
    console = _console()
    try:
        if human is not None:
            from tooluse.sim.human_teacher import human_teach

            demo = human_teach(spec, p, tool_arm=tool_arm, seed=seed, params=human,
                               execution=execution, keep_failed=keep_failed)
        else:
            demo = teacher.teach(spec, p, tool_arm=tool_arm, seed=seed, speed=speed,
                                 execution=execution, keep_failed=True)
    except (DemonstrationError, UnreachableError) as exc:
        # the teacher's own run failed before there was a demonstration to keep
        kept = " (nothing to keep with --keep-failed)" if keep_failed else ""
        console.print(f"teacher run: failed: {' '.join(str(exc).split())}; no demonstration "
                      f"written{kept}", highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(1) from exc
    failure = teacher_failure(demo)
    if failure is not None and not keep_failed:
        console.print(f"teacher run: failed: {failure}; no demonstration written (pass "
                      "--keep-failed to write it all the same, marked a failed "
                      "demonstration)", highlight=False, markup=False, soft_wrap=True)
        _print_human(console, demo)
        raise typer.Exit(1)
    if failure is not None:
        import dataclasses

        from tooluse.demo import FAILED_DEMONSTRATION_KEY

        demo = dataclasses.replace(demo, metadata={
            **demo.metadata,
            FAILED_DEMONSTRATION_KEY: {"reason": failure, "kept": "--keep-failed"}})
    demo.to_parquet(output)
    duration = float(demo.times[-1] - demo.times[0])
    marked = " (marked a failed demonstration)" if failure is not None else ""
    console.print(f"demonstration of {spec.name} ({duration:.1f} s, {len(demo.times)} samples) "
                  f"written to {output}{marked}", highlight=False, markup=False)
    console.print(f"teacher run: {'success' if failure is None else 'failed: ' + failure}",
                  highlight=False, markup=False, soft_wrap=True)
    _print_human(console, demo)
    if failure is not None:
        raise typer.Exit(1)


def teacher_failure(demo: Any) -> str | None:
    """Why the teacher's own run of ``demo`` failed (the monitor's verdict, or the careful
    teacher's clearances broken under the collision-aware execution), or None."""
    meta = demo.metadata if isinstance(demo.metadata, dict) else {}
    monitor = meta.get("monitor") or {}
    if monitor and not monitor.get("success"):
        return str(monitor.get("failure_reason"))
    kept = meta.get("human_clearance") or {}
    if kept and not kept.get("kept", True) and meta.get("teacher_execution") == "aware":
        from tooluse.sim.teacher import CLEARANCE_ADVICE

        broken = "; ".join(kept.get("violations") or [])
        return f"clearance: {broken}. {CLEARANCE_ADVICE}"
    return None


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
    spec_file: Annotated[Path, typer.Argument(
        metavar="FILE", help="Tool spec (.toml, .json), or a built-in tool's name.")],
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

    Beyond the press check it checks that the grasp, the press and the tip lie on the tool,
    that the two grippers keep the teacher's clearance at the press, the tool's mass against
    Baxter's payload (2.2 kg) and that Baxter reaches the use and press poses at the seen
    action point; sizes outside a hand tool's range are warned about. Every finding names
    the spec's field to change.

    Exit code 0 when the spec is sound (warnings do not count), 1 when a check finds a
    problem, 2 for a spec that does not validate (the message names the field).
    """
    from tooluse._textfile import exists
    from tooluse.sim.tool_check import check_tool, render_tool
    from tooluse.sim.tools import TOOL_SPECS
    from tooluse.sim.toolspec import load_tool_spec

    name = str(spec_file)
    if name in TOOL_SPECS and not exists(spec_file):  # a built-in tool by its name
        spec = TOOL_SPECS[name]
        default_out = Path(f"{name}.png")
    else:
        spec = load_tool_spec(spec_file)
        default_out = spec_file.with_suffix(".png")
    console = _console()
    result = check_tool(spec)
    out = output if output is not None else default_out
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
                  f"{_length(spec.hover_height)} above P; extent about the button "
                  f"{_length(result.radius)}", highlight=False, soft_wrap=True)
    surf = result.surface
    console.print(f"  on the tool: grasp {_length(surf['grasp'])}, press {_length(surf['press'])}"
                  f", tip {_length(surf['tip'])} from the nearest part (negative: inside)",
                  highlight=False, soft_wrap=True)
    gap = result.gripper_clearance
    console.print(f"  the two grippers: {_length(gap['press'])} apart at the press, "
                  f"{_length(gap['approach'])} at the approach via point", highlight=False,
                  soft_wrap=True)
    reach = ", ".join(f"{k} {v[0] * 1000:.1f} mm / {math.degrees(v[1]):.1f} deg"
                      for k, v in result.reach.items())
    console.print(f"  reach at the seen action point (IK error): {reach}", highlight=False,
                  soft_wrap=True)
    console.print(f"  picture: {out}", highlight=False)
    from rich.markup import escape

    for warning in result.warnings:
        console.print(f"[bold yellow]warning:[/] {escape(warning)}", highlight=False,
                      soft_wrap=True)
    for problem in result.problems:
        console.print(f"[bold red]problem:[/] {escape(problem)}", highlight=False,
                      soft_wrap=True)
    if not result.ok:
        raise typer.Exit(1)
    console.print("[bold green]ok[/]")


def _length(x: float) -> str:
    """A length in plausible units: mm below 1 m, m above."""
    return f"{x * 1000:.0f} mm" if abs(x) < 1.0 else f"{x:.2f} m"


@tool_app.command("list")
def tool_list() -> None:
    """The built-in tools: name, mass, length, press mode and description."""
    from tooluse.sim.tools import TOOL_SPECS

    console = _console()
    for name, spec in TOOL_SPECS.items():
        console.print(f"{name}: {spec.mass:.2f} kg, {spec.length * 1000:.0f} mm, "
                      f"{spec.press_mode} to press; {spec.description}", highlight=False,
                      markup=False, soft_wrap=True)


@tool_app.command("show")
def tool_show(
    name: Annotated[str, typer.Argument(metavar="NAME", help="A built-in tool.")],
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="Write the spec to this .toml file instead."),
    ] = None,
) -> None:
    """Print a built-in tool's spec file (or write it with -o)."""
    from tooluse._atomic import atomic_write_text
    from tooluse.sim.tools import builtin_spec_text

    text = builtin_spec_text(name)
    if output is None:
        typer.echo(text, nl=False)
        return
    check_output_path(output, what="-o", suffixes=(".toml",))
    atomic_write_text(output, text)
    _console().print(f"the spec of {name} written to {output}", highlight=False, markup=False)


@tool_app.command("new")
def tool_new(
    name: Annotated[str, typer.Argument(metavar="NAME", help="The new tool's name (a slug).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The new spec (.toml).")],
    like: Annotated[str, typer.Option(
        "--like", help="The built-in tool to start from (tooluse sim tool list).")] = "drill",
) -> None:
    """Write a commented starting point for a tool of your own: a built-in tool's spec under
    the new name (it validates as it is; edit it, then tooluse sim tool check)."""
    from tooluse._atomic import atomic_write_text
    from tooluse.sim.tools import new_spec_text

    text = new_spec_text(name, like)
    check_output_path(output, what="-o", suffixes=(".toml",))
    if output.exists():
        raise ValidationError(f"-o {str(output)!r} exists; tooluse sim tool new does not "
                              "replace a spec: pass a new file name")
    atomic_write_text(output, text)
    _console().print(f"a spec of {name!r} (from the built-in {like}) written to {output}; "
                     f"edit it, then: tooluse sim tool check {output}", highlight=False,
                     markup=False, soft_wrap=True)


__all__ = ["check_recorded_spec", "register", "resolve_tool_option", "sim_app",
           "teacher_failure", "tool_app"]
