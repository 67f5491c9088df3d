"""Tables of issue 22's study of several human demonstrations: success with 1, 3 and 5
demonstrations (paired by point), the frames the models chose, and whether the plan's
confidence figure (the Mahalanobis distance of P' from the demonstrated action points)
predicts the failures (the area under its ROC curve: 0.5 = no better than chance).

    python scripts/demos_study_report.py -o demos.md default=results/demos-default \\
        robust=results/demos-robust

Each folder holds ``extended-...`` results of ``tooluse experiment --demos 1|3|5``; the
learning configuration is the name before ``=``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

from tooluse._atomic import atomic_write_text
from tooluse.demo import load_demonstration
from tooluse.errors import ToolUseError
from tooluse.experiment.runner import load_results
from tooluse.experiment.stats import paired_between
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.model.confidence import mahalanobis


def _folders(root: Path) -> dict[int, Path]:
    out = {}
    for d in sorted(root.iterdir()):
        if d.is_dir() and (d / "runs").is_dir():
            n = int(d.name.split("-demos-")[1].split("-")[0]) if "-demos-" in d.name else 1
            out[n] = d
    return dict(sorted(out.items()))


def _demos(folder: Path, tool: str, n: int) -> list:
    names = [f"{tool}.parquet"] + [f"{tool}-{k}.parquet" for k in range(1, n)]
    return [load_demonstration(folder / "demos" / x) for x in names]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("studies", nargs="+", help="LEARN=ROOT")
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    out: list[str] = []
    for item in args.studies:
        learn, _, root = item.partition("=")
        folders = _folders(Path(root))
        rows = {n: load_results(f) for n, f in folders.items()}
        tools = sorted({r["tool"] for rs in rows.values() for r in rs})
        out += [f"#### {learn}: success of the DMP method (of 20 points per tool)", "",
                "| demonstrations | " + " | ".join(tools) + " |", "|---|" + "---|" * len(tools)]
        for n, rs in rows.items():
            cells = []
            for t in tools:
                mine = [r for r in rs if r["tool"] == t and r["method"] == "dmp"]
                cells.append(f"{sum(bool(r['success']) for r in mine)}/{len(mine)}")
            out.append(f"| {n} | " + " | ".join(cells) + " |")
        out += ["", f"#### {learn}: paired by point (A only / B only, McNemar p), DMP", "",
                "| A vs B | " + " | ".join(tools) + " |", "|---|" + "---|" * len(tools)]
        counts = list(rows)
        for i, a in enumerate(counts):
            for b in counts[i + 1:]:
                cells = []
                for t in tools:
                    pc = paired_between([r for r in rows[a] if r["tool"] == t],
                                        [r for r in rows[b] if r["tool"] == t], "dmp")
                    cells.append(f"{pc.a_only} / {pc.b_only}, p = {pc.p_value:.2g}")
                out.append(f"| {a} vs {b} | " + " | ".join(cells) + " |")
        out += ["", f"#### {learn}: frames chosen (segment: frame)", "",
                "| demonstrations | tool | frames |", "|---|---|---|"]
        scores: list[tuple[float, bool]] = []
        for n, folder in folders.items():
            for t in tools:
                demos = _demos(folder, t, n)
                try:
                    model = ToolUseModel.learn(demos if n > 1 else demos[0],
                                               robust=learn == "robust")
                except ToolUseError as exc:
                    out.append(f"| {n} | {t} | not learned: {type(exc).__name__} "
                               f"({str(exc)[:90]}...) |")
                    continue
                frames = ", ".join(f"{s.label}: {s.frame}" for s in model.segments
                                   if s.kind == "motion")
                out.append(f"| {n} | {t} | {frames} |")
                if n > 1:
                    points = [d.action_point() for d in demos]
                    for r in rows[n]:
                        if r["tool"] == t and r["method"] == "dmp":
                            p = Pose(np.array([r["x"], r["y"], r["z"]]),
                                     np.array([r["qx"], r["qy"], r["qz"], r["qw"]]))
                            scores.append((mahalanobis(p, points), not r["success"]))
        out += ["", f"#### {learn}: does the confidence figure predict failures?", ""]
        failed = [s for s, f in scores if f]
        passed = [s for s, f in scores if not f]
        if failed and passed:
            auc = mannwhitneyu(failed, passed).statistic / (len(failed) * len(passed))
            out.append(f"{len(scores)} plans from 3 or 5 demonstrations: Mahalanobis distance "
                       f"median {np.median(failed):.2f} for the {len(failed)} failures, "
                       f"{np.median(passed):.2f} for the {len(passed)} successes; ROC AUC "
                       f"{auc:.2f} (0.5: chance).")
        else:
            out.append(f"{len(scores)} plans from 3 or 5 demonstrations, {len(failed)} "
                       "failures: nothing to predict.")
        out.append("")
    text = "\n".join(out) + "\n"
    atomic_write_text(args.output, text)
    print(text)


if __name__ == "__main__":
    main()
