"""Tables, summaries and plots of experiment results (matplotlib Agg, no pyplot state).

Everything here reads the rows the runner stored (``runner.load_results``): the report
can be rebuilt from ``results/`` at any time without rerunning anything.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tooluse._atomic import atomic_path, atomic_write_text
from tooluse._schema import TOOLS
from tooluse.experiment.scenarios import PAPER_BASELINE
from tooluse.experiment.stats import cell, cells, failure_taxonomy, group, paired_counts
from tooluse.experiment.trial import STAGES

Row = Mapping[str, Any]

#: Table I of the paper: (successes, trials) per tool for Sequential MPs (the baseline) and
#: Sequential MPs + DMPs.
PAPER_TABLE_I: dict[str, dict[str, tuple[int, int]]] = {
    "glue-pen": {"baseline": (8, 12), "dmp": (12, 12)},
    "drill": {"baseline": (4, 12), "dmp": (8, 12)},
    "tacker": {"baseline": (8, 12), "dmp": (11, 12)},
}
METHOD_LABELS = {
    "dmp": "Sequential MPs + DMPs",
    "sequential-joint": "Sequential MPs (joint)",
    "sequential-cartesian": "Sequential MPs (Cartesian)",
}
SYNTHETIC_WARNING = (
    "SYNTHETIC RESULTS: produced by the fake trial (random outcomes for testing the "
    "harness), not by the simulated robot; they say nothing about either method."
)


def _fmt(k: int, n: int) -> str:
    return f"{100.0 * k / n:.1f}% ({k}/{n})" if n else "-"


def _tools(rows: Sequence[Row]) -> list[str]:
    present = {r["tool"] for r in rows}
    return [t for t in TOOLS if t in present] + sorted(present - set(TOOLS))


def is_synthetic(rows: Sequence[Row]) -> bool:
    return any(r.get("trial") == "synthetic" for r in rows)


# --------------------------------------------------------------------------- Table I


def table_i(rows: Sequence[Row], baseline: str = PAPER_BASELINE) -> list[dict[str, Any]]:
    """Per tool: our (successes, trials) for the baseline and DMPs beside the paper's."""
    out = []
    for tool in _tools(rows):
        mine = [r for r in rows if r["tool"] == tool]
        base = [r for r in mine if r["method"] == baseline]
        dmp = [r for r in mine if r["method"] == "dmp"]
        paper = PAPER_TABLE_I.get(tool, {"baseline": (0, 0), "dmp": (0, 0)})  # not in the paper
        pc = paired_counts(mine, "dmp", baseline)
        out.append(
            {
                "tool": tool,
                "baseline_method": baseline,
                "ours_baseline": (sum(bool(r["success"]) for r in base), len(base)),
                "ours_dmp": (sum(bool(r["success"]) for r in dmp), len(dmp)),
                "paper_baseline": paper["baseline"],
                "paper_dmp": paper["dmp"],
                "mcnemar_p": pc.p_value,
            }
        )
    return out


def table_i_markdown(rows: Sequence[Row], baseline: str = PAPER_BASELINE) -> str:
    lines = []
    if is_synthetic(rows):
        lines += [f"> {SYNTHETIC_WARNING}", ""]
    lines += [
        "| Tool | Sequential MPs (paper) | Sequential MPs (ours) "
        "| Sequential MPs + DMPs (paper) | Sequential MPs + DMPs (ours) | McNemar p (ours) |",
        "|---|---|---|---|---|---|",
    ]
    for t in table_i(rows, baseline):
        lines.append(
            f"| {t['tool']} | {_fmt(*t['paper_baseline'])} | {_fmt(*t['ours_baseline'])} "
            f"| {_fmt(*t['paper_dmp'])} | {_fmt(*t['ours_dmp'])} | {t['mcnemar_p']:.3g} |"
        )
    lines += [
        "",
        f"Baseline: `{baseline}` (end-to-end start/end poses per primitive, IK + joint-space "
        f"motion). Ours: simulated Baxter, one {_teacher_words(rows)} demonstration per tool.",
    ]
    return "\n".join(lines) + "\n"


def _teacher_words(rows: Sequence[Row]) -> str:
    """Who demonstrated, as the rows record it: "scripted" or "human-like (typical)"."""
    labels = sorted({str(r.get("teacher_label") or "") for r in rows
                     if r.get("teacher") == "human"})
    return f"human-like ({', '.join(labels)})" if labels else "scripted"


