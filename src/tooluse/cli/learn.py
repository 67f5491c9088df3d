"""``tooluse learn | plan | inspect | plot-demo``: from a demonstration to a plan.

Thin commands over :mod:`tooluse.model`, :mod:`tooluse.segment` and the file types;
user errors are :class:`~tooluse.errors.ToolUseError` and end in one line (exit 2).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import typer

from tooluse._paths import check_output_path
from tooluse.errors import FileFormatError, ValidationError


def register(app: typer.Typer) -> None:
    app.command("learn")(learn)
    app.command("plan")(plan)
    app.command("inspect")(inspect)
    app.command("plot-demo")(plot_demo)


def _console() -> Any:
    from rich.console import Console

    # no markup: paths and notes are printed as they are ("[/x].json" is a file name)
    return Console(markup=False)


def _load_demo(path: Path, tool: str | None, tool_arm: str | None) -> Any:
    from tooluse.demo import load_demonstration

    if path.suffix.lower() == ".csv":
        if tool is None or tool_arm is None:
            raise ValidationError(
                f"{str(path)!r} is a CSV file: pass --tool and --tool-arm (CSV has no metadata)"
            )
        return load_demonstration(path, tool=tool, tool_arm=tool_arm)
    return load_demonstration(path)


def _segment_table(seg: Any, title: str, model: Any = None) -> Any:
    """The segments; with the learned ``model`` also each motion's automatic basis size
    (and whether it met its tolerance) and, robust, what was trimmed, merged and cut."""
    from rich.table import Table

    fits = {} if model is None else model.metadata.get("fit", {})
    cleaning = {} if model is None else model.metadata.get("robust", {}).get("segments", {})
    table = Table(title=title)
    cols = ["segment", "arm", "kind", "start s", "end s", "duration s", "gripper"]
    if fits:
        cols.append("basis")
    if cleaning:
        cols += ["trimmed s", "merged", "cut s"]
    for col in cols:
        table.add_column(col, justify="right" if col.endswith(" s") else "left")
    for r in seg.rows():
        cells = [r["label"], r["arm"], r["kind"], f"{r['t_start']:.3f}", f"{r['t_end']:.3f}",
                 f"{r['duration']:.3f}", r["gripper"]]
        if fits:
            cells.append(_basis_cell(fits.get(r["label"])))
        if cleaning:
            cells += _cleaning_cells(cleaning.get(r["label"]))
        table.add_row(*cells)
    return table


def _basis_cell(fit: Any) -> str:
    """``"50"``, or ``"400 missed (0.74 mm)"`` when the tolerance was not met."""
    if not isinstance(fit, dict):
        return "-"
    if fit.get("tolerance_met", True):
        return str(fit.get("n_basis"))
    return (f"{fit.get('n_basis')} missed ({float(fit['position_error_m']) * 1000:.2f} mm / "
            f"{math.degrees(float(fit['angle_error_rad'])):.2f} deg)")


def _cleaning_cells(c: Any) -> list[str]:
    """Robust: trimmed at start / end (s), merged corrections (s, mm), first-arrival cut."""
    if not isinstance(c, dict):
        return ["-", "-", "-"]
    trim = ("-" if not (c["trimmed_start_s"] or c["trimmed_end_s"]) else
            f"{c['trimmed_start_s']:.2f} / {c['trimmed_end_s']:.2f}")
    merged = ", ".join(f"{m['duration_s']:.2f} s, {m['displacement_m'] * 1000:.0f} mm"
                       for m in c["merged"]) or "-"
    cut = "-" if c["cut_s"] is None else f"{c['cut_s']:.2f}"
    return [trim, merged, cut]


def learn(
    demo: Annotated[list[Path], typer.Argument(
        help="Demonstration(s) (.parquet, or .csv with --tool); several: one model from all, "
             "frames chosen by the data.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Model file to write (JSON).")],
    method: Annotated[
        str, typer.Option(help="dmp, sequential-cartesian or sequential-joint.")
    ] = "dmp",
    min_duration: Annotated[
        float, typer.Option(help="Debounce: shortest activation/gripper run kept (s).")
    ] = 0.1,
    overlap: Annotated[
        str, typer.Option(help="Both arms active at once: 'error' or 'split'.")
    ] = "error",
    tool: Annotated[str | None, typer.Option(help="Tool name (CSV input only).")] = None,
    tool_arm: Annotated[str | None, typer.Option(help="Arm holding the tool (CSV only).")] = None,
    n_basis: Annotated[
        str, typer.Option(help="Basis functions per DMP, or 'auto' (fit each to 0.5 mm).")
    ] = "auto",
    strict: Annotated[
        bool,
        typer.Option(help="Refuse (exit 2, nothing written) a model that does not look like a "
                     "tool use, instead of warning."),
    ] = False,
    robust: Annotated[
        bool,
        typer.Option(help="The robust learning configuration for demonstrations as people "
                     "give them: smooth the hand poses, merge correction activations, trim "
                     "still ends, replace an overshoot by a blend (docs/model.md)."),
    ] = False,
    allow_failed: Annotated[
        bool,
        typer.Option("--allow-failed",
                     help="Learn from a failed demonstration (one whose teacher's run failed, "
                     "or written by sim teach --keep-failed) all the same; it is refused "
                     "(exit 2) without this."),
    ] = False,
) -> None:
    """Segment demonstration(s) and learn a tool-use model; prints the segment table.

    Warns when the model cannot be a tool use (no press cycle on the button arm, a motion
    along which the arm barely moves, a motion much longer than the others); with
    --strict that is an error and no model is written.
    """
    from tooluse.demo import check_not_failed, demonstration_failure
    from tooluse.model import ToolUseModel, check_method
    from tooluse.segment import SegmentOptions, segment

    check_method(method)
    check_output_path(output, what="-o", inputs=list(demo))
    if overlap not in ("error", "split"):
        raise ValidationError(f"--overlap must be 'error' or 'split', got {overlap!r}")
    demos = [_load_demo(p, tool, tool_arm) for p in demo]
    failed = []
    for p, d in zip(demo, demos, strict=True):
        if allow_failed:
            if demonstration_failure(d) is not None:
                failed.append(f"{str(p)!r} is a failed demonstration "
                              f"({demonstration_failure(d)}); learned from all the same "
                              "(--allow-failed)")
        else:
            check_not_failed(d, f"demonstration {str(p)!r}", allow="--allow-failed")
    options = SegmentOptions(min_duration=min_duration, overlap=overlap)  # type: ignore[arg-type]
    segs = [segment(d, options) for d in demos]
    if n_basis != "auto" and not n_basis.isdigit():
        raise ValidationError(f"--n-basis must be a positive integer or 'auto', got {n_basis!r}")
    basis_count: int | Literal["auto"] = "auto" if n_basis == "auto" else int(n_basis)
    if len(demos) == 1:
        model = ToolUseModel.learn(demos[0], method=method, segmentation=segs[0],
                                   n_basis=basis_count, robust=robust, allow_failed=True)
    else:
        model = ToolUseModel.learn(demos, method=method, segmentation=segs,
                                   n_basis=basis_count, robust=robust, allow_failed=True)
    from tooluse.model.checks import check_tool_use, fit_issues, raise_for_issues

    shown = segs[0]
    if robust:  # the segments as learned: corrections merged, still ends trimmed
        from tooluse.model.robust import clean

        shown = clean(demos[0], segs[0]).segmentation
    issues = check_tool_use(model, demos[0])
    if strict:
        raise_for_issues(issues)
    model.save(output)
    console = _console()
    d, seg = demos[0], shown
    title = f"{d.tool}: {len(seg.primitives)} primitives" + (" (robust)" if robust else "")
    console.print(_segment_table(seg, title if len(demos) == 1 else
                                 f"{title} (demonstration 0 of {len(demos)})", model))
    for note in seg.notes:
        console.print(f"note: {note}", highlight=False, soft_wrap=True)
    for issue in [*failed, *issues, *fit_issues(model)]:
        console.print(f"warning: {issue}", highlight=False, soft_wrap=True, markup=False)
    frames = ", ".join(f"{s.label}={s.frame}" for s in model.segments if s.kind == "motion")
    console.print(f"frames: {frames}", highlight=False, soft_wrap=True)
    if len(demos) > 1:
        console.print(_frame_table(model))
    console.print(f"wrote {method} model to {output}", highlight=False, soft_wrap=True)


def _frame_table(model: Any) -> Any:
    """Per motion: the frame used, whether the data had a clear winner, every spread."""
    from rich.table import Table

    table = Table(title=f"frames from {model.n_demos} demonstrations (goal spread mm / deg)")
    cands = ("action", "tool", "base", "start")
    for col in ("segment", "frame", "clear", *cands):
        table.add_column(col)
    for s in model.segments:
        c = s.frame_choice
        if c is None:
            continue
        cells = []
        for k in cands:
            v = c["candidates"].get(k)
            cells.append("-" if v is None else
                         f"{v['position_m'] * 1000:.1f} / {math.degrees(v['angle_rad']):.1f}")
        table.add_row(s.label, s.frame, "yes" if c["clear"] else "no (rule)", *cells)
    return table


def plan(
    model_path: Annotated[Path, typer.Argument(metavar="MODEL", help="Model file (JSON).")],
    action_point: Annotated[
        tuple[float, float, float],
        typer.Option("--action-point", help="P' position X Y Z in the base frame (m)."),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Plan file to write (.parquet).")],
    yaw: Annotated[float, typer.Option(help="Yaw of P' about the base z axis (deg).")] = 0.0,
    method: Annotated[
        str | None, typer.Option(help="Replay method (default: the model's).")
    ] = None,
    duration_scale: Annotated[float, typer.Option(help="Slow down (>1) or speed up.")] = 1.0,
    dt: Annotated[float, typer.Option(help="Largest plan time step (s).")] = 0.01,
) -> None:
    """Plan both arms for a new action point P' and write the plan."""
    from tooluse.frames import yaw_pose
    from tooluse.model import ToolUseModel

    if not all(math.isfinite(v) for v in (*action_point, yaw)):
        raise ValidationError(f"--action-point and --yaw must be finite, got {action_point}, {yaw}")
    check_output_path(output, what="-o", inputs=[model_path])
    model = ToolUseModel.load(model_path)
    p = model.plan(yaw_pose(action_point, math.radians(yaw)), duration_scale=duration_scale,
                   dt=dt, method=method)
    p.to_parquet(output)
    console = _console()
    console.print(_plan_summary(p), highlight=False, soft_wrap=True)
    if "confidence" in p.metadata:
        console.print(_confidence_text(p.metadata["confidence"]), highlight=False,
                      soft_wrap=True)
    console.print(f"wrote plan to {output}", highlight=False, soft_wrap=True)


