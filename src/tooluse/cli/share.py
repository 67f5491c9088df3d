"""``tooluse export-dataset`` (-> LeRobot dataset) and ``tooluse import-dataset`` (<-)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from tooluse._paths import check_output_path
from tooluse.errors import ValidationError

if TYPE_CHECKING:
    from tooluse.plan import Plan


def register(app: typer.Typer) -> None:
    app.command("export-dataset")(export_dataset)
    app.command("import-dataset")(import_dataset)


def export_dataset(
    sources: Annotated[list[Path], typer.Argument(
        help="Demonstration .parquet files, *.episode.parquet runs, or folders holding them "
             "(e.g. a `tooluse experiment` results folder).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Dataset folder to write.")],
    fps: Annotated[int | None, typer.Option(
        help="Frame rate (Hz); default: the first source's sample rate.")] = None,
    state: Annotated[str, typer.Option(
        help="observation.state: 'joints' (14 joints + 2 grippers), 'pose' (both hand poses "
             "+ 2 grippers) or 'auto' (joints when every source has them).")] = "auto",
    dtype: Annotated[str, typer.Option(
        help="Float features: 'float32' (what LeRobot policies use) or 'float64' (exact).")
    ] = "float32",
    video: Annotated[bool, typer.Option(
        help="Render the head camera of every simulated episode into an MP4.")] = False,
    video_size: Annotated[str, typer.Option(help="Video width x height.")] = "320x240",
) -> None:
    """Write demonstrations and simulated runs as a LeRobot dataset (v3.0), one episode each."""
    from rich.console import Console

    from tooluse.io.lerobot import dataset_summary
    from tooluse.io.lerobot import export_dataset as export

    if state not in ("auto", "joints", "pose"):
        raise ValidationError(f"--state must be 'auto', 'joints' or 'pose', got {state!r}")
    if dtype not in ("float32", "float64"):
        raise ValidationError(f"--dtype must be 'float32' or 'float64', got {dtype!r}")
    try:
        w, h = (int(v) for v in video_size.lower().split("x"))
    except ValueError as exc:
        raise ValidationError(f"--video-size must be WIDTHxHEIGHT, got {video_size!r}") from exc
    out = export(sources, output, fps=fps, state=state, dtype=dtype,  # type: ignore[arg-type]
                 video=video, video_size=(w, h))
    s = dataset_summary(out)
    Console().print(f"{out}: LeRobot v3.0 dataset, {s['episodes']} episode(s), {s['frames']} "
                    f"frames at {s['fps']} Hz", highlight=False)


def import_dataset(
    dataset: Annotated[Path, typer.Argument(help="LeRobot dataset folder (v3.x).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Demonstration .parquet.")],
    episode: Annotated[int, typer.Option(help="Episode index to read.")] = 0,
    mapping: Annotated[Path | None, typer.Option(
        help="TOML file mapping the dataset's features (see docs/lerobot.md); not needed for "
             "a dataset written by `tooluse export-dataset`.")] = None,
) -> None:
    """Read one episode of a LeRobot dataset into a Demonstration (.parquet) for `tooluse learn`."""
    from rich.console import Console

    from tooluse.io.lerobot import DatasetMapping, read_episode

    check_output_path(output, what="-o", inputs=[dataset, mapping])
    m = DatasetMapping.from_file(mapping) if mapping is not None else None
    demo = read_episode(dataset, episode, m)
    demo.to_parquet(output)
    Console().print(f"{dataset} episode {episode} -> {output}: {demo.n_samples} samples over "
                    f"{demo.duration:.2f} s ({demo.tool}, tool arm {demo.tool_arm})",
                    highlight=False)


def export_trajectory(
    plan: Plan, plan_file: Path, output: Path, *, ros2: bool, storage: str,
    rate: float | None, start_time: float | None, joint_names: str | None,
    max_acceleration: float | None, progress: bool, poses_only: bool = False,
) -> None:
    """``tooluse export --ros2 --trajectory``: the plan as ROS 2 joint trajectories."""
    from rich.console import Console

    from tooluse._validate import as_float
    from tooluse.cli.io import _progress
    from tooluse.io.ros2_trajectory import (
        MAX_ACCELERATION_LIMIT,
        JointLimits,
        check_joint_template,
        output_paths,
    )
    from tooluse.io.ros2_trajectory import export_trajectory as export

    if not ros2:
        raise ValidationError("--trajectory writes a ROS 2 bag: add --ros2")
    if poses_only:
        raise ValidationError("--trajectory writes joint trajectories (IK); drop --poses-only, "
                              "or drop --trajectory to write PoseStamped targets")
    names = None
    if joint_names is not None:
        names = [n.strip() for n in joint_names.split(",") if n.strip()]
        if len(names) != 7 or not all("{arm}" in n for n in names):
            raise ValidationError(
                f"--joint-names must be 7 comma-separated names containing '{{arm}}' (e.g. "
                f"'{{arm}}_s0,...'), got {joint_names[:200]!r}")
        for n in names:
            check_joint_template(n, "--joint-names template")
    acceleration = None
    if max_acceleration is not None:
        acceleration = as_float("--max-acceleration", max_acceleration, low=0.0, low_open=True,
                                high=MAX_ACCELERATION_LIMIT, unit="rad/s^2",
                                fix="e.g. --max-acceleration 20")
    limits = JointLimits.baxter(acceleration)
    output_paths(output, [plan_file], storage)  # the bag and the goal files, before the IK
    with _progress("solving IK", progress) as update:
        bag, yamls = export(plan, output, storage=storage, rate=rate, start_time=start_time,
                            joint_names=names, limits=limits, progress=update,
                            inputs=[plan_file])
    Console(markup=False).print(
        f"{plan_file} -> {bag} (JointTrajectory + FollowJointTrajectory goals, "
        f"{plan.duration:.2f} s); goals: {', '.join(str(y) for y in yamls.values())}",
        highlight=False, soft_wrap=True)