def table_i_rich(rows: Sequence[Row], baseline: str = PAPER_BASELINE) -> Any:
    from rich.table import Table

    title = "Table I: success rate of tool use (paper vs this reproduction)"
    if is_synthetic(rows):
        title += "\n[bold red]" + SYNTHETIC_WARNING + "[/]"
    table = Table(title=title)
    table.add_column("Tool")
    table.add_column("Seq. MPs (paper)", justify="right")
    table.add_column("Seq. MPs (ours)", justify="right")
    table.add_column("Seq. MPs + DMPs (paper)", justify="right")
    table.add_column("Seq. MPs + DMPs (ours)", justify="right")
    table.add_column("McNemar p", justify="right")
    for t in table_i(rows, baseline):
        table.add_row(
            t["tool"],
            _fmt(*t["paper_baseline"]),
            _fmt(*t["ours_baseline"]),
            _fmt(*t["paper_dmp"]),
            _fmt(*t["ours_dmp"]),
            f"{t['mcnemar_p']:.3g}",
        )
    return table


# --------------------------------------------------------------------------- summaries


def replanned(rows: Sequence[Row]) -> dict[str, dict[str, int]]:
    """Per ``tool/method``: runs the executor replanned with joint-space transits, and how
    many of them succeeded (only cells that have some); ``wider``/``wider_successes``: those
    of them that only the wider replanning rules made pass (``ExecutorOptions.replan_on``
    etc.), which the rules before would have refused (``details["refused_before"]``)."""
    out: dict[str, dict[str, int]] = {}
    for r in rows:
        details = r.get("details") or {}
        if isinstance(details, str):
            try:
                details = json.loads(details)
            except ValueError:
                details = {}
        if not isinstance(details, dict) or not details.get("transits"):
            continue
        cell_ = out.setdefault(f"{r['tool']}/{r['method']}",
                               {"runs": 0, "successes": 0, "wider": 0, "wider_successes": 0})
        cell_["runs"] += 1
        cell_["successes"] += int(bool(r.get("success")))
        if details.get("refused_before"):
            cell_["wider"] += 1
            cell_["wider_successes"] += int(bool(r.get("success")))
    return out


def summary(rows: Sequence[Row], baseline: str = PAPER_BASELINE) -> dict[str, Any]:
    """Per tool and method (and per condition): trials, successes, stages, failures, CIs;
    McNemar's exact test per tool (DMP vs baseline, paired by configuration and draw)."""
    per_tool: dict[str, Any] = {}
    for (tool, method), c in cells(rows, "tool", "method").items():
        per_tool.setdefault(tool, {"methods": {}})["methods"][method] = c.to_dict()
    for tool in per_tool:
        mine = [r for r in rows if r["tool"] == tool]
        per_tool[tool]["mcnemar_dmp_vs_baseline"] = paired_counts(mine, "dmp", baseline).to_dict()
    per_condition: dict[str, Any] = {}
    for (tool, condition, method), c in cells(rows, "tool", "condition", "method").items():
        per_condition.setdefault(tool, {}).setdefault(condition, {})[method] = c.to_dict()
    per_region: dict[str, Any] = {}
    for (tool, region, method), c in cells(rows, "tool", "region", "method").items():
        per_region.setdefault(tool, {}).setdefault(region, {})[method] = c.to_dict()
    taxonomy = {
        f"{tool}/{method}": counts
        for (tool, method), counts in failure_taxonomy(rows, "tool", "method").items()
    }
    return {
        "kind": "experiment-summary",
        "schema_version": 1,
        "synthetic": is_synthetic(rows),
        "note": SYNTHETIC_WARNING if is_synthetic(rows) else "simulated Baxter (MuJoCo)",
        "protocols": sorted({r["protocol"] for r in rows}),
        "master_seeds": sorted({int(r["master_seed"]) for r in rows}),
        "baseline_method": baseline,
        "n_runs": len(rows),
        "stages": list(STAGES),
        "tools": per_tool,
        "conditions": per_condition,
        "regions": per_region,
        "failure_taxonomy": taxonomy,
        "replanned": replanned(rows),
        "perception": perception_summary(rows),
        "paper_table_i": {t: {m: list(v) for m, v in d.items()} for t, d in PAPER_TABLE_I.items()},
    }