def _plan_summary(p: Any) -> str:
    lines = [
        f"plan: {p.tool}, method {p.method}, {len(p.times)} samples, {p.duration:.2f} s, "
        f"P' at {[round(float(v), 4) for v in p.action_point.position]}"
    ]
    for s in p.steps:
        lines.append(
            f"  {s.label:<14}{s.arm:<6}{s.kind:<7}{s.t_start:>8.2f} -> {s.t_end:>7.2f} s  "
            f"gripper {'open' if s.gripper_command > 0.5 else 'closed'}  {s.interpolation}, "
            f"frame {s.frame}"
        )
    return "\n".join(lines)


def _confidence_text(conf: Any) -> str:
    """The plan's confidence figures (models from several demonstrations)."""
    lines = [f"confidence: P' is {conf['mahalanobis']:.2f} (Mahalanobis) from the "
             f"{conf['n_demos']} demonstrated action points, {conf['nearest_m'] * 1000:.0f} mm "
             "from the nearest"]
    for label, row in conf["segments"].items():
        if "goal_spread_mm" in row:
            lines.append(f"  {label:<14}frame {row['frame']:<7}goal spread "
                         f"{row['goal_spread_mm']:.1f} mm / {row['goal_spread_deg']:.2f} deg, "
                         f"path spread {row['path_spread_mm']:.1f} mm")
    return "\n".join(lines)


