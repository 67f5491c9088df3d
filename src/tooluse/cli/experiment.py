"""``tooluse experiment``: Table I of the paper in simulation, or the extended study."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from tooluse._schema import TOOLS
from tooluse._validate import seen
from tooluse.errors import ValidationError


def _list_option(option: str, text: str) -> list[str] | None:
    """A comma-separated option: None when not given, else its non-empty items (a value that
    names nothing, such as ``,``, is refused)."""
    if not text.strip():
        return None
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise ValidationError(f"{option} {seen(text)} names nothing; give comma-separated names "
                              "or leave it out for all")
    return items


def register(app: typer.Typer) -> None:
    app.command("experiment")(experiment)


def experiment(
    protocol: Annotated[
        str, typer.Option(help="'paper' (Table I, 12 configurations) or 'extended'.")
    ] = "paper",
    results: Annotated[
        Path, typer.Option(help="Results directory (an interrupted run resumes in it).")
    ] = Path("results"),
    tools: Annotated[
        str, typer.Option(help="Comma-separated tools (default: the built-in ones and those "
                          "of --tool-spec).")
    ] = "",
    tool_spec: Annotated[
        list[Path] | None,
        typer.Option("--tool-spec", metavar="FILE",
                     help="Tool spec file of a tool of your own (repeatable; docs/tools.md)."),
    ] = None,
    seed: Annotated[
        int, typer.Option(help="Master seed (0 to 2**32 - 1); every run's seed derives from it.")
    ] = 0,
    workers: Annotated[
        int, typer.Option(help="Worker processes (0 = all cores; at most 4 per core, 256).")
    ] = 0,
    backend: Annotated[str, typer.Option(help="'process' (local pool) or 'ray'.")] = "process",
    ray_address: Annotated[
        str, typer.Option(help="Ray cluster address (empty: start a local Ray).")
    ] = "",
    baseline: Annotated[
        str, typer.Option(help="Baseline method: sequential-joint or sequential-cartesian.")
    ] = "sequential-joint",
    trial: Annotated[
        str,
        typer.Option(help="'sim' (simulated Baxter), 'synthetic' (fake, for tests) or 'auto'."),
    ] = "auto",
    configs: Annotated[
        str, typer.Option(help="Only these configuration ids, comma-separated (e.g. c05,c06).")
    ] = "",
    points: Annotated[
        int, typer.Option(help="Extended: action points per tool (0 = the default, 40; at most "
                          "1000).")
    ] = 0,
    nominal_only: Annotated[
        bool,
        typer.Option(help="Extended: only the nominal condition (no marker noise, tau 1, "
                     "P still) on every point."),
    ] = False,
    video: Annotated[bool, typer.Option(help="Write one video per tool (sim only).")] = True,
    rrd: Annotated[
        bool, typer.Option(help="Write one Rerun recording per tool (needs the viz extra).")
    ] = True,
    progress: Annotated[bool, typer.Option(help="Show the progress bar.")] = True,
    perception: Annotated[
        str,
        typer.Option(
            help="How the planner gets P: 'truth', 'noise' (marker-noise model) or 'camera' "
            "(head-camera ArUco detection). Default: truth (paper), noise (extended)."
        ),
    ] = "",
    look: Annotated[
        str,
        typer.Option(
            help="Camera runs: 'simulated' (the arms execute a look motion first), "
            "'kinematic' (arms posed for the picture only) or 'none' (from neutral)."
        ),
    ] = "simulated",
    execution: Annotated[
        str,
        typer.Option(
            help="'aware' (collision-aware IK following the demonstrated joints, a return "
            "that follows the tool, the plan checked before moving and replanned where it "
            "cannot be tracked), 'aware-noreplan' (the same without replanning) or 'paper' "
            "(the paper-faithful configuration: plain IK, base-frame return); results of "
            "'aware-noreplan' and 'paper' go to <results>/<protocol>-<execution>-execution/."
        ),
    ] = "aware",
    demos: Annotated[
        int,
        typer.Option(
            help="Demonstrations per tool the models learn from, 1 to 50 (1 = the paper's "
            "setting; more: frames chosen by the data; results go to "
            "<results>/<protocol>-demos-N/)."
        ),
    ] = 1,
    executor_option: Annotated[
        list[str] | None,
        typer.Option(
            metavar="NAME=VALUE",
            help="NAME=VALUE: override a field of the execution's ExecutorOptions for the "
            "runs (not the teacher), e.g. time_scaling=saturation or replan_on=unreachable; "
            "repeat for several. Results go to <results>/<protocol>...-<name>-<value>/."
        ),
    ] = None,
    learn: Annotated[
        str,
        typer.Option(
            help="Learning configuration of both methods: 'default' or 'robust' (for "
            "demonstrations as people give them: smoothing, merged corrections, trimmed "
            "still ends, no overshoot; docs/model.md). Robust results go to "
            "<results>/<protocol>...-robust/, on the same held-out points."
        ),
    ] = "default",
    teacher_name: Annotated[
        str,
        typer.Option("--teacher", help="Who demonstrates: 'scripted' (default) or 'human' "
                     "(docs/teacher.md); results go to <results>/<protocol>...-human-<level>/."),
    ] = "scripted",
    level: Annotated[
        str | None,
        typer.Option("--level", help="Human teacher: 'low', 'typical' (default) or 'high'."),
    ] = None,
    teacher_config: Annotated[
        Path | None,
        typer.Option("--teacher-config", metavar="FILE",
                     help="Human teacher: a TOML file of parameters (docs/teacher.md)."),
    ] = None,
) -> None:
    """Run an experiment protocol; print Table I (paper) or the per-cell table (extended)."""
    from rich.console import Console
    from rich.markup import escape

    from tooluse.experiment import ExtendedDesign, run_protocol
    from tooluse.experiment.arguments import MAX_SEED, PROTOCOLS, max_workers
    from tooluse.experiment.report import extended_markdown, table_i_rich
    from tooluse.experiment.scenarios import MAX_POINTS
    from tooluse.sim.teach_many import MAX_DEMOS

    # the options a user types, named as typed; run_protocol checks the rest (and these
    # again) before anything is taught or written
    if protocol not in PROTOCOLS:
        raise ValidationError(f"--protocol must be 'paper' or 'extended', got {seen(protocol)}")
    limit = max_workers(backend if backend in ("process", "ray") else "process")
    if not 0 <= workers <= limit:
        raise ValidationError(
            f"--workers must be 0 (one per core) or 1 to {limit}, got {seen(workers)}"
            + (" (at most 4 per core of this machine)" if backend == "process" else "")
        )
    if not 1 <= demos <= MAX_DEMOS:
        raise ValidationError(f"--demos must be 1 to {MAX_DEMOS} (1: the paper's setting), got "
                              f"{seen(demos)}")
    if not 0 <= seed <= MAX_SEED:
        raise ValidationError(f"--seed must be 0 to {MAX_SEED}, got {seen(seed)}")
    if not 0 <= points <= MAX_POINTS:
        raise ValidationError(f"--points must be 0 (the default, 40) to {MAX_POINTS}, got "
                              f"{seen(points)}")
    if protocol != "extended" and (points or nominal_only):
        raise ValidationError(
            f"--points and --nominal-only are options of --protocol extended; the {protocol} "
            "protocol has its fixed configurations"
        )
    if ray_address and backend != "ray":
        raise ValidationError(f"--ray-address is for --backend ray, got --backend {seen(backend)}")
    picked_tools = _list_option("--tools", tools)
    picked_configs = _list_option("--configs", configs)
    from tooluse.cli.sim import resolve_teacher_option

    human = resolve_teacher_option(teacher_name, level, teacher_config)
    console = Console()
    from tooluse.sim.executor import parse_overrides
    from tooluse.sim.toolspec import distinct_tool_specs, load_tool_spec

    overrides = parse_overrides(executor_option or ())
    specs = list(distinct_tool_specs([load_tool_spec(p) for p in tool_spec or ()],
                                     "--tool-spec").values())
    chosen = picked_tools or [*TOOLS, *(s.name for s in specs if s.name not in TOOLS)]
    design = ExtendedDesign().scaled(points) if points > 0 else None
    if nominal_only:
        design = (design or ExtendedDesign()).nominal_only()
    start = time.perf_counter()
    result = run_protocol(
        protocol,
        results,
        tools=chosen,
        tool_specs=specs,
        baseline=baseline,
        master_seed=seed,
        workers=workers or None,
        backend=backend,
        trial=trial,
        configs=picked_configs,
        design=design,
        video=video,
        progress=progress,
        ray_address=ray_address or None,
        console=console,
        perception=perception or None,
        look=look,
        execution=execution,
        rrd=rrd,
        demos=demos,
        executor_options=overrides,
        learn=learn,
        teacher="human" if human is not None else "scripted",
        teacher_params=human,
    )
    elapsed = time.perf_counter() - start
    for note in result.notes:
        console.print(f"[yellow]note:[/] {escape(str(note))}")
    if protocol == "paper":
        console.print(table_i_rich(result.rows, baseline))
    else:
        console.print(extended_markdown(result.rows, baseline), markup=False, soft_wrap=True)
    console.print(f"{len(result.rows)} runs ({result.trial} trial) in {elapsed:.1f} s")
    for label, path in sorted(result.files.items()):
        console.print(f"  {label}: {path}", highlight=False, markup=False)
