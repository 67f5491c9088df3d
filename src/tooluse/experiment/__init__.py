"""The experiment harness: Table I of the paper in simulation, and a powered study beyond.

* :mod:`~tooluse.experiment.scenarios`: the runs (configurations, conditions, seeds);
* :mod:`~tooluse.experiment.trial`: one run (the real one on the simulated Baxter, and a
  synthetic fake for testing the harness);
* :mod:`~tooluse.experiment.runner`: many runs in parallel, appended, resumable;
* :mod:`~tooluse.experiment.stats`: Wilson intervals, McNemar's exact test, taxonomies;
* :mod:`~tooluse.experiment.report`: Table I, summaries, plots.

:func:`run_protocol` ties them together; it is what ``tooluse experiment`` calls.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from tooluse._schema import TOOLS
from tooluse.errors import ToolUseError, ValidationError
from tooluse.experiment.arguments import (
    LEARN_CONFIGS,
    PROTOCOLS,
    ProtocolArguments,
    check_protocol_arguments,
)
from tooluse.experiment.runner import load_results, run_experiment, write_combined
from tooluse.experiment.scenarios import (
    PAPER_BASELINE,
    PERCEPTION_MODES,
    ExtendedDesign,
    RunSpec,
    check_configs,
    extended_protocol,
    paper_protocol,
    run_seed_sequence,
)
from tooluse.experiment.trial import TRIALS, TrialFn, TrialSetup, sim_available


@dataclass
class ProtocolResult:
    """What :func:`run_protocol` produced: every row and the files it wrote."""

    protocol: str
    out_dir: Path
    rows: list[dict[str, Any]]
    files: dict[str, Path] = field(default_factory=dict)
    trial: str = "sim"
    notes: list[str] = field(default_factory=list)


def resolve_trial(trial: str | TrialFn) -> tuple[str, TrialFn, list[str]]:
    """``"auto"`` -> the real sim trial if its modules import, else the synthetic one."""
    notes: list[str] = []
    if callable(trial):
        return getattr(trial, "__name__", "custom"), trial, notes
    if trial == "auto":
        ok, missing = sim_available()
        if ok:
            return "sim", TRIALS["sim"], notes
        notes.append(
            "the simulator pieces are not all available (" + missing + "); ran the SYNTHETIC "
            "trial instead: its outcomes are random and say nothing about the methods"
        )
        return "synthetic", TRIALS["synthetic"], notes
    if trial not in TRIALS:
        raise ValidationError(f"trial must be 'auto' or one of {sorted(TRIALS)}, got {trial!r}")
    return trial, TRIALS[trial], notes


def teach_seed(master_seed: int, tool: str) -> int:
    return int(run_seed_sequence(master_seed, f"teach/{tool}").generate_state(1)[0])


def _teach_to(tool: Any, tool_arm: str, seed: int, path: str, execution: str = "aware",
              teacher: Any = None) -> str:
    """Worker entry: teach one tool and store its demonstration."""
    from tooluse.experiment.trial import teach_demonstration

    teach_demonstration(tool, tool_arm, seed, execution, teacher).to_parquet(path)
    return path


def prepare_demonstrations(
    out_dir: Path,
    tools: Sequence[str],
    tool_arm: str,
    master_seed: int,
    workers: int | None = None,
    execution: str = "aware",
    tool_specs: Sequence[Any] = (),
    teacher: Any = None,
) -> Path:
    """Teach each tool once at its seen configuration; store ``demos/<tool>.parquet``.

    ``tool_specs``: the specs of tools that are not built in (matched by name).
    ``teacher``: the human teacher's parameters (None: the scripted teacher).

    A stored demonstration is reused (resume): every run, in any worker, learns from the
    very same recording. Tools are taught in parallel (one process each, spawn context).
    """
    import concurrent.futures as cf
    import multiprocessing

    from tooluse.experiment.runner import default_workers

    demo_dir, jobs = demonstration_jobs(out_dir, tools, tool_arm, master_seed, execution,
                                        tool_specs, teacher)
    n = min(len(jobs), workers or default_workers())
    if n <= 1:
        for job in jobs.values():
            job()
        return demo_dir
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        futures = [pool.submit(job) for job in jobs.values()]
        for future in futures:
            future.result()
    return demo_dir


def demonstration_jobs(
    out_dir: Path,
    tools: Sequence[str],
    tool_arm: str,
    master_seed: int,
    execution: str = "aware",
    tool_specs: Sequence[Any] = (),
    teacher: Any = None,
) -> tuple[Path, dict[str, Callable[[], str]]]:
    """The demonstration folder ``out_dir / "demos"`` and, per tool not taught there yet,
    the job (picklable) that teaches it and stores ``<tool>.parquet``
    (:func:`prepare_demonstrations` runs them; ``run_experiment(prepare=...)`` runs them
    in its pool before that tool's runs)."""
    from tooluse.experiment.trial import demo_path

    demo_dir = out_dir / "demos"
    demo_dir.mkdir(parents=True, exist_ok=True)
    given = {s.name: s for s in tool_specs}
    jobs: dict[str, Callable[[], str]] = {
        tool: functools.partial(_teach_to, given.get(tool, tool), tool_arm,
                                teach_seed(master_seed, tool), str(demo_path(demo_dir, tool)),
                                execution, teacher)
        for tool in tools if not demo_path(demo_dir, tool).exists()
    }
    return demo_dir, jobs


def artifact_specs(specs: Sequence[RunSpec]) -> list[RunSpec]:
    """One run per tool whose timeline and video are kept: the DMP run at the seen
    configuration (else the tool's first nominal DMP run, else its first run)."""
    chosen = []
    named = {s.tool for s in specs}
    for tool in [t for t in TOOLS if t in named] + sorted(named - set(TOOLS)):
        mine = [s for s in specs if s.tool == tool]
        if not mine:
            continue
        dmp = [s for s in mine if s.method == "dmp"] or mine
        pick = next((s for s in dmp if s.region == "seen"), None)
        pick = pick or next((s for s in dmp if s.condition in ("nominal", "noise-0mm-0deg")),
                            dmp[0])
        chosen.append(pick)
    return chosen


def demonstration_verdicts(demo_dir: Path, tools: Sequence[str]) -> dict[str, Any]:
    """The monitor's verdict on each teacher run, as stored in the demonstration."""
    from tooluse.demo import Demonstration
    from tooluse.experiment.trial import demo_path

    out: dict[str, Any] = {}
    for tool in tools:
        path = demo_path(demo_dir, tool)
        if path.exists():
            meta = Demonstration.from_parquet(path).metadata or {}
            out[tool] = meta.get("monitor")
    return out


def teacher_redraws(demo_dir: Path, tools: Sequence[str]) -> dict[str, Any]:
    """Per tool, the human teacher's redraws of each stored demonstration (``<tool>``,
    ``<tool>-1``, ...: how many draws failed before the kept one)."""
    from tooluse.demo import Demonstration

    out: dict[str, Any] = {}
    for tool in tools:
        for path in sorted(demo_dir.glob(f"{tool}*.parquet")):
            if path.stem != tool and not path.stem[len(tool):].lstrip("-").isdigit():
                continue
            meta = (Demonstration.from_parquet(path).metadata or {}).get("human_teacher")
            if isinstance(meta, dict):
                out[path.stem] = int(meta.get("redraws", 0))
    return out


def build_specs(
    protocol: str,
    tools: Sequence[str],
    methods: Sequence[str],
    *,
    tool_arm: str,
    master_seed: int,
    configs: Sequence[str] | None = None,
    design: ExtendedDesign | None = None,
    accept: Any = None,
    perception: str | None = None,
) -> list[RunSpec]:
    """The runs of ``protocol``; ``perception`` None means the protocol's default
    (``truth`` for the paper, ``noise`` for the extended study). ``configs``: None (all),
    or ids of the protocol's configurations (an unknown one is a ValidationError)."""
    if protocol in PROTOCOLS:
        configs = check_configs(configs, protocol, design)
    if protocol == "paper":
        return paper_protocol(
            tools, methods, tool_arm=tool_arm, master_seed=master_seed, configs=configs,
            perception=perception or "truth",
        )
    if protocol == "extended":
        specs = extended_protocol(
            tools, methods, design=design, tool_arm=tool_arm, master_seed=master_seed,
            accept=accept, perception=perception or "noise",
        )
        if configs is not None:
            wanted = set(configs)
            specs = [s for s in specs if s.config_id in wanted]
        return specs
    raise ValidationError(f"protocol must be one of {list(PROTOCOLS)}, got {protocol!r}")


def run_protocol(
    protocol: str,
    results_dir: str | os.PathLike[str] = "results",
    *,
    tools: Sequence[str] = TOOLS,
    baseline: str = PAPER_BASELINE,
    tool_arm: str = "right",
    master_seed: int = 0,
    workers: int | None = None,
    backend: str = "process",
    trial: str | TrialFn = "auto",
    configs: Sequence[str] | None = None,
    design: ExtendedDesign | None = None,
    timelines: bool = True,
    video: bool = True,
    progress: bool = True,
    max_runs: int | None = None,
    ray_address: str | None = None,
    console: Any = None,
    perception: str | None = None,
    look: str = "simulated",
    execution: str = "aware",
    tool_specs: Sequence[Any] = (),
    rrd: bool = True,
    demos: int = 1,
    executor_options: Mapping[str, Any] | None = None,
    learn: str = "default",
    teacher: str = "scripted",
    teacher_params: Any = None,
) -> ProtocolResult:
    """Run ``protocol`` ("paper" or "extended") into ``<results_dir>/<protocol>/``.

    ``demos`` > 1: the models learn from that many demonstrations
    (:mod:`tooluse.sim.teach_many`: the first is the one of ``demos=1``); results go to
    ``<results_dir>/<protocol>-demos-<n>/`` with the same run keys and seeds, and the
    held-out points are accepted by the one-demonstration model, so runs pair across
    ``demos`` run for run. ``demos=1`` (default) is the paper's setting, unchanged.

    ``execution`` is how plans are made and executed: ``"aware"`` (default: collision-aware
    IK following the demonstrated joints, the return that follows the tool, the plan
    checked before moving and replanned where it cannot be tracked, a teacher executed
    the same way), ``"aware-noreplan"`` (the same without replanning:
    :meth:`~tooluse.sim.executor.ExecutorOptions.noreplan`) or ``"paper"`` (the
    paper-faithful configuration: plain IK towards neutral, the base-frame return); their
    results go to ``<results_dir>/<protocol>-<execution>-execution/``.
    ``executor_options`` override fields of that execution's
    :class:`~tooluse.sim.executor.ExecutorOptions` for the runs (not for the teacher, so the
    demonstrations and models stay those of the execution); the results directory gets
    ``-<name>-<value>`` per override (sorted by name), e.g.
    ``extended-time_scaling-saturation/``.

    ``learn`` is the learning configuration of both methods: ``"default"`` (today's) or
    ``"robust"`` (:mod:`tooluse.model.robust`: for demonstrations as people give them);
    robust results go to ``<results_dir>/<protocol>...-robust/`` (after ``-demos-<n>``,
    before the executor overrides), on the same held-out points (they are accepted with
    the default configuration's model), so runs pair across ``learn`` run for run;
    ``summary.json`` records it.
    ``teacher`` is who demonstrates: ``"scripted"`` (default, :mod:`tooluse.sim.teacher`)
    or ``"human"`` (:mod:`tooluse.sim.human_teacher` with ``teacher_params``, a
    :class:`~tooluse.sim.human_teacher.HumanTeacherParams`, default the ``typical``
    preset); a human teacher's results go to ``...-human-<label>/`` (the preset's name, or
    ``custom-<digest>`` for one's own parameters, after the other suffixes), and every row
    and the summary record the teacher and its parameters.

    ``tool_specs`` are :class:`~tooluse.sim.toolspec.ToolSpec` objects of tools that are
    not built in (``load_tool_spec``); ``tools`` may then name them. They travel to the
    workers with the trial setup.

    ``perception`` ("truth", "noise" or "camera"; None: ``truth`` for the paper protocol,
    ``noise`` for the extended one) is how the planner gets P; ``look`` ("simulated",
    "kinematic" or "none") is how the robot looks before a camera run
    (:mod:`tooluse.experiment.perception`).

    Writes ``runs/<key>.parquet`` per run (appended as runs end; rerun to resume),
    ``runs.parquet`` (all runs), ``summary.json``, a Markdown table, the plots and, for
    the real sim, one timeline and one video per tool, and (``rrd``, with the ``viz``
    extra) one Rerun recording per tool of the same kept run: its demonstration, plan
    and episode.
    """
    args = check_protocol_arguments(
        protocol, results_dir, tools=tools, baseline=baseline, tool_arm=tool_arm,
        master_seed=master_seed, workers=workers, backend=backend, trial=trial,
        configs=configs, design=design, timelines=timelines, video=video, progress=progress,
        max_runs=max_runs, ray_address=ray_address, perception=perception, look=look,
        execution=execution, tool_specs=tool_specs, rrd=rrd, demos=demos,
        executor_options=executor_options, learn=learn, teacher=teacher,
        teacher_params=teacher_params,
    )
    return _run_checked(args, console)


def _run_checked(args: ProtocolArguments, console: Any = None) -> ProtocolResult:
    """:func:`run_protocol` after :func:`~tooluse.experiment.arguments.check_protocol_arguments`:
    the teaching, the runs and the report."""
    from tooluse.experiment import report

    protocol, out, tools, baseline = args.protocol, args.out, args.tools, args.baseline
    tool_arm, master_seed, workers, backend = (args.tool_arm, args.master_seed, args.workers,
                                               args.backend)
    configs, design, timelines, video = args.configs, args.design, args.timelines, args.video
    progress, max_runs, ray_address = args.progress, args.max_runs, args.ray_address
    perception, look, execution, rrd = args.perception, args.look, args.execution, args.rrd
    demos, overrides = args.demos, args.overrides
    given = _given_tools(tuple(args.tool_specs.values()))
    name, trial_fn, notes = resolve_trial(args.trial)
    learn, human = args.learn, args.teacher_params
    methods = (baseline, "dmp")
    trial_options: dict[str, Any] = {"look": look, "execution": execution}
    if overrides:
        trial_options["executor_options"] = overrides
    if human is not None:
        trial_options["teacher"] = {"name": "human", "label": human.label(),
                                    "params": human.to_dict()}
    if given:
        trial_options["tool_specs"] = tuple(given.values())
    if demos > 1:
        trial_options["demos"] = demos
    if learn != "default":
        trial_options["learn"] = learn
    setup = TrialSetup(teach_seed=master_seed, options=trial_options)
    teaching: dict[str, Callable[[], str]] = {}
    if name == "sim":
        from tooluse.experiment.runner import default_workers

        # the extended protocol's points are chosen with the taught demonstrations, and
        # several demonstrations are taught by the parent; else the run pool teaches, each
        # tool's runs starting once its demonstration is stored
        overlap = (protocol != "extended" and demos == 1 and backend == "process"
                   and (workers or default_workers()) > 1)
        if overlap:
            demo_dir, teaching = demonstration_jobs(out, tools, tool_arm, master_seed,
                                                    execution, tuple(given.values()), human)
        else:
            demo_dir = prepare_demonstrations(out, tools, tool_arm, master_seed, workers,
                                              execution, tuple(given.values()), human)
        if demos > 1:
            from tooluse.sim.teach_many import teach_many_to

            for tool in tools:
                teach_many_to(demo_dir, given.get(tool, tool), demos, tool_arm=tool_arm,
                              seed=teach_seed(master_seed, tool), execution=execution,
                              teacher=human)
        setup = TrialSetup(
            demo_dir=str(demo_dir), teach_seed=master_seed, options=trial_options
        )
    accept = None
    if name == "sim" and protocol == "extended":
        from tooluse.experiment.trial import goals_reachable

        # the one-demonstration model accepts the points: the same points for every demos
        # (and the default learning configuration: the same points for robust learning)
        one = {k: v for k, v in setup.options.items()
               if k not in ("demos", "learn", "teacher")}
        accept_setup = replace(setup, options=one)
        if human is not None:
            # and the scripted teacher's demonstration of this seed: the same points for
            # every teacher, so that a study of a human teacher pairs with the scripted one
            # point by point (the human model may find some of them out of reach: a failure
            # of its own, counted)
            points_dir = prepare_demonstrations(out / "points", tools, tool_arm, master_seed,
                                                workers, execution, tuple(given.values()))
            accept_setup = replace(accept_setup, demo_dir=str(points_dir))

        def accept(tool: str, pose: Any) -> bool:
            return goals_reachable(tool, tool_arm, pose, accept_setup)

    specs = build_specs(
        protocol, tools, methods, tool_arm=tool_arm, master_seed=master_seed,
        configs=configs, design=design, accept=accept, perception=perception,
    )
    if name == "sim" and (timelines or video):
        setup = replace(
            setup, artifact_keys=tuple(s.key for s in artifact_specs(specs)),
            artifact_dir=str(out / "artifacts"), video=video,
            rrd=rrd and _rerun_available(),
        )
    run_experiment(
        specs, out, trial=trial_fn, setup=setup, workers=workers, backend=backend,
        progress=progress, max_runs=max_runs, ray_address=ray_address, console=console,
        prepare=teaching,
    )
    wanted = {s.key for s in specs}
    rows = [r for r in load_results(out) if r["key"] in wanted]
    files: dict[str, Path] = {"runs": write_combined(out)}
    extra: dict[str, Any] = {"trial": name, "execution": execution, "learn": learn}
    if overrides:
        extra["executor_options"] = dict(overrides)
    if human is not None:
        extra["teacher"] = dict(trial_options["teacher"])
        if setup.demo_dir is not None:
            extra["teacher"]["redraws"] = teacher_redraws(Path(setup.demo_dir), tools)
    if setup.demo_dir is not None:
        extra["demonstrations"] = demonstration_verdicts(Path(setup.demo_dir), tools)
        for tool, verdict in extra["demonstrations"].items():
            if verdict and not verdict.get("success", True):
                notes.append(
                    f"{tool}: the teacher's own demonstration run failed the monitor "
                    f"({verdict.get('failure_reason')}: {verdict.get('message', '')}); the "
                    "models learn from it all the same"
                )
    if protocol == "paper":
        files.update(report.write_paper_report(rows, out, baseline, extra))
    else:
        files.update(report.write_extended_report(rows, out, baseline, extra))
    if name == "sim" and (timelines or video):
        files.update(_artifacts(rows, out, setup, timelines=timelines, video=video, notes=notes))
    if name == "sim" and rrd and (timelines or video):
        files.update(_recordings(rows, out, setup, notes))
    return ProtocolResult(protocol, out, rows, files, name, notes)


def _given_tools(tool_specs: Sequence[Any]) -> dict[str, Any]:
    """The experiment's tool specs by name (registered so that runs may name them)."""
    from tooluse.experiment.arguments import check_tool_specs
    from tooluse.experiment.scenarios import register_tool_names

    given = check_tool_specs(tool_specs)
    register_tool_names(list(given))
    return given


def _artifacts(
    rows: Sequence[dict[str, Any]],
    out: Path,
    setup: TrialSetup,
    *,
    timelines: bool,
    video: bool,
    notes: list[str],
) -> dict[str, Path]:
    """Timeline (and video) of one run per tool: from the plan and episode the worker kept,
    or, if the run was done before (resume), by rerunning it (runs are deterministic)."""
    from tooluse.experiment import report
    from tooluse.experiment.trial import artifact_paths, run_sim
    from tooluse.plan import Plan

    episode_mod = importlib.import_module("tooluse.sim.episode")
    art_dir = out / "artifacts"
    files: dict[str, Path] = {}
    by_key = {r["key"]: r for r in rows}
    for spec in artifact_specs([RunSpec.from_row(r) for r in rows]):
        row = by_key[spec.key]
        paths = artifact_paths(art_dir, spec)
        art = None
        if paths["plan"].exists() and paths["episode"].exists():
            plan = Plan.from_parquet(paths["plan"])
            episode = episode_mod.Episode.from_parquet(paths["episode"])
        else:
            try:
                _result, art = run_sim(spec, setup, keep=True)
            except ToolUseError as exc:
                notes.append(f"{spec.tool}: could not rerun {spec.key} for its timeline ({exc})")
                continue
            plan, episode = art.plan, art.episode
        if episode is None:
            notes.append(f"{spec.tool}: {spec.key} stopped before motion; no timeline")
            continue
        verdict = "success" if row["success"] else f"failure: {row['failure_reason']}"
        if timelines:
            files[f"timeline_{spec.tool}"] = report.plot_timeline(
                episode, plan, out / f"timeline_{spec.tool}.png",
                title=f"{spec.tool}: {spec.key} ({verdict})",
            )
        if video:
            if paths["video"].exists():
                files[f"video_{spec.tool}"] = paths["video"]
                continue
            if art is None:
                scene_mod = importlib.import_module("tooluse.sim.scene")
                final = spec.action_point
                if spec.moving:
                    from tooluse.experiment.trial import moved

                    final = moved(final, spec.move)
                from tooluse.experiment.trial import tool_for

                art_scene = scene_mod.build_scene(tool_for(spec.tool, setup),
                                                  tool_arm=spec.tool_arm, action_point=final)
            else:
                art_scene = art.scene
            path = _video(art_scene, episode, paths["video"], notes)
            if path is not None:
                files[f"video_{spec.tool}"] = path
    return files


def _recordings(
    rows: Sequence[dict[str, Any]], out: Path, setup: TrialSetup, notes: list[str]
) -> dict[str, Path]:
    """One Rerun recording per tool (``recording_<tool>.rrd``): the tool's demonstration,
    the kept run's plan and episode; skipped with a note without the ``viz`` extra."""
    from tooluse.experiment.trial import artifact_paths, save_recording

    viz = importlib.import_module("tooluse.viz")
    if not viz.rerun_available():
        notes.append("rrd: rerun-sdk is not installed (pip install 'tooluse[viz]'); "
                     "no Rerun recordings written")
        return {}
    files: dict[str, Path] = {}
    for spec in artifact_specs([RunSpec.from_row(r) for r in rows]):
        paths = artifact_paths(out / "artifacts", spec)
        if not paths["episode"].exists():
            notes.append(f"rrd: {spec.key} kept no episode; no recording for {spec.tool}")
            continue
        # written by the worker that ran it (or now, for a run done before: resume)
        if not paths["recording"].exists() and not save_recording(spec, paths, setup.demo_dir):
            notes.append(f"rrd: the recording of {spec.key} failed; skipped")
            continue
        target = out / f"recording_{spec.tool}.rrd"
        os.replace(paths["recording"], target)
        if paths["recording_notes"].exists():
            kept = json.loads(paths["recording_notes"].read_text())
            paths["recording_notes"].unlink()
            notes.extend(f"rrd: {n}" for n in kept if "step indices" not in n)
        files[f"recording_{spec.tool}"] = target
    return files


def _rerun_available() -> bool:
    try:
        return bool(importlib.import_module("tooluse.viz").rerun_available())
    except ImportError:
        return False


def _video(scene: Any, episode: Any, path: Path, notes: list[str]) -> Path | None:
    try:
        render = importlib.import_module("tooluse.sim.render")
    except ImportError:
        notes.append("video: tooluse.sim.render is not available; no video written")
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            # the kept runs' videos without multisampling: half the rendering time
            return Path(render.render_episode(scene, episode, path, antialias=False))
        except (ToolUseError, RuntimeError, OSError) as exc:
            notes.append(f"video: rendering failed ({exc}); skipped")
            return None


__all__ = [
    "LEARN_CONFIGS",
    "PERCEPTION_MODES",
    "PROTOCOLS",
    "ExtendedDesign",
    "ProtocolResult",
    "RunSpec",
    "build_specs",
    "load_results",
    "prepare_demonstrations",
    "resolve_trial",
    "run_experiment",
    "run_protocol",
]
