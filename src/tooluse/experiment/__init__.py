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

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tooluse._schema import TOOLS
from tooluse.errors import ToolUseError, ValidationError
from tooluse.experiment.runner import load_results, run_experiment, write_combined
from tooluse.experiment.scenarios import (
    PAPER_BASELINE,
    ExtendedDesign,
    RunSpec,
    extended_protocol,
    paper_protocol,
    run_seed_sequence,
)
from tooluse.experiment.trial import TRIALS, TrialFn, TrialSetup, sim_available

PROTOCOLS = ("paper", "extended")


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


def prepare_demonstrations(
    out_dir: Path, tools: Sequence[str], tool_arm: str, master_seed: int
) -> Path:
    """Teach each tool once at its seen configuration; store ``demos/<tool>.parquet``.

    A stored demonstration is reused (resume): every run, in any worker, learns from the
    very same recording.
    """
    from tooluse.experiment.trial import demo_path, teach_demonstration

    demo_dir = out_dir / "demos"
    for tool in tools:
        path = demo_path(demo_dir, tool)
        if not path.exists():
            demo = teach_demonstration(tool, tool_arm, teach_seed(master_seed, tool))
            demo.to_parquet(path)
    return demo_dir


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
) -> list[RunSpec]:
    if protocol == "paper":
        return paper_protocol(
            tools, methods, tool_arm=tool_arm, master_seed=master_seed, configs=configs
        )
    if protocol == "extended":
        specs = extended_protocol(
            tools, methods, design=design, tool_arm=tool_arm, master_seed=master_seed,
            accept=accept,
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
) -> ProtocolResult:
    """Run ``protocol`` ("paper" or "extended") into ``<results_dir>/<protocol>/``.

    Writes ``runs/<key>.parquet`` per run (appended as runs end; rerun to resume),
    ``runs.parquet`` (all runs), ``summary.json``, a Markdown table, the plots and, for
    the real sim, one timeline and one video per tool.
    """
    from tooluse.experiment import report

    for tool in tools:
        if tool not in TOOLS:
            raise ValidationError(f"tools must be among {list(TOOLS)}, got {tool!r}")
    name, trial_fn, notes = resolve_trial(trial)
    out = Path(results_dir) / protocol
    methods = (baseline, "dmp")
    setup = TrialSetup(teach_seed=master_seed)
    if name == "sim":
        demo_dir = prepare_demonstrations(out, tools, tool_arm, master_seed)
        setup = TrialSetup(demo_dir=str(demo_dir), teach_seed=master_seed)
    accept = None
    if name == "sim" and protocol == "extended":
        from tooluse.experiment.trial import goals_reachable

        def accept(tool: str, pose: Any) -> bool:
            return goals_reachable(tool, tool_arm, pose, setup)

    specs = build_specs(
        protocol, tools, methods, tool_arm=tool_arm, master_seed=master_seed,
        configs=configs, design=design, accept=accept,
    )
    run_experiment(
        specs, out, trial=trial_fn, setup=setup, workers=workers, backend=backend,
        progress=progress, max_runs=max_runs, ray_address=ray_address, console=console,
    )
    wanted = {s.key for s in specs}
    rows = [r for r in load_results(out) if r["key"] in wanted]
    files: dict[str, Path] = {"runs": write_combined(out)}
    if protocol == "paper":
        files.update(report.write_paper_report(rows, out, baseline))
    else:
        files.update(report.write_extended_report(rows, out, baseline))
    if name == "sim" and (timelines or video):
        files.update(_artifacts(rows, out, setup, timelines=timelines, video=video, notes=notes))
    return ProtocolResult(protocol, out, rows, files, name, notes)


def _artifacts(
    rows: Sequence[dict[str, Any]],
    out: Path,
    setup: TrialSetup,
    *,
    timelines: bool,
    video: bool,
    notes: list[str],
) -> dict[str, Path]:
    """For one run per tool (DMP at the seen configuration, else the first DMP run):
    rerun it (runs are deterministic) keeping its episode, then plot and film it."""
    from tooluse.experiment import report
    from tooluse.experiment.trial import run_sim

    files: dict[str, Path] = {}
    for tool in TOOLS:
        mine = [r for r in rows if r["tool"] == tool and r["method"] == "dmp"]
        if not mine:
            continue
        chosen = next((r for r in mine if r["region"] == "seen"), mine[0])
        spec = RunSpec.from_row(chosen)
        try:
            _result, art = run_sim(spec, setup, keep=True)
        except ToolUseError as exc:
            notes.append(f"{tool}: could not rerun {spec.key} for its timeline ({exc})")
            continue
        if art.episode is None:
            notes.append(f"{tool}: {spec.key} stopped before motion; no timeline")
            continue
        if timelines:
            files[f"timeline_{tool}"] = report.plot_timeline(
                art.episode, art.plan, out / f"timeline_{tool}.png",
                title=f"{tool}: {spec.key} ({'success' if chosen['success'] else 'failure'})",
            )
        if video:
            path = _video(art, out / f"run_{tool}.mp4", notes)
            if path is not None:
                files[f"video_{tool}"] = path
    return files


def _video(art: Any, path: Path, notes: list[str]) -> Path | None:
    import importlib

    try:
        render = importlib.import_module("tooluse.sim.render")
    except ImportError:
        notes.append("video: tooluse.sim.render is not available; no video written")
        return None
    fn = getattr(render, "render_episode", None) or getattr(render, "write_video", None)
    if fn is None:
        notes.append("video: tooluse.sim.render has no render_episode/write_video; skipped")
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = fn(art.scene, art.episode, path)
        except (ToolUseError, RuntimeError, OSError) as exc:
            notes.append(f"video: rendering failed ({exc}); skipped")
            return None
    return Path(result) if result is not None else path


__all__ = [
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
