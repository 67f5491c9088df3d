"""Runner: append per run, resume, identical results across workers and backends."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from tooluse.errors import ValidationError
from tooluse.experiment.runner import (
    NONDETERMINISTIC_COLUMNS,
    done_keys,
    load_results,
    run_experiment,
    run_file,
)
from tooluse.experiment.scenarios import ExtendedDesign, extended_protocol
from tooluse.experiment.trial import TrialResult, TrialSetup, synthetic_trial
from tooluse.frames import Pose

SEEN = Pose(np.array([0.7, -0.15, -0.05]), np.array([0.0, 0.0, 0.0, 1.0]))


def specs(seed: int = 0, n_points: int = 3) -> list:
    design = ExtendedDesign(n_points=n_points, n_noise_points=n_points, n_tau_points=1,
                            n_moving_points=1)
    return extended_protocol(("drill",), design=design, master_seed=seed,
                             seen=lambda tool, arm: SEEN)


def comparable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in NONDETERMINISTIC_COLUMNS} for r in rows]


def test_every_run_is_stored_as_one_row(tmp_path: Path) -> None:
    todo = specs()
    rows = run_experiment(todo, tmp_path, trial=synthetic_trial, workers=1, progress=False)
    assert [r["key"] for r in rows] == sorted(s.key for s in todo)
    assert done_keys(tmp_path) == {s.key for s in todo}
    one = pq.read_table(run_file(tmp_path, todo[0].key)).to_pylist()
    assert len(one) == 1 and one[0]["key"] == todo[0].key
    assert all(r["trial"] == "synthetic" for r in rows)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["master_seeds"] == [0]


def test_resume_after_interruption_gives_the_same_results(tmp_path: Path) -> None:
    todo = specs()
    full = run_experiment(todo, tmp_path / "full", trial=synthetic_trial, workers=1,
                          progress=False)
    part = tmp_path / "part"
    first = run_experiment(todo, part, trial=synthetic_trial, workers=1, progress=False,
                           max_runs=5)
    assert len(first) == 5
    resumed = run_experiment(todo, part, trial=synthetic_trial, workers=1, progress=False)
    assert comparable(resumed) == comparable(full)
    # the first five rows were not rerun: their files are untouched
    assert [r["wall_time_s"] for r in resumed if r["key"] in {f["key"] for f in first}] == [
        f["wall_time_s"] for f in first
    ]


_calls = {"n": 0}


def crash_after_four(spec, setup):  # type: ignore[no-untyped-def]
    _calls["n"] += 1
    if _calls["n"] > 4:
        raise RuntimeError("simulated crash")
    return synthetic_trial(spec, setup)


def test_a_crash_keeps_the_runs_done_before_it(tmp_path: Path) -> None:
    todo = specs()
    _calls["n"] = 0
    with pytest.raises(RuntimeError, match="simulated crash"):
        run_experiment(todo, tmp_path, trial=crash_after_four, workers=1, progress=False)
    assert len(load_results(tmp_path)) == 4


def test_workers_1_and_2_give_identical_results(tmp_path: Path) -> None:
    todo = specs()
    one = run_experiment(todo, tmp_path / "w1", trial=synthetic_trial, workers=1,
                         progress=False)
    two = run_experiment(todo, tmp_path / "w2", trial=synthetic_trial, workers=2,
                         progress=False)
    assert comparable(one) == comparable(two)
    other = run_experiment(specs(seed=1), tmp_path / "s1", trial=synthetic_trial,
                           workers=1, progress=False)
    assert comparable(other) != comparable(one)


def test_resume_with_another_seed_is_refused(tmp_path: Path) -> None:
    run_experiment(specs(0), tmp_path, trial=synthetic_trial, workers=1, progress=False,
                   max_runs=2)
    with pytest.raises(ValidationError, match="master_seeds"):
        run_experiment(specs(1), tmp_path, trial=synthetic_trial, workers=1, progress=False)


def test_bad_arguments(tmp_path: Path) -> None:
    todo = specs()
    with pytest.raises(ValidationError, match="unique"):
        run_experiment(todo + todo[:1], tmp_path, trial=synthetic_trial, progress=False)
    with pytest.raises(ValidationError, match="backend"):
        run_experiment(todo, tmp_path, trial=synthetic_trial, backend="mpi", progress=False)
    with pytest.raises(ValidationError, match="workers"):
        run_experiment(todo, tmp_path, trial=synthetic_trial, workers=0, progress=False)

    def not_a_result(spec, setup):  # type: ignore[no-untyped-def]
        return {"success": True}

    with pytest.raises(ValidationError, match="TrialResult"):
        run_experiment(todo, tmp_path / "x", trial=not_a_result, workers=1, progress=False)


def test_progress_bar_reports_runs_and_success(tmp_path: Path) -> None:
    from rich.console import Console

    console = Console(record=True, width=120, force_terminal=False)
    run_experiment(specs(n_points=1), tmp_path, trial=synthetic_trial, workers=1,
                   console=console)
    text = console.export_text()
    assert "runs" in text and "success" in text


def test_trial_result_needs_every_stage() -> None:
    with pytest.raises(ValidationError, match="stages"):
        TrialResult(success=True, stages={"positioned": True}, failure_reason=None)


def test_ray_backend_gives_identical_results(tmp_path: Path) -> None:
    """Same seed, same rows on a local Ray instance as in this process: on the synthetic
    trial, and (when the simulator is built) on one real DMP run, whose least-squares fit
    is the part sensitive to the BLAS thread count."""
    ray = pytest.importorskip(
        "ray", reason="ray is an optional extra (pip install 'tooluse[ray]'); not installed"
    )
    from tooluse.experiment import prepare_demonstrations
    from tooluse.experiment.runner import blas_thread_env
    from tooluse.experiment.scenarios import paper_protocol
    from tooluse.experiment.trial import sim_available, sim_trial

    todo = specs(n_points=2)
    local = run_experiment(todo, tmp_path / "local", trial=synthetic_trial, workers=1,
                           progress=False)
    real = paper_protocol(("glue-pen",), ("dmp",), configs=["c09"])
    have_sim = sim_available()[0]
    if have_sim:
        demos = prepare_demonstrations(tmp_path, ["glue-pen"], "right", 0)
        sim_setup = TrialSetup(demo_dir=str(demos))
        real_local = run_experiment(real, tmp_path / "real-local", trial=sim_trial,
                                    setup=sim_setup, workers=1, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": blas_thread_env()})
    try:
        ray_rows = run_experiment(todo, tmp_path / "ray", trial=synthetic_trial, workers=2,
                                  backend="ray", progress=False)
        assert comparable(ray_rows) == comparable(local)
        if have_sim:
            real_ray = run_experiment(real, tmp_path / "real-ray", trial=sim_trial,
                                      setup=sim_setup, backend="ray", progress=False)
            assert comparable(real_ray) == comparable(real_local)
    finally:
        ray.shutdown()


def test_ray_missing_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    from tooluse.errors import MissingDependencyError

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):  # type: ignore[no-untyped-def]
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(MissingDependencyError, match=r"tooluse\[ray\]"):
        run_experiment(specs(n_points=1), tmp_path, trial=synthetic_trial, backend="ray",
                       progress=False)


@pytest.mark.parametrize("workers", [1, 2])
def test_prepare_jobs_run_before_their_tools_runs(tmp_path: Path, workers: int) -> None:
    """``prepare`` (the teaching, in ``run_protocol``): each tool's job runs, in the pool,
    before that tool's runs; the rows are those of a run without jobs; a job that fails
    stops the experiment before any of its tool's runs."""
    import functools

    todo = specs()
    plain = run_experiment(todo, tmp_path / "plain", trial=synthetic_trial, workers=workers,
                           progress=False)
    marker = tmp_path / "drill.ready"
    job = functools.partial(Path.write_text, marker, "taught")
    rows = run_experiment(todo, tmp_path / "jobs", trial=synthetic_trial, workers=workers,
                          progress=False, prepare={"drill": job})
    assert marker.read_text() == "taught"
    assert comparable(rows) == comparable(plain)
    failing = functools.partial(int, "not a number")
    with pytest.raises(ValueError):
        run_experiment(todo, tmp_path / "failed", trial=synthetic_trial, workers=workers,
                       progress=False, prepare={"drill": failing})
    assert done_keys(tmp_path / "failed") == set()