def _kind_of(path: Path) -> str:
    from tooluse._paths import input_path

    path = input_path(path, "file")
    if path.is_dir():
        raise FileFormatError(
            f"{str(path)!r} is a folder; inspect reads a demonstration, model or plan file"
        )
    if not path.is_file():
        raise FileFormatError(f"{str(path)!r} does not exist")
    if path.suffix.lower() == ".json":
        from tooluse._fields import loads

        data = loads(path.read_bytes(), f"{str(path)!r}", "is it a tooluse model file?")
        if not isinstance(data, dict):
            raise FileFormatError(f"{str(path)!r} is not a tooluse JSON file (not an object)")
        return str(data.get("kind", "?"))
    if path.suffix.lower() == ".csv":
        return "csv"
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as exc:
        reason = " ".join(str(exc).split())[:300]
        raise FileFormatError(f"{str(path)!r} is not a readable Parquet file ({reason})") from exc
    raw = meta.get(b"tooluse")
    if raw is None:
        raise FileFormatError(f"{str(path)!r} has no tooluse metadata; not a tooluse file")
    try:
        return str(json.loads(raw).get("kind", "?"))
    except (ValueError, RecursionError, AttributeError) as exc:
        raise FileFormatError(f"{str(path)!r} has corrupt tooluse metadata") from exc


