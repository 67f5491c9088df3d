"""Segment 1,000 script-only human demonstrations per tool and level, with today's and the
robust segmentation, against the intended structure (issue 22; docs/experiment.md).

    python scripts/segmentation_study.py -o results/segmentation [--n 1000] [--first-seed 100000]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tooluse._atomic import atomic_write_text
from tooluse._schema import TOOLS
from tooluse.experiment.segmentation import segmentation_study, study_markdown


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("-o", "--output", type=Path, required=True, help="results folder")
    parser.add_argument("--n", type=int, default=1000, help="demonstrations per tool and level")
    parser.add_argument("--first-seed", type=int, default=100_000)
    parser.add_argument("--levels", default="typical,high")
    args = parser.parse_args()
    from rich.progress import Progress

    with Progress() as bar:
        task = bar.add_task("segmenting", total=None)
        cells = segmentation_study(list(TOOLS), args.levels.split(","), n=args.n,
                                   first_seed=args.first_seed,
                                   progress=lambda d, t: bar.update(task, completed=d, total=t))
    doc = {"kind": "segmentation-study", "schema_version": 1, "n": args.n,
           "first_seed": args.first_seed, "cells": [c.to_dict() for c in cells]}
    atomic_write_text(args.output / "segmentation.json", json.dumps(doc, indent=2))
    atomic_write_text(args.output / "segmentation.md", study_markdown(cells))
    print(study_markdown(cells))


if __name__ == "__main__":
    main()
