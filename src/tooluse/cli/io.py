"""``tooluse import`` (Baxter bag -> Demonstration) and ``tooluse export`` (Plan -> Baxter)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from tooluse._paths import check_output_path
from tooluse.errors import ValidationError


def register(app: typer.Typer) -> None:
    app.command("import")(import_bag)
    app.command("export")(export)


@contextmanager
def _progress(label: str, enabled: bool) -> Iterator[Callable[[int, int], None] | None]:
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    with Progress(
        "[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
        TimeElapsedColumn(), transient=True,
    ) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=max(total, done))

        yield update


def import_bag(
    bag: Annotated[Path, typer.Argument(help="ROS 1 .bag file or ROS 2 bag folder.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Demonstration .parquet.")],
    tool: Annotated[str, typer.Option(
        help="Tool demonstrated: any lower-case name (glue-pen, drill, tacker, screwdriver).")],
    tool_arm: Annotated[str, typer.Option(help="Arm holding the tool: left or right.")],
    marker_id: Annotated[
        int | None, typer.Option(help="AR marker id of the action point (default: the only one).")
    ] = None,
    topic_map: Annotated[
        Path | None, typer.Option(help="JSON/TOML file renaming topics (see docs/rosbag.md).")
    ] = None,
    time_source: Annotated[
        str, typer.Option("--time", help="'header' (message stamps) or 'receive' (bag time).")
    ] = "header",
    camera_pose: Annotated[
        str | None,
        typer.Option(help="base_from_camera as x,y,z,qx,qy,qz,qw (default: from /tf_static)."),
    ] = None,
    action_point: Annotated[
        str | None,
        typer.Option(help="Fixed action point x,y,z,qx,qy,qz,qw in the base frame (no markers)."),
    ] = None,
    min_press: Annotated[
        float,
        typer.Option(help="Debounce (s): a cuff-button press shorter than this is not a "
                     "press (0: off)."),
    ] = 0.05,  # tooluse.io.rosbag.DEFAULT_MIN_PRESS (not imported: keeps the CLI start fast)
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
) -> None:
    """Read a Baxter recording into a Demonstration (.parquet) for `tooluse learn`."""
    from rich.console import Console

    from tooluse.io.rosbag import TopicMap, check_min_press, parse_pose, read_bag

    if time_source not in ("header", "receive"):
        raise ValidationError(f"--time must be 'header' or 'receive', got {time_source!r}")
    check_min_press(min_press)
    check_output_path(output, what="-o", inputs=[bag, topic_map])
    topics = TopicMap.from_file(topic_map) if topic_map is not None else None
    with _progress(f"reading {bag.name}", progress) as update:
        demo = read_bag(
            bag,
            tool=tool,
            tool_arm=tool_arm,
            marker_id=marker_id,
            topics=topics,
            time_source="header" if time_source == "header" else "receive",
            base_from_camera=parse_pose(camera_pose) if camera_pose else None,
            action_point=parse_pose(action_point) if action_point else None,
            progress=update,
            min_press=min_press,
        )
    demo.to_parquet(output)
    active = {a: float(r.activation.mean()) for a, r in demo.arms.items()}
    console = Console(markup=False)  # paths are printed as they are
    console.print(
        f"{bag} -> {output}: {demo.n_samples} samples over {demo.duration:.2f} s; active "
        f"left {100 * active['left']:.0f} %, right {100 * active['right']:.0f} %",
        highlight=False, soft_wrap=True,
    )
    blips = demo.metadata.get("ignored_button_blips", [])
    if blips:
        listed = ", ".join(
            f"{b['kind']} on {b['topic']} at {b['t']:.3f} s ({1000 * b['duration']:.0f} ms)"
            for b in blips
        )
        console.print(
            f"ignored {len(blips)} cuff-button blip(s) shorter than {min_press:g} s "
            f"(--min-press): {listed}",
            highlight=False, soft_wrap=True, markup=False,
        )


def export(
    plan_file: Annotated[Path, typer.Argument(help="Plan .parquet (from `tooluse plan`).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="plan.bag, plan.csv or a folder")],
    ros2: Annotated[bool, typer.Option(help="Write a ROS 2 bag folder instead of ROS 1.")] = False,
    storage: Annotated[str, typer.Option(help="ROS 2 storage: sqlite3 or mcap.")] = "sqlite3",
    poses_only: Annotated[
        bool, typer.Option(help="PoseStamped targets on /tooluse/{arm}/ee_target, no IK.")
    ] = False,
    rate: Annotated[
        float | None, typer.Option(help="Resample at this rate (Hz); default: plan samples.")
    ] = None,
    start_time: Annotated[
        float | None, typer.Option(help="Bag time of the first command (s since epoch).")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
    trajectory: Annotated[bool, typer.Option(
        help="With --ros2: JointTrajectory + FollowJointTrajectory goals (docs/ros2.md).")
    ] = False,
    joint_names: Annotated[str | None, typer.Option(
        help="--trajectory: 7 joint names, '{arm}' for the arm (default left_s0..left_w2).")
    ] = None,
    max_acceleration: Annotated[float | None, typer.Option(
        help="--trajectory: joint acceleration bound, rad/s^2 in (0, 1e6] (default 20).")
    ] = None,
) -> None:
    """Write a Plan for a real Baxter: a command bag, or a joint_recorder.py CSV."""
    from rich.console import Console

    from tooluse.io.export import export_plan
    from tooluse.plan import Plan

    check_output_path(output, what="-o", inputs=[plan_file], folder=ros2)
    plan = Plan.from_parquet(plan_file)
    if trajectory:
        from tooluse.cli.share import export_trajectory

        export_trajectory(plan, plan_file, output, ros2=ros2, storage=storage, rate=rate,
                          start_time=start_time, joint_names=joint_names,
                          max_acceleration=max_acceleration, progress=progress,
                          poses_only=poses_only)
        return
    with _progress("solving IK" if not poses_only else "writing", progress) as update:
        out = export_plan(plan, output, ros2=ros2, storage=storage, poses_only=poses_only,
                          rate=rate, start_time=start_time, progress=update)
    what = "pose targets" if poses_only else "joint commands"
    Console(markup=False).print(f"{plan_file} -> {out} ({what}, {plan.duration:.2f} s)",
                                highlight=False)
