"""Run many independent runs, in parallel, appending each result as it comes.

Results live in ``<results>/runs/<key>.parquet``, one file (one row) per run, written
atomically by the parent process as soon as the run ends. A run whose file exists is
skipped, so an interrupted experiment resumes where it stopped; ``manifest.json`` records
the master seed and the trial function so a resume with other settings is refused rather
than silently mixed.

Backends: ``"process"`` (a local ``concurrent.futures`` pool, spawn context, all cores by
default; ``workers=1`` runs in this process) and ``"ray"`` (the same runs as Ray tasks;
``ray`` is an optional extra imported only here).
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from tooluse._atomic import atomic_path, atomic_write_text
from tooluse.errors import FileFormatError, MissingDependencyError, ValidationError
from tooluse.experiment.scenarios import RunSpec
from tooluse.experiment.trial import TrialFn, TrialResult, TrialSetup

MANIFEST_SCHEMA_VERSION = 1
RUNS_DIR = "runs"
#: Columns that differ between two otherwise identical executions (excluded when
#: comparing results for reproducibility).
NONDETERMINISTIC_COLUMNS: tuple[str, ...] = ("wall_time_s",)

OnDone = Callable[[RunSpec, dict[str, Any]], None]


def run_file(results_dir: str | os.PathLike[str], key: str) -> Path:
    """Where the result of run ``key`` is stored."""
    return Path(results_dir) / RUNS_DIR / (key.replace("/", "__") + ".parquet")


def done_keys(results_dir: str | os.PathLike[str]) -> set[str]:
    """Keys of the runs already stored under ``results_dir``."""
    folder = Path(results_dir) / RUNS_DIR
    if not folder.is_dir():
        return set()
    return {p.name[: -len(".parquet")].replace("__", "/") for p in folder.glob("*.parquet")}


def _trial_name(trial: TrialFn) -> str:
    return f"{getattr(trial, '__module__', '?')}.{getattr(trial, '__qualname__', repr(trial))}"


def _check_manifest(results_dir: Path, specs: Sequence[RunSpec], trial: TrialFn) -> None:
    seeds = sorted({s.master_seed for s in specs})
    manifest: dict[str, Any] = {
        "kind": "experiment-manifest",
        "schema_version": MANIFEST_SCHEMA_VERSION,
        "master_seeds": seeds,
        "trial": _trial_name(trial),
        "perception": sorted({s.perception for s in specs}),
    }
    path = results_dir / "manifest.json"
    if path.exists():
        from tooluse._textfile import read_json

        old = read_json(path, "experiment manifest")
        if not isinstance(old, dict):
            raise FileFormatError(f"experiment manifest {str(path)!r} must hold a JSON object, "
                                  f"got {type(old).__name__}; delete it")
        for name in ("master_seeds", "trial", "perception"):
            previous = old.get(name, ["truth", "noise"] if name == "perception" else None)
            if name == "perception" and set(manifest[name]) <= set(previous or ()):
                continue
            if previous != manifest[name] and done_keys(results_dir):
                raise ValidationError(
                    f"{results_dir} holds runs made with {name}={previous!r}, this "
                    f"experiment uses {manifest[name]!r}; use another results directory or "
                    "delete the old one to start afresh"
                )
    atomic_write_text(path, json.dumps(manifest, indent=2) + "\n")


def _run_one(trial: TrialFn, spec: RunSpec, setup: TrialSetup) -> dict[str, Any]:
    """Worker entry: one run -> one flat row (module level so it pickles)."""
    start = time.perf_counter()
    result = trial(spec, setup)
    if not isinstance(result, TrialResult):
        raise ValidationError(
            f"the trial function returned {type(result).__name__}, not a TrialResult"
        )
    row = spec.to_row()
    row.update(result.to_row())
    teacher = setup.options.get("teacher")
    if teacher is not None:  # the human teacher (the scripted teacher's rows are unchanged)
        row["teacher"] = str(teacher["name"])
        row["teacher_label"] = str(teacher["label"])
        row["teacher_params"] = json.dumps(teacher["params"], sort_keys=True)
    row["wall_time_s"] = time.perf_counter() - start
    return row


def write_row(results_dir: str | os.PathLike[str], row: dict[str, Any]) -> Path:
    """Store one run's row atomically (a crash never leaves half a file)."""
    path = run_file(results_dir, row["key"])
    table = pa.Table.from_pylist([row])
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def load_results(results_dir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Every stored run's row, sorted by key."""
    folder = Path(results_dir) / RUNS_DIR
    rows: list[dict[str, Any]] = []
    for path in sorted(folder.glob("*.parquet")) if folder.is_dir() else []:
        fix = "delete it and resume to rerun it"
        try:
            if not path.is_file():
                raise FileFormatError(f"{path} is not a run file (a folder?); {fix}")
            found = pq.read_table(path).to_pylist()
        except (pa.ArrowException, OSError, ValueError) as exc:  # ValueError: bad UTF-8
            reason = " ".join(str(exc).split())[:300]  # pyarrow's messages span lines
            raise FileFormatError(
                f"{path} is not a readable run file ({reason}); {fix}") from exc
        for row in found:
            if not isinstance(row.get("key"), str) or not isinstance(row.get("pair_key"), str):
                raise FileFormatError(f"{path} holds a row without a run key; it is not a "
                                      f"run file of tooluse experiment: {fix}")
        rows.extend(found)
    rows.sort(key=lambda r: r["key"])
    return rows


def write_combined(results_dir: str | os.PathLike[str], name: str = "runs.parquet") -> Path:
    """All runs in one Parquet table (``<results>/runs.parquet``), rewritten atomically."""
    rows = load_results(results_dir)
    path = Path(results_dir) / name
    with atomic_path(path) as tmp:
        pq.write_table(pa.Table.from_pylist(rows), tmp)
    return path


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def run_experiment(
    specs: Iterable[RunSpec],
    results_dir: str | os.PathLike[str],
    *,
    trial: TrialFn,
    setup: TrialSetup | None = None,
    workers: int | None = None,
    backend: str = "process",
    progress: bool = True,
    max_runs: int | None = None,
    ray_address: str | None = None,
    console: Any = None,
    prepare: Mapping[str, Callable[[], Any]] | None = None,
) -> list[dict[str, Any]]:
    """Run every spec not already stored under ``results_dir``; return all stored rows.

    ``max_runs`` stops after that many new runs (an interruption on purpose: run again to
    resume). ``workers`` defaults to all cores; ``backend`` is ``"process"`` or ``"ray"``.
    ``prepare``: per tool, a job (a picklable callable, e.g. teaching its demonstration)
    that must finish before that tool's runs start; the process pool runs the jobs first,
    and each tool's runs as soon as its job is done (one pool for both, no core idle
    while another tool is still being taught); otherwise they run one by one first.
    """
    specs = list(specs)
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})[:3]
        raise ValidationError(f"run keys must be unique, got duplicates {dup}")
    if backend not in ("process", "ray"):
        raise ValidationError(f"backend must be 'process' or 'ray', got {backend!r}")
    workers = default_workers() if workers is None else workers
    if workers < 1:
        raise ValidationError(f"workers must be >= 1, got {workers!r}")
    setup = setup or TrialSetup()
    out = Path(results_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_manifest(out, specs, trial)
    done = done_keys(out)
    pending = [s for s in specs if s.key not in done]
    # runs that also film themselves take longest: start them first (order never changes
    # a result, only how well the workers are balanced)
    keep = set(setup.artifact_keys)
    pending.sort(key=lambda s: s.key not in keep)
    if max_runs is not None:
        pending = pending[: max(0, max_runs)]

    jobs = dict(prepare or {})
    pooled = backend == "process" and workers > 1 and len(pending) + len(jobs) > 1
    if not pooled:
        for job in jobs.values():
            job()
        jobs = {}
    stats = {"done": 0, "success": 0}
    with _Progress(len(specs), len(specs) - len(pending), progress, console) as bar:

        def on_done(spec: RunSpec, row: dict[str, Any]) -> None:
            write_row(out, row)
            stats["done"] += 1
            stats["success"] += int(bool(row["success"]))
            bar.advance(stats["done"], stats["success"])

        if backend == "ray":
            _run_ray(pending, trial, setup, workers, on_done, ray_address)
        elif not pooled:
            for spec in pending:
                on_done(spec, _run_one(trial, spec, setup))
        else:
            _run_pool(pending, trial, setup, workers, on_done, jobs)
    return load_results(out)


def _run_pool(
    pending: Sequence[RunSpec], trial: TrialFn, setup: TrialSetup, workers: int,
    on_done: OnDone, jobs: Mapping[str, Callable[[], Any]] | None = None,
) -> None:
    ctx = multiprocessing.get_context("spawn")
    jobs = jobs or {}
    pool = cf.ProcessPoolExecutor(max_workers=min(workers, len(pending) + len(jobs)),
                                  mp_context=ctx)
    try:
        # the jobs first (the pool takes work in the order it is given); a tool's runs
        # once its job is done
        prep: dict[cf.Future[Any], str] = {pool.submit(job): tool for tool, job in jobs.items()}
        runs: dict[cf.Future[Any], RunSpec] = {}
        waiting: dict[str, list[RunSpec]] = {}
        for spec in pending:
            if spec.tool in jobs:
                waiting.setdefault(spec.tool, []).append(spec)
            else:
                runs[pool.submit(_run_one, trial, spec, setup)] = spec
        live: set[cf.Future[Any]] = set(prep) | set(runs)
        while live:
            finished, live = cf.wait(live, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                if future in prep:
                    future.result()  # a failed job stops the experiment here
                    for spec in waiting.pop(prep[future], []):
                        new = pool.submit(_run_one, trial, spec, setup)
                        runs[new] = spec
                        live.add(new)
                else:
                    on_done(runs[future], future.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


#: Environment variables that set the BLAS/OpenMP thread count.
BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def blas_thread_env() -> dict[str, str]:
    """This process's BLAS thread settings, for workers that would otherwise differ.

    Ray pins ``OMP_NUM_THREADS=1`` in its workers; a BLAS reduction split over another
    number of threads sums in another order, so the last bits of a least-squares fit can
    change. Workers get the driver's values (unset: the OpenBLAS default, one per core).
    """
    default = str(os.cpu_count() or 1)
    return {name: os.environ.get(name, default) for name in BLAS_THREAD_VARIABLES}


def _run_ray(
    pending: Sequence[RunSpec],
    trial: TrialFn,
    setup: TrialSetup,
    workers: int,
    on_done: OnDone,
    address: str | None,
) -> None:
    try:
        import ray
    except ImportError as exc:
        raise MissingDependencyError("ray", "ray", "the Ray backend (--backend ray)") from exc
    started = False
    if not ray.is_initialized():
        env = {"env_vars": blas_thread_env()}
        if address:
            ray.init(address=address, log_to_driver=False, runtime_env=env)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     runtime_env=env)
        started = True
    try:
        remote = ray.remote(_run_one)
        refs = {remote.remote(trial, spec, setup): spec for spec in pending}
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                on_done(refs.pop(ref), ray.get(ref))
    finally:
        if started:
            ray.shutdown()


class _Progress:
    """A rich progress bar: runs done, success so far, time left (or nothing)."""

    def __init__(self, total: int, already: int, enabled: bool, console: Any) -> None:
        self.total, self.already, self.enabled, self.console = total, already, enabled, console
        self._progress: Any = None
        self._task: Any = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._progress = Progress(
                TextColumn("[bold]runs"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("success {task.fields[rate]}"),
                TimeElapsedColumn(),
                TextColumn("left"),
                TimeRemainingColumn(),
                console=self.console,
            )
            self._progress.__enter__()
            self._task = self._progress.add_task(
                "runs", total=self.total, completed=self.already, rate="-"
            )
        return self

    def advance(self, done: int, success: int) -> None:
        if self._progress is not None:
            rate = f"{success}/{done} ({100.0 * success / done:.0f}%)"
            self._progress.update(self._task, completed=self.already + done, rate=rate)

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)


__all__ = [
    "NONDETERMINISTIC_COLUMNS",
    "default_workers",
    "done_keys",
    "load_results",
    "run_experiment",
    "run_file",
    "write_combined",
    "write_row",
]
