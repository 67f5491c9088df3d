"""One, three or five demonstrations, side by side, on the same held-out points.

:func:`compare_demos` runs the DMP method of the extended protocol (its held-out points,
accepted by the one-demonstration model so that they are the same for every count) once
per demonstration count ``n`` into ``<results>/demos-<n>/``, with the demonstrations of
:mod:`tooluse.sim.teach_many` (shared, in ``<results>/demos/``: the first is the paper's one),
and pairs the runs by key across counts: success per count and tool with Wilson intervals,
exact McNemar tests between counts, and the frames each model chose per segment.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tooluse._schema import TOOLS, check_arm
from tooluse._validate import as_int, seen
from tooluse.errors import ValidationError
from tooluse.experiment.arguments import check_workers
from tooluse.experiment.scenarios import ExtendedDesign, check_perception
from tooluse.experiment.stats import paired_counts, wilson_interval
from tooluse.experiment.trial import TrialSetup, learn_model


def compare_demos(
    results_dir: str | os.PathLike[str],
    counts: Sequence[int] = (1, 3, 5),
    *,
    tools: Sequence[str] = TOOLS,
    design: ExtendedDesign | None = None,
    tool_arm: str = "right",
    master_seed: int = 0,
    workers: int | None = None,
    perception: str = "truth",
    progress: bool = False,
) -> dict[str, Any]:
    """Run and compare (see the module doc); returns the summary (JSON-able). Every argument
    is checked before anything is taught: ``counts`` are 1 to
    :data:`~tooluse.sim.teach_many.MAX_DEMOS`, distinct, at least one."""
    from tooluse.experiment import teach_seed
    from tooluse.experiment.runner import run_experiment
    from tooluse.experiment.trial import sim_trial
    from tooluse.sim.teach_many import teach_many_to

    counts = check_counts(counts)
    out = _check_common(results_dir, tools, design, tool_arm, master_seed, perception)
    check_workers(workers, "process")
    if not isinstance(progress, bool):
        raise ValidationError(f"progress must be True or False, got {seen(progress)}")
    for tool in tools:
        teach_many_to(out / "demos", tool, max(counts), tool_arm=tool_arm,
                      seed=teach_seed(master_seed, tool), execution="aware")
    specs, base = held_out_specs(out, tools=tools, design=design, tool_arm=tool_arm,
                                 master_seed=master_seed, perception=perception)
    for n in counts:
        run_experiment(specs, out / f"demos-{n}", trial=sim_trial, setup=_setup(base, n),
                       workers=workers, progress=progress)
    return summarise(out, counts, specs, base, perception)


def check_counts(counts: object) -> tuple[int, ...]:
    """The demonstration counts of :func:`compare_demos`: 1 to ``MAX_DEMOS`` each, distinct."""
    from tooluse.sim.teach_many import check_demo_count

    if isinstance(counts, str | bytes) or not isinstance(counts, Sequence) or not counts:
        raise ValidationError(f"counts must be a non-empty list of demonstration counts such "
                              f"as (1, 3, 5), got {seen(counts)}")
    out = tuple(check_demo_count(f"counts[{i}]", n) for i, n in enumerate(counts))
    if len(set(out)) != len(out):
        raise ValidationError(f"counts names a count twice, got {seen(counts)}")
    return out


def _check_common(results_dir: object, tools: object, design: object, tool_arm: object,
                  master_seed: object, perception: object) -> Path:
    """The arguments :func:`compare_demos` and :func:`held_out_specs` share."""
    from tooluse.experiment.arguments import MAX_SEED, check_tools

    try:
        out = Path(os.fspath(results_dir))  # type: ignore[call-overload]
    except TypeError as exc:
        raise ValidationError(f"results_dir must be a path, got {seen(results_dir)}") from exc
    check_tools(tools, {})
    check_arm("tool_arm", tool_arm)  # type: ignore[arg-type]
    as_int("master_seed", master_seed, low=0, high=MAX_SEED)
    if not isinstance(perception, str):
        raise ValidationError(f"perception must be a name, got {seen(perception)}")
    check_perception(perception)
    if design is not None and not isinstance(design, ExtendedDesign):
        raise ValidationError(f"design must be a tooluse.experiment.ExtendedDesign or None, got "
                              f"{seen(design)}")
    return out


def _setup(base: TrialSetup, n: int) -> TrialSetup:
    options = dict(base.options)
    if n > 1:
        options["demos"] = n
    return TrialSetup(demo_dir=base.demo_dir, teach_seed=base.teach_seed, options=options)


def summarise(
    out: Path, counts: Sequence[int], specs: Sequence[Any], base: TrialSetup, perception: str
) -> dict[str, Any]:
    """Pair the stored runs of every count by key (runs missing in a count are left out of
    its pairs) and collect the frames of each count's models."""
    from tooluse.experiment.runner import load_results

    tools = sorted({s.tool for s in specs})
    wanted = {s.key for s in specs}
    rows: list[dict[str, Any]] = []
    frames: dict[str, Any] = {}
    for n in counts:
        d = out / f"demos-{n}"
        got = load_results(d) if d.exists() else []
        rows += [{**r, "method": f"dmp-{n}demo", "pair_key": r["key"]} for r in got
                 if r["key"] in wanted]
        for tool in tools:
            model = learn_model(next(s for s in specs if s.tool == tool), _setup(base, n))
            frames.setdefault(tool, {})[str(n)] = {
                s.label: {"frame": s.frame, "reason": s.frame_reason}
                for s in model.segments if s.kind == "motion"
            }
    summary: dict[str, Any] = {"counts": list(counts), "tools": tools,
                               "n_points": len(specs) // max(len(tools), 1),
                               "perception": perception, "success": {}, "mcnemar": {},
                               "frames": frames}
    for group in [*tools, "all"]:
        mine = [r for r in rows if group == "all" or r["tool"] == group]
        summary["success"][group] = {}
        for n in counts:
            cell = [r for r in mine if r["method"] == f"dmp-{n}demo"]
            k = sum(bool(r["success"]) for r in cell)
            lo, hi = wilson_interval(k, len(cell)) if cell else (0.0, 1.0)
            summary["success"][group][str(n)] = {"successes": k, "trials": len(cell),
                                                 "ci95": [lo, hi]}
        summary["mcnemar"][group] = {}
        for i, a in enumerate(counts):
            for b in counts[i + 1:]:
                pc = paired_counts(mine, f"dmp-{a}demo", f"dmp-{b}demo")
                summary["mcnemar"][group][f"{a}v{b}"] = pc.to_dict()
    failures: dict[str, dict[str, int]] = {}
    for r in rows:
        if not r["success"]:
            reasons = failures.setdefault(r["method"], {})
            reasons[r["failure_reason"]] = reasons.get(r["failure_reason"], 0) + 1
    summary["failures"] = failures
    return summary