def perception_summary(rows: Sequence[Row]) -> dict[str, Any]:
    """Per perception mode: runs, runs that failed at perception, and the detected-vs-true
    errors (median / 95th percentile / max, mm and deg) over the runs where P was seen.

    Both methods of a pair see the same P, so the errors are taken once per pair.
    """
    out: dict[str, Any] = {}
    by_mode: dict[str, list[Row]] = {}
    for r in rows:  # rows written before the perception column count as "unknown"
        by_mode.setdefault(str(r.get("perception") or "unknown"), []).append(r)
    for mode, members in sorted(by_mode.items()):
        seen: dict[str, tuple[float, float]] = {}
        for r in members:
            dp, dr = r.get("perception_position_error"), r.get("perception_orientation_error")
            if dp is not None and dr is not None:
                seen[str(r.get("pair_key", r.get("key")))] = (float(dp), float(dr))
        entry: dict[str, Any] = {
            "runs": len(members),
            "perception_failures": sum(r.get("failure_reason") == "perception" for r in members),
            "pairs_seen": len(seen),
        }
        if seen:
            err = np.array(list(seen.values()))
            for name, column, scale in (("position_mm", 0, 1e3),
                                        ("orientation_deg", 1, 180.0 / np.pi)):
                values = err[:, column] * scale
                entry[name] = {
                    "median": float(np.median(values)),
                    "p95": float(np.percentile(values, 95)),
                    "max": float(np.max(values)),
                }
        out[mode] = entry
    return out


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")
    return Path(path)


def extended_markdown(rows: Sequence[Row], baseline: str = PAPER_BASELINE) -> str:
    """Per tool x condition x method success with Wilson 95% CIs, McNemar per tool."""
    lines = []
    if is_synthetic(rows):
        lines += [f"> {SYNTHETIC_WARNING}", ""]
    lines += [
        "| Tool | Condition | Method | Success | Wilson 95% |",
        "|---|---|---|---|---|",
    ]
    for (tool, condition, method), c in cells(rows, "tool", "condition", "method").items():
        lines.append(
            f"| {tool} | {condition} | {method} | {_fmt(c.successes, c.trials)} "
            f"| [{100 * c.ci_low:.1f}%, {100 * c.ci_high:.1f}%] |"
        )
    lines += ["", "| Tool | Region | Method | Success | Wilson 95% |", "|---|---|---|---|---|"]
    for (tool, region, method), c in cells(rows, "tool", "region", "method").items():
        lines.append(
            f"| {tool} | {region} | {method} | {_fmt(c.successes, c.trials)} "
            f"| [{100 * c.ci_low:.1f}%, {100 * c.ci_high:.1f}%] |"
        )
    lines += [
        "",
        "| Tool | Pairs | both | DMP only | baseline only | neither | McNemar exact p |",
        "|---|---|---|---|---|---|---|",
    ]
    for tool in _tools(rows):
        pc = paired_counts([r for r in rows if r["tool"] == tool], "dmp", baseline)
        lines.append(
            f"| {tool} | {pc.n} | {pc.both} | {pc.a_only} | {pc.b_only} | {pc.neither} "
            f"| {pc.p_value:.3g} |"
        )
    lines += ["", "Failure taxonomy (first failed stage : reason):", ""]
    for (tool, method), counts in failure_taxonomy(rows, "tool", "method").items():
        items = ", ".join(f"{k} {v}" for k, v in counts.items())
        lines.append(f"- {tool} / {method}: {items}")
    again = replanned(rows)
    if again:
        lines += ["", "Replanned with joint-space transits (runs, of them successes; of those, "
                  "made to pass only by the wider rules that the rules before refuse):", ""]
        lines += [f"- {k}: {v['runs']}, {v['successes']}; wider rules {v['wider']}, "
                  f"{v['wider_successes']}" for k, v in again.items()]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- plots


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    return Path(path)


def _methods(rows: Sequence[Row]) -> list[str]:
    present = {r["method"] for r in rows}
    order = [PAPER_BASELINE, "sequential-cartesian", "dmp"]
    return [m for m in order if m in present] + sorted(present - set(order))