def inspect(
    path: Annotated[Path, typer.Argument(help="A demonstration, model or plan file.")],
    tool: Annotated[str | None, typer.Option(help="Tool name (CSV demos only).")] = None,
    tool_arm: Annotated[str | None, typer.Option(help="Tool arm (CSV demos only).")] = None,
) -> None:
    """Summarise a demonstration (with its segments), a model or a plan."""
    kind = _kind_of(path)
    console = _console()
    if kind in ("demonstration", "csv"):
        from tooluse.segment import segment

        d = _load_demo(path, tool, tool_arm)
        rate = (d.n_samples - 1) / d.duration
        console.print(
            f"demonstration: {d.tool}, tool arm {d.tool_arm}, {d.n_samples} samples, "
            f"{d.duration:.2f} s (~{rate:.0f} Hz), source {d.source or '-'}",
            highlight=False, soft_wrap=True,
        )
        ap = d.action_point()
        console.print(f"action point: {[round(float(v), 4) for v in ap.position]} "
                      f"quaternion {[round(float(v), 4) for v in ap.quaternion]}",
                      highlight=False, soft_wrap=True)
        seg = segment(d)
        console.print(_segment_table(seg, "segments"))
        for note in seg.notes:
            console.print(f"note: {note}", highlight=False, soft_wrap=True)
    elif kind == "model":
        from tooluse.model import ToolUseModel

        console.print(ToolUseModel.load(path).summary(), highlight=False, soft_wrap=True)
    elif kind == "plan":
        from tooluse.plan import Plan

        console.print(_plan_summary(Plan.from_parquet(path)), highlight=False, soft_wrap=True)
    else:
        raise FileFormatError(
            f"{str(path)!r} holds a {kind!r} record; inspect reads demonstrations, models "
            "and plans"
        )


def plot_demo(
    demo: Annotated[Path, typer.Argument(help="Demonstration (.parquet or .csv).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Image to write (.png).")],
    tool: Annotated[str | None, typer.Option(help="Tool name (CSV only).")] = None,
    tool_arm: Annotated[str | None, typer.Option(help="Tool arm (CSV only).")] = None,
) -> None:
    """Plot S1, S2, the grippers and the end-effector positions over time (Figs. 11-13)."""
    check_output_path(output, what="-o", inputs=[demo], suffixes=figure_suffixes())
    d = _load_demo(demo, tool, tool_arm)
    from tooluse.segment import segment

    seg = segment(d)
    write_demo_figure(d, seg, output)
    _console().print(f"wrote {output}", highlight=False, soft_wrap=True)


def figure_suffixes() -> tuple[str, ...]:
    """Extensions matplotlib can write (``.png``, ``.pdf``, ``.svg`` ...); none means PNG."""
    from matplotlib.backend_bases import FigureCanvasBase

    return ("", *(f".{k}" for k in FigureCanvasBase.get_supported_filetypes()))


def write_demo_figure(d: Any, seg: Any, output: Path) -> Path:
    """The signal plot of a demonstration with its segments shaded (matplotlib Agg).

    The format follows the extension of ``output`` (PNG when it has none); an extension
    matplotlib cannot write raises :class:`~tooluse.errors.OutputPathError`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tooluse._atomic import atomic_path

    output = check_output_path(output, what="figure", suffixes=figure_suffixes())

    arms = (d.tool_arm, d.button_arm)
    fig, axes = plt.subplots(5, 1, figsize=(9, 8), sharex=True,
                             gridspec_kw={"height_ratios": [1, 1, 1, 2, 2]})
    t = d.times
    for k, arm in enumerate(arms):
        axes[k].step(t, d.arms[arm].activation.astype(float), where="post", color=f"C{k}")
        axes[k].set_ylabel(f"S{k + 1}\n({arm})")
        axes[k].set_ylim(-0.1, 1.1)
    for k, arm in enumerate(arms):
        axes[2].plot(t, d.arms[arm].gripper, color=f"C{k}", label=f"G{k + 1} measured")
        axes[2].step(t, d.arms[arm].gripper_command, where="post", color=f"C{k}", ls="--",
                     label=f"G{k + 1} command")
    axes[2].set_ylabel("gripper\n0 closed, 1 open")
    axes[2].legend(loc="right", fontsize=7)
    for k, arm in enumerate(arms):
        for j, c in enumerate("xyz"):
            axes[3 + k].plot(t, d.arms[arm].positions[:, j], label=c)
        axes[3 + k].set_ylabel(f"T{k + 1} ({arm})\nposition m")
        axes[3 + k].legend(loc="right", fontsize=7)
    for s in seg.segments:
        for ax in axes:
            ax.axvspan(s.t_start, s.t_end, color="0.9" if s.kind == "motion" else "0.75",
                       zorder=0)
        axes[0].text(0.5 * (s.t_start + s.t_end), 1.15, s.label, ha="center", fontsize=7)
    axes[-1].set_xlabel("time s")
    fig.suptitle(f"{d.tool} demonstration: activation, gripper and end-effector positions")
    fig.tight_layout()
    suffix = output.suffix or ".png"
    try:
        with atomic_path(output) as tmp:
            fig.savefig(tmp, format=suffix.lstrip(".").lower(), dpi=110)
    finally:
        plt.close(fig)
    return output
