"""Benchmark of the tool-use model: learn, plan, save and load (``python benchmarks/model.py``).

Budgets (issue 3): learning a full model from a 60 s, 100 Hz dual-arm demonstration in
<= 50 ms, planning for a new action point in <= 5 ms. Two 60 s demonstrations from
:mod:`tooluse.synthetic`: a slow teacher (the glue-pen pattern, few long segments) and a
busy one (the glue-pen pattern with 8 presses, many short segments). Times are the
*best* of repeated runs after one warm-up (caches of the basis matrices and discretisations
filled), which is the least disturbed by other processes on a shared machine; the median
is printed beside it. Budgets are checked against the best time.

Several demonstrations (issue 12): learning one model from five 60 s slow-teacher
demonstrations at five action points (speeds and seeds differ) in <= 100 ms, beside the
one-demonstration learn of the same pattern; the plan (with its confidence figures) is
timed too.

Two single runs show the cold costs the budgets leave out: a learn after emptying the DMP
operator caches (what a fresh process pays: one pseudo-inverse per basis size and fit grid,
which multi-threaded OpenBLAS on a loaded 2-core machine makes slow), and the first plan of
a freshly loaded model (each DMP computes its forced response for the plan's time grids;
later plans for any P' reuse it).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

LEARN_BUDGET_MS = 50.0
PLAN_BUDGET_MS = 5.0
#: five 60 s demonstrations learned into one model
LEARN_MULTI_BUDGET_MS = 100.0


def _median_ms(fn: Callable[[], Any], repeat: int) -> float:
    """Best time (ms) over ``repeat`` runs; the median goes to ``_MEDIANS``."""
    fn()  # warm-up
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    _MEDIANS.append(statistics.median(samples))
    return min(samples)


_MEDIANS: list[float] = []


def _cpu_ms(fn: Callable[[], Any], repeat: int) -> float:
    """Best process CPU time (ms) over ``repeat`` runs: on a machine shared by many busy
    processes the wall time mostly measures waiting for a core."""
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        samples.append((time.process_time() - t0) * 1e3)
    return min(samples)


def _once_ms(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e3


def _demos() -> dict[str, Any]:
    from tooluse.synthetic import synthetic_demo

    slow = synthetic_demo("glue-pen", speed=10.0 / 60.0, rate=100.0)
    busy = synthetic_demo("glue-pen", press_cycles=8, move_time=4.4, rate=100.0)
    return {"slow teacher (4 segments)": slow.demo, "8 presses (25 segments)": busy.demo}


def _multi_demos() -> list[Any]:
    """Five ~60 s slow-teacher glue-pen demonstrations at five action points."""
    from tooluse.frames import yaw_pose
    from tooluse.synthetic import synthetic_demo

    aps = [yaw_pose((0.72, 0.0, -0.06), 0.0), yaw_pose((0.80, 0.08, -0.04), 0.3),
           yaw_pose((0.68, -0.08, -0.08), -0.25), yaw_pose((0.76, -0.1, -0.05), 0.15),
           yaw_pose((0.70, 0.1, -0.07), -0.1)]
    return [synthetic_demo("glue-pen", action_point=a, speed=10.0 / 60.0 * (1 + 0.05 * (k - 2)),
                           seed=k).demo for k, a in enumerate(aps)]


def run_multi(repeat: int = 15) -> dict[str, Any]:
    """Learn (and plan) one model from five demonstrations, beside one of them alone."""
    from tooluse.frames import Pose
    from tooluse.model import ToolUseModel

    demos = _multi_demos()
    p_new = Pose.from_xyz_rpy((0.80, 0.05, -0.04), (0.0, 0.0, 0.5))
    model = ToolUseModel.learn(demos)
    _MEDIANS.clear()
    row = {
        "demo": "5 x slow teacher (4 segments each)",
        "duration s": sum(d.duration for d in demos),
        "samples": sum(d.n_samples for d in demos),
        "segments": len(model.segments),
        "learn ms, 1 of the demos": _median_ms(lambda: ToolUseModel.learn(demos[0]), repeat),
        "learn ms": _median_ms(lambda: ToolUseModel.learn(demos), repeat),
        "learn CPU ms, 1 of the demos": _cpu_ms(lambda: ToolUseModel.learn(demos[0]), repeat),
        "learn CPU ms": _cpu_ms(lambda: ToolUseModel.learn(demos), repeat),
        "plan ms": _median_ms(lambda: model.plan(p_new), repeat),
        "plan cartesian ms": _median_ms(
            lambda: model.plan(p_new, method="sequential-cartesian"), repeat),
    }
    row["medians ms"] = " / ".join(f"{m:.1f}" for m in _MEDIANS)
    row["load average"] = " ".join(f"{v:.2f}" for v in os.getloadavg())
    return row


def run(repeat: int = 15) -> list[dict[str, Any]]:
    from tooluse.dmp import _linear
    from tooluse.frames import Pose
    from tooluse.model import ToolUseModel
    from tooluse.segment import segment

    rows = []
    p_new = Pose.from_xyz_rpy((0.80, 0.05, -0.04), (0.0, 0.0, 0.5))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.json"
        for name, demo in _demos().items():
            _linear.clear_caches()
            learn_cold = _once_ms(lambda d=demo: ToolUseModel.learn(d))
            model = ToolUseModel.learn(demo)
            _MEDIANS.clear()
            model.save(path)
            fresh = ToolUseModel.load(path)
            rows.append({
                "demo": name,
                "duration s": demo.duration,
                "samples": demo.n_samples,
                "segments": len(model.segments),
                "segment ms": _median_ms(lambda d=demo: segment(d), repeat),
                "learn ms": _median_ms(lambda d=demo: ToolUseModel.learn(d), repeat),
                "learn baseline ms": _median_ms(
                    lambda d=demo: ToolUseModel.learn(d, method="sequential-cartesian"), repeat
                ),
                "learn ms, cold caches (1 run)": learn_cold,
                "plan ms, fresh model (1 run)": _once_ms(lambda m=fresh: m.plan(p_new)),
                "plan ms": _median_ms(lambda m=model: m.plan(p_new), repeat),
                "plan cartesian ms": _median_ms(
                    lambda m=model: m.plan(p_new, method="sequential-cartesian"), repeat
                ),
                "save ms": _median_ms(lambda m=model: m.save(path), repeat),
                "load ms": _median_ms(lambda: ToolUseModel.load(path), repeat),
                "file kB": path.stat().st_size / 1024,
            })
            rows[-1]["medians ms"] = " / ".join(f"{m:.1f}" for m in _MEDIANS)
            rows[-1]["load average"] = " ".join(f"{v:.2f}" for v in os.getloadavg())
    return rows


def main(argv: list[str] | None = None) -> int:
    from rich.console import Console
    from rich.table import Table

    rows = run()
    multi = run_multi()
    rows.append(multi)
    console = Console(width=120)
    for r in rows:
        table = Table(title=f"tooluse.model, {r['demo']} (best of 15 runs)")
        table.add_column("quantity")
        table.add_column("value", justify="right")
        for k, v in r.items():
            if k != "demo":
                table.add_row(k, f"{v:.2f}" if isinstance(v, float) else str(v))
        console.print(table)
    ok = True
    for r in rows:
        lr = r["learn ms"] / (LEARN_MULTI_BUDGET_MS if r is multi else LEARN_BUDGET_MS)
        pr = r["plan ms"] / PLAN_BUDGET_MS
        ok = ok and lr <= 1.0 and pr <= 1.0
        console.print(
            f"{r['demo']}: learn {r['learn ms']:.1f} ms = {lr:.2f} x budget "
            f"({LEARN_MULTI_BUDGET_MS if r is multi else LEARN_BUDGET_MS:g} ms); "
            f"plan {r['plan ms']:.2f} ms = {pr:.2f} x budget "
            f"({PLAN_BUDGET_MS:g} ms); DMP plan / straight-line plan = "
            f"{r['plan ms'] / r['plan cartesian ms']:.2f}",
            highlight=False,
        )
    console.print("within budget" if ok else "OVER BUDGET", style="bold")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
