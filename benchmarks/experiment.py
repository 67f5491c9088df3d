"""Where the time of an experiment goes, beside the physics-only lower bound.

One run (the kept DMP run of a tool at its seen configuration: teaching, learning,
planning, reach check, IK sweep, plan check, physics, recording, monitor, Parquet, video,
timeline) is profiled with cProfile; each part's *fraction* of the profiled time, applied
to the run's unprofiled wall time, gives its seconds (cProfile inflates Python-heavy code,
so the fractions lean towards it). Process start-up and imports are timed in fresh
interpreters (best of 3). The physics-only lower bound is what the same simulated seconds
cost in ``mj_step`` alone; every figure is printed with its ratio to it.

The paper protocol (72 runs with teaching, timelines and videos, ``--workers`` processes)
is then run once, split into teaching, the runs, the report and the artifacts; its bound is
the protocol's simulated seconds in ``mj_step`` spread over the workers.

    .venv/bin/python benchmarks/experiment.py [--no-protocol] [--workers 2] [--tool drill]
    [--execution aware|paper]

Figures on a loaded machine are inflated; the load average is printed with them.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mujoco

from _common import fmt_time, print_table, time_call

#: The parts of one run, each a set of (file suffix, function name) whose cumulative
#: time is the part's; disjoint at run level (none calls another).
PARTS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("scene build/compile", (("sim/scene.py", "build_scene"),)),
    ("planning (model.plan)", (("model/core.py", "plan"),)),
    ("IK solvers and collision model set-up", (("sim/executor.py", "make_solvers"),)),
    ("reach check (key poses, plain IK)", (("sim/executor.py", "check_reachable"),)),
    ("IK sweep (the commands)", (("sim/plan_check.py", "sweep"),)),
    ("  of it: collision rows", (("sim/ik.py", "compute_qp_inequalities"),)),
    ("  of it: the QP (mink tasks, limits incl. the rows, DAQP)",
     (("mink/solve_ik.py", "solve_ik"), ("sim/ik.py", "solve_ik_daqp"))),
    ("plan check (clearances along the sweep)", (("sim/plan_check.py", "evaluate_sweep"),)),
    ("physics (mj_step)", (("~", "<built-in method mujoco._functions.mj_step>"),)),
    ("recording and contact bookkeeping", (("sim/executor.py", "record"),)),
    ("monitor", (("sim/monitor.py", "evaluate"),)),
    ("Parquet writes (plan, episode, row)", (("tooluse/plan.py", "to_parquet"),
                                             ("sim/episode.py", "to_parquet"),
                                             ("experiment/runner.py", "write_row"))),
    ("video", (("sim/render.py", "render_episode"),)),
    ("timeline", (("experiment/report.py", "plot_timeline"),)),
)
#: parts that are inside another one (not added to the total)
NESTED = {"  of it: collision rows", "  of it: the QP (mink tasks, limits incl. the rows, DAQP)"}


def _cumulative(stats: pstats.Stats, keys: tuple[tuple[str, str], ...]) -> float:
    total = 0.0
    table: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    for (path, _line, name), (_cc, _nc, _tt, ct, _callers) in table.items():
        for suffix, want in keys:
            if name == want and path.replace("\\", "/").endswith(suffix):
                total += ct
    return total


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def startup_time() -> float:
    """Best of 3: a fresh interpreter importing everything a worker's first run needs."""
    code = ("import tooluse.experiment.trial as t, tooluse.sim.executor, tooluse.sim.monitor, "
            "tooluse.sim.scene, tooluse.sim.teacher, tooluse.model; t.sim_available()")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, env=env)
        best = min(best, time.perf_counter() - t0)
    return best


def physics_step_time(tool: str, tool_arm: str) -> float:
    """Best seconds of one ``mj_step`` of the dual-arm scene with ``tool``."""
    from tooluse.sim.scene import build_scene

    scene = build_scene(tool, tool_arm)
    scene.reset()
    model, data = scene.model, scene.data

    def hundred() -> None:
        for _ in range(100):
            mujoco.mj_step(model, data)

    _, best = time_call(hundred, min_time=0.3, repeat=7)
    return best / 100