def plot_top_view(rows: Sequence[Row], path: str | os.PathLike[str]) -> Path:
    """Fig. 14 style: top view of the configurations, success/failure marked per method.

    Horizontal axis: y (robot's left to the left), vertical: x (forward up). Each
    configuration shows one marker per method side by side; filled green = success,
    red cross = failure; the seen configuration is ringed.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    tools = _tools(rows)
    methods = _methods(rows)
    markers = ["s", "^", "o", "D"]
    fig = Figure(figsize=(4.2 * max(1, len(tools)), 4.6), layout="constrained")
    for i, tool in enumerate(tools):
        ax = fig.add_subplot(1, max(1, len(tools)), i + 1)
        mine = [r for r in rows if r["tool"] == tool]
        offsets = np.linspace(-0.015, 0.015, len(methods)) if len(methods) > 1 else [0.0]
        for r in mine:
            if r["region"] == "seen" and r["method"] == methods[0]:
                ax.scatter(r["y"], r["x"], s=520, facecolors="none", edgecolors="tab:green",
                           linewidths=2.0, zorder=1)
        for m, method, dy in zip(range(len(methods)), methods, offsets, strict=True):
            for r in (r for r in mine if r["method"] == method):
                ok = bool(r["success"])
                ax.scatter(
                    r["y"] - dy, r["x"], marker=markers[m % len(markers)] if ok else "x",
                    s=70, c="tab:green" if ok else "tab:red", zorder=2,
                )
        ax.set_title(tool)
        ax.set_xlabel("y (m), robot's left to the left")
        ax.invert_xaxis()
        ax.set_ylabel("x (m), forward")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    handles = [
        Line2D([], [], marker=markers[m % len(markers)], ls="", c="tab:green",
               label=f"{METHOD_LABELS.get(method, method)}: success")
        for m, method in enumerate(methods)
    ]
    handles += [
        Line2D([], [], marker="x", ls="", c="tab:red", label="failure"),
        Line2D([], [], marker="o", ls="", mfc="none", mec="tab:green", ms=14,
               label="seen in the demonstration"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    title = "Configurations (top view); markers left to right: " + ", ".join(methods)
    if is_synthetic(rows):
        title += "\nSYNTHETIC (fake trial)"
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_timeline(episode: Any, plan: Any, path: str | os.PathLike[str], title: str = "") -> Path:
    """Fig. 11-13 style: S1, S2, G2, tool-tip height and button travel over time."""
    from matplotlib.figure import Figure

    t = np.asarray(episode.times)
    tool_arm = episode.tool_arm
    button_arm = "left" if tool_arm == "right" else "right"
    steps = list(plan.steps)
    index = np.asarray(episode.step_index)
    arm_of = np.array([s.arm for s in steps] + [""], dtype=object)
    active = arm_of[np.where(index >= 0, index, len(steps))]
    s1 = (active == tool_arm).astype(float)
    s2 = (active == button_arm).astype(float)
    g2 = np.asarray(episode.gripper_opening[button_arm])
    tip_z = np.asarray(episode.tip_positions)[:, 2]
    travel = np.asarray(episode.button_travel) * 1000.0
    series = [
        (f"S1 ({tool_arm})", s1, "active"),
        (f"S2 ({button_arm})", s2, "active"),
        (f"G2 ({button_arm})", g2, "opening"),
        ("tool tip z", tip_z, "m"),
        ("button travel", travel, "mm"),
    ]
    fig = Figure(figsize=(8, 7), layout="constrained")
    axes = fig.subplots(len(series), 1, sharex=True)
    for ax, (label, values, unit) in zip(axes, series, strict=True):
        ax.plot(t, values, lw=1.4)
        ax.set_ylabel(f"{label}\n[{unit}]", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or f"{episode.tool}: one run ({episode.plan_method})", fontsize=10)
    return _save(fig, path)


def _rate_ci(members: Sequence[Row]) -> tuple[float, float, float]:
    c = cell(members)
    return c.rate, c.ci_low, c.ci_high


def _success_panels(
    rows: Sequence[Row],
    all_rows: Sequence[Row],
    path: str | os.PathLike[str],
    binned: Callable[[Sequence[Row]], list[tuple[float, Sequence[Row]]]],
    dodge: float,
    xlabel: str,
) -> Path:
    """One panel per tool: success rate with Wilson 95% bars per method over ``binned`` x."""
    from matplotlib.figure import Figure

    tools = _tools(rows) or _tools(all_rows)
    fig = Figure(figsize=(4.2 * max(1, len(tools)), 3.8), layout="constrained")
    for i, tool in enumerate(tools):
        ax = fig.add_subplot(1, max(1, len(tools)), i + 1)
        for j, method in enumerate(_methods(rows)):
            mine = [r for r in rows if r["tool"] == tool and r["method"] == method]
            xs, ys, lo, hi = [], [], [], []
            for x, members in binned(mine):
                rate, ca, cb = _rate_ci(members)
                xs.append(x + dodge * (j - 0.5))
                ys.append(rate)
                lo.append(rate - ca)
                hi.append(cb - rate)
            ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, label=method)
        ax.set_title(tool)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    if is_synthetic(all_rows):
        fig.suptitle("SYNTHETIC (fake trial)", fontsize=10)
    return _save(fig, path)


def plot_success_vs_noise(rows: Sequence[Row], path: str | os.PathLike[str]) -> Path:
    """Success (Wilson 95% bars) against the marker position noise, per tool and method."""
    noisy = [r for r in rows if r["condition"].startswith("noise-")]

    def by_noise(mine: Sequence[Row]) -> list[tuple[float, Sequence[Row]]]:
        groups = group(mine, "noise_position_sigma", "noise_orientation_sigma")
        return [(sp * 1000.0, members) for (sp, _sr), members in sorted(groups.items())]

    return _success_panels(
        noisy, rows, path, by_noise, 0.1,
        "marker noise: position sigma (mm) [orientation 0/1/2 deg]",
    )


def plot_success_vs_distance(
    rows: Sequence[Row], path: str | os.PathLike[str], bins: Sequence[float] | None = None
) -> Path:
    """Success (Wilson 95% bars) against the distance of P from the seen P (no noise)."""
    nominal = [r for r in rows if r["condition"] in ("nominal", "noise-0mm-0deg")]
    edges = list(bins) if bins is not None else [0.0, 0.05, 0.10, 0.15, 0.20, 0.25, 0.40]

    def by_distance(mine: Sequence[Row]) -> list[tuple[float, Sequence[Row]]]:
        out: list[tuple[float, Sequence[Row]]] = []
        for a, b in itertools.pairwise(edges):
            members = [r for r in mine if a <= r["distance_from_seen"] < b]
            if members:
                out.append((100.0 * (a + b) / 2, members))
        return out

    return _success_panels(
        nominal, rows, path, by_distance, 0.4, "distance of P from the seen P (cm)"
    )


# --------------------------------------------------------------------------- writers


def write_paper_report(
    rows: Sequence[Row],
    out_dir: str | os.PathLike[str],
    baseline: str = PAPER_BASELINE,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Path]:
    """summary.json (plus ``extra`` entries), table_i.md, top_view.png under ``out_dir``."""
    out = Path(out_dir)
    files = {
        "summary": write_json(out / "summary.json", {**summary(rows, baseline), **(extra or {})}),
        "table": out / "table_i.md",
        "top_view": plot_top_view(rows, out / "top_view.png"),
    }
    atomic_write_text(files["table"], table_i_markdown(rows, baseline))
    return files


def write_extended_report(
    rows: Sequence[Row],
    out_dir: str | os.PathLike[str],
    baseline: str = PAPER_BASELINE,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Path]:
    """summary.json, extended.md, success_vs_noise.png, success_vs_distance.png."""
    out = Path(out_dir)
    files = {
        "summary": write_json(out / "summary.json", {**summary(rows, baseline), **(extra or {})}),
        "table": out / "extended.md",
        "noise": plot_success_vs_noise(rows, out / "success_vs_noise.png"),
        "distance": plot_success_vs_distance(rows, out / "success_vs_distance.png"),
        "top_view": plot_top_view(
            [r for r in rows if r["condition"] in ("nominal", "noise-0mm-0deg")],
            out / "top_view.png",
        ),
    }
    atomic_write_text(files["table"], extended_markdown(rows, baseline))
    return files


__all__ = [
    "METHOD_LABELS",
    "PAPER_TABLE_I",
    "SYNTHETIC_WARNING",
    "extended_markdown",
    "is_synthetic",
    "perception_summary",
    "plot_success_vs_distance",
    "plot_success_vs_noise",
    "plot_timeline",
    "plot_top_view",
    "summary",
    "table_i",
    "table_i_markdown",
    "table_i_rich",
    "write_extended_report",
    "write_json",
    "write_paper_report",
]
