"""Tables of issue 22's held-out study: success per tool, teacher and learning configuration,
paired by point (McNemar) between teachers and between configurations, and the failures.

Each study is a results folder of ``tooluse experiment --protocol extended --nominal-only``;
pass them as NAME=FOLDER, where NAME is ``<teacher>/<learn>`` (e.g. ``scripted/default``,
``typical/robust``), once per seed:

    python scripts/teacher_study_report.py --seed 8 scripted/default=results/s8/extended \\
        typical/default=results/s8-typical/extended-human-typical ... -o study-s8.md
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from tooluse._atomic import atomic_write_text
from tooluse.experiment.runner import load_results
from tooluse.experiment.stats import paired_between, wilson_interval

METHODS = ("dmp", "sequential-joint")


def _rate(rows: list[dict], tool: str, method: str) -> tuple[int, int]:
    mine = [r for r in rows if r["tool"] == tool and r["method"] == method]
    return sum(bool(r["success"]) for r in mine), len(mine)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("studies", nargs="+", help="NAME=FOLDER (NAME: teacher/learn)")
    parser.add_argument("--seed", required=True)
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    studies: dict[str, list[dict]] = {}
    for item in args.studies:
        name, _, folder = item.partition("=")
        studies[name] = load_results(folder)
    tools = sorted({r["tool"] for rows in studies.values() for r in rows})
    out = [f"#### Seed {args.seed}: success (of 40 points per tool)", "",
           "| teacher / learning | " + " | ".join(f"{t} DMP | {t} baseline" for t in tools)
           + " |", "|---|" + "---|" * (2 * len(tools))]
    for name, rows in studies.items():
        cells = []
        for tool in tools:
            for method in METHODS:
                k, n = _rate(rows, tool, method)
                lo, hi = wilson_interval(k, n) if n else (float("nan"), float("nan"))
                cells.append(f"{k}/{n} [{100 * lo:.0f}-{100 * hi:.0f} %]")
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    out += ["", f"#### Seed {args.seed}: paired by point (A only / B only, McNemar exact p)", "",
            "| A vs B | method | " + " | ".join(tools) + " |",
            "|---|---|" + "---|" * len(tools)]
    names = list(studies)
    pairs = []  # the same learning with the scripted teacher first; default vs robust
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ta, la = a.split("/")
            tb, lb = b.split("/")
            if la == lb and "scripted" in (ta, tb):
                pairs.append((a, b) if ta == "scripted" else (b, a))
            elif ta == tb:
                pairs.append((a, b))
    for a, b in pairs:
        for method in METHODS:
            cells = []
            for tool in tools:
                ra = [r for r in studies[a] if r["tool"] == tool]
                rb = [r for r in studies[b] if r["tool"] == tool]
                pc = paired_between(ra, rb, method, a, b)
                cells.append(f"{pc.a_only} / {pc.b_only}, p = {pc.p_value:.2g}"
                             + (f" ({pc.unmatched} unmatched)" if pc.unmatched else ""))
            out.append(f"| {a} vs {b} | {method} | " + " | ".join(cells) + " |")
    out += ["", f"#### Seed {args.seed}: failures (method: reason x count)", "",
            "| teacher / learning | tool | DMP | baseline |", "|---|---|---|---|"]
    for name, rows in studies.items():
        for tool in tools:
            cells = []
            for method in METHODS:
                c = Counter(r["failure_reason"] for r in rows
                            if r["tool"] == tool and r["method"] == method and not r["success"])
                cells.append(", ".join(f"{k} x{v}" for k, v in c.most_common()) or "-")
            out.append(f"| {name} | {tool} | " + " | ".join(cells) + " |")
    text = "\n".join(out) + "\n"
    atomic_write_text(args.output, text)
    print(text)


if __name__ == "__main__":
    main()