def held_out_specs(
    results_dir: str | os.PathLike[str], *, tools: Sequence[str] = TOOLS,
    design: ExtendedDesign | None = None, tool_arm: str = "right", master_seed: int = 0,
    perception: str = "truth",
) -> tuple[list[Any], TrialSetup]:
    """The DMP runs of :func:`compare_demos` and the one-demonstration setup (for running
    the counts in separate processes, then :func:`summarise`)."""
    from tooluse.experiment import build_specs
    from tooluse.experiment.trial import goals_reachable

    _check_common(results_dir, tools, design, tool_arm, master_seed, perception)
    base = TrialSetup(demo_dir=str(Path(results_dir) / "demos"), teach_seed=master_seed,
                      options={"look": "simulated", "execution": "aware"})

    def accept(tool: str, pose: Any) -> bool:
        return goals_reachable(tool, tool_arm, pose, base)

    specs = build_specs("extended", tools, ("dmp",), tool_arm=tool_arm,
                        master_seed=master_seed, design=design, accept=accept,
                        perception=perception)
    return specs, base


def summary_markdown(summary: dict[str, Any]) -> str:
    """The comparison as Markdown tables (success per count; McNemar; frames)."""
    counts = summary["counts"]
    lines = ["| tool | " + " | ".join(f"{n} demo{'s' if n > 1 else ''}" for n in counts)
             + " |", "|---|" + "---|" * len(counts)]
    for group, cells in summary["success"].items():
        row = []
        for n in counts:
            c = cells[str(n)]
            row.append(f"{c['successes']}/{c['trials']} [{c['ci95'][0]:.2f}, {c['ci95'][1]:.2f}]")
        lines.append(f"| {group} | " + " | ".join(row) + " |")
    lines += ["", "| tool | pair | only first | only second | exact McNemar p |",
              "|---|---|---|---|---|"]
    for group, tests in summary["mcnemar"].items():
        for pair, t in tests.items():
            lines.append(f"| {group} | {pair} | {t['a_only']} | {t['b_only']} | "
                         f"{t['mcnemar_exact_p']:.3g} |")
    lines += ["", "| tool | segment | " + " | ".join(f"{n} demo" for n in counts) + " |",
              "|---|---|" + "---|" * len(counts)]
    for tool, by_n in summary["frames"].items():
        labels = list(by_n[str(counts[0])])
        for label in labels:
            cells = []
            for n in counts:
                f = by_n[str(n)].get(label, {})
                clear = "data" if f.get("reason", "").startswith("data: the goal") else "rule"
                cells.append(f"{f.get('frame', '-')} ({clear if n > 1 else 'rule'})")
            lines.append(f"| {tool} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def copy_demonstrations(source: str | os.PathLike[str], target: str | os.PathLike[str]) -> None:
    """Copy taught demonstrations (``*.parquet``) into another results' ``demos/``."""
    dst = Path(target)
    dst.mkdir(parents=True, exist_ok=True)
    for p in Path(source).glob("*.parquet"):
        if not (dst / p.name).exists():
            shutil.copy2(p, dst / p.name)