def _timed(fn: Callable[..., Any], sink: list[float]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            sink.append(time.perf_counter() - t0)

    return wrapper


def one_run(tool: str, tool_arm: str, execution: str, workdir: Path, step: float) -> None:
    from tooluse.experiment import artifact_specs, build_specs, report
    from tooluse.experiment.runner import _run_one, write_row
    from tooluse.experiment.trial import (
        TrialSetup,
        demo_path,
        learn_model,
        run_sim,
        save_artifacts,
        teach_demonstration,
    )
    from tooluse.sim.scene import TIMESTEP

    t0 = time.perf_counter()
    demo = teach_demonstration(tool, tool_arm, 0, execution)
    teach_wall = time.perf_counter() - t0
    teach_sim = float(demo.times[-1] - demo.times[0]) if len(demo.times) else 0.0
    demo_dir = workdir / "demos"
    demo_dir.mkdir(parents=True, exist_ok=True)
    demo.to_parquet(demo_path(demo_dir, tool))

    specs = build_specs("paper", [tool], ("sequential-cartesian", "dmp"), tool_arm=tool_arm,
                        master_seed=0)
    spec = artifact_specs(specs)[0]
    setup = TrialSetup(demo_dir=str(demo_dir), options={"execution": execution},
                       artifact_keys=(spec.key,), artifact_dir=str(workdir / "artifacts"),
                       video=True)
    t0 = time.perf_counter()
    learn_model(spec, setup)  # once per worker and method; not part of a run
    learn_wall = time.perf_counter() - t0

    def run() -> Any:
        result, art = run_sim(spec, setup, keep=True)
        save_artifacts(spec, art, setup)
        row = _run_one(lambda s, u: result, spec, setup)  # the row as the runner builds it
        write_row(workdir / "results", row)
        if art.episode is not None:
            report.plot_timeline(art.episode, art.plan, workdir / "timeline.png")
        return result

    walls = []
    result = None
    for _ in range(2):
        t0 = time.perf_counter()
        result = run()
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    assert result is not None
    profiler = cProfile.Profile()
    profiler.enable()
    run()
    profiler.disable()
    stats = pstats.Stats(profiler)
    profiled = max(stats.total_tt, 1e-9)  # type: ignore[attr-defined]
    sim = float(result.sim_duration)
    bound = sim / TIMESTEP * step  # the physics-only lower bound of this run
    rows = []
    counted = 0.0
    shares: dict[str, float] = {}
    for name, keys in PARTS:
        frac = shares[name] = _cumulative(stats, keys) / profiled
        if name not in NESTED:
            counted += frac
        seconds = frac * wall
        rows.append([name, f"{100 * frac:.1f} %", fmt_time(seconds),
                     f"{seconds / bound:.2f}x" if bound > 0 else "-"])
    rest = max(0.0, 1.0 - counted)
    rows.append(["rest (Python glue, set-up)", f"{100 * rest:.1f} %", fmt_time(rest * wall),
                 f"{rest * wall / bound:.2f}x"])
    rows.append(["one run, wall (best of 2)", "100 %", fmt_time(wall), f"{wall / bound:.2f}x"])
    rows.append(["physics-only lower bound", "", fmt_time(bound), "1.00x"])
    print_table(
        f"one run: {spec.key}, {execution} execution, {sim:.1f} s simulated "
        f"({sim / wall:.1f}x real time); {_load()}",
        ["part", "share (cProfile)", "seconds", "x physics"], rows)
    teach_bound = max(teach_sim / TIMESTEP * step, 1e-9)
    print(f"once per worker and tool: teaching {fmt_time(teach_wall)} "
          f"({teach_sim:.1f} s simulated, {teach_wall / teach_bound:.1f}x physics), learning "
          f"both methods' models {fmt_time(learn_wall)}")
    kept = sum(frac for name, frac in shares.items()
               if name in ("video", "timeline", "Parquet writes (plan, episode, row)")) * wall
    plain = wall - kept
    print(f"a run that keeps nothing (no video, timeline or files): {fmt_time(plain)} = "
          f"{sim / plain:.1f}x real time, {plain / bound:.1f}x its physics-only bound")
    print(f"one run: {sim:.1f} s simulated in {wall:.2f} s wall = {sim / wall:.1f}x real time, "
          f"{wall / bound:.1f}x its physics-only bound ({fmt_time(bound)})")


def protocol(workers: int, execution: str, workdir: Path, step: float) -> None:
    import tooluse.experiment as experiment
    from tooluse.sim.scene import TIMESTEP

    timings: dict[str, list[float]] = {"teaching": [], "runs": [], "artifacts": []}
    originals = (experiment.prepare_demonstrations, experiment.run_experiment,
                 experiment._artifacts)
    experiment.prepare_demonstrations = _timed(originals[0], timings["teaching"])
    experiment.run_experiment = _timed(originals[1], timings["runs"])
    experiment._artifacts = _timed(originals[2], timings["artifacts"])
    try:
        t0 = time.perf_counter()
        result = experiment.run_protocol("paper", workdir / "protocol", workers=workers,
                                         execution=execution, progress=False)
        wall = time.perf_counter() - t0
    finally:
        (experiment.prepare_demonstrations, experiment.run_experiment,
         experiment._artifacts) = originals
    rows = result.rows
    sim = sum(float(r["sim_duration"]) for r in rows)
    run_cpu = sum(float(r["wall_time_s"]) for r in rows)
    bound = sim / TIMESTEP * step / workers
    teach, runs, arts = (sum(timings[k]) for k in ("teaching", "runs", "artifacts"))
    report_s = wall - teach - runs - arts
    # the paper protocol's run pool teaches too (each tool's runs start once it is taught)
    table = [["teaching (3 tools, in parallel)", fmt_time(teach), f"{teach / bound:.2f}x"]] \
        if teach > 0 else []
    table += [
        [f"{'the' if teach > 0 else 'teaching and the'} {len(rows)} runs (one pool, start-up "
         "included)", fmt_time(runs), f"{runs / bound:.2f}x"],
        ["  sum of the runs' own times / workers", fmt_time(run_cpu / workers),
         f"{run_cpu / workers / bound:.2f}x"],
        ["report (tables, plots)", fmt_time(report_s), f"{report_s / bound:.2f}x"],
        ["timelines and videos", fmt_time(arts), f"{arts / bound:.2f}x"],
        ["paper protocol, wall", fmt_time(wall), f"{wall / bound:.2f}x"],
        ["physics-only lower bound", fmt_time(bound), "1.00x"],
    ]
    successes = sum(bool(r["success"]) for r in rows)
    print_table(f"paper protocol ({len(rows)} runs, {execution} execution, {workers} workers, "
                f"{sim:.0f} s simulated, {successes} successes); {_load()}",
                ["part", "seconds", "x physics"], table)
    print(f"paper protocol: {wall:.1f} s wall on {workers} workers (target <= 60 s), "
          f"{wall / bound:.1f}x its physics-only bound")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-protocol", action="store_true", help="only the one-run breakdown")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tool", default="drill")
    parser.add_argument("--tool-arm", default="right")
    parser.add_argument("--execution", default="aware", choices=("aware", "paper"))
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    from tooluse.sim.scene import TIMESTEP

    step = physics_step_time(args.tool, args.tool_arm)
    start = startup_time()
    print(f"{_load()}; physics step {fmt_time(step)} ({TIMESTEP / step:.1f}x real time); "
          f"process start-up and imports {fmt_time(start)} (best of 3)")
    with tempfile.TemporaryDirectory(prefix="tooluse-bench-") as tmp:
        one_run(args.tool, args.tool_arm, args.execution, Path(tmp), step)
        if not args.no_protocol:
            protocol(args.workers, args.execution, Path(tmp), step)


if __name__ == "__main__":
    main()

