"""What ``make demo`` runs: the paper's protocol (Table I) on the simulated Baxter.

For each tool (glue pen, drill, tacker) the scripted teacher records one demonstration at
the seen configuration; the DMP model and the Sequential-MPs baseline are learned from it
and run at the 12 configurations of docs/experiment.md. Results go to results/paper/:
runs.parquet, summary.json, table_i.md, top_view.png, one timeline (and video) per tool.

If the simulator is not fully available yet, the harness runs its SYNTHETIC trial instead
and says so loudly: those numbers are random and say nothing about either method.

Usage: python examples/demo.py [--results DIR] [--workers N] [--seed S] [--quick]
``--quick``: 3 configurations per tool (the seen one and two neighbours), no video.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results")
    parser.add_argument("--workers", type=int, default=0, help="0 = all cores")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()

    from rich.console import Console

    from tooluse.experiment import run_protocol
    from tooluse.experiment.report import table_i_rich

    console = Console()
    start = time.perf_counter()
    result = run_protocol(
        "paper",
        args.results,
        master_seed=args.seed,
        workers=args.workers or None,
        configs=["c08", "c09", "c10"] if args.quick else None,
        video=not args.quick,
        console=console,
    )
    for note in result.notes:
        console.print(f"[bold yellow]note:[/] {note}")
    console.print(table_i_rich(result.rows))
    console.print(
        f"{len(result.rows)} runs with the {result.trial} trial in "
        f"{time.perf_counter() - start:.1f} s; files:"
    )
    for label, path in sorted(result.files.items()):
        console.print(f"  {label}: {path}", highlight=False)


if __name__ == "__main__":
    main()
