"""A human teacher's study of a seed runs on the points of the scripted teacher's study of
that seed, so that the two pair point by point (issue 22: McNemar by point needs the same
points; the points are chosen by a reachability test on the taught demonstration)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import tooluse.experiment as experiment
import tooluse.experiment.report as report
from tooluse.experiment import ExtendedDesign, run_protocol


def _specs(monkeypatch: pytest.MonkeyPatch, tmp: Path, **kwargs: Any) -> list[Any]:
    seen: list[Any] = []

    def capture(specs: list[Any], *args: Any, **kw: Any) -> None:
        seen.extend(specs)

    monkeypatch.setattr(experiment, "run_experiment", capture)
    monkeypatch.setattr(experiment, "write_combined", lambda out: out / "runs.parquet")
    monkeypatch.setattr(report, "write_extended_report", lambda *a, **k: {})
    run_protocol("extended", tmp, tools=["glue-pen"], design=ExtendedDesign().scaled(3)
                 .nominal_only(), master_seed=11, workers=1, timelines=False, video=False,
                 rrd=False, progress=False, **kwargs)
    return seen


def test_human_teacher_runs_on_the_scripted_points(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    from tooluse.demo import Demonstration

    scripted = _specs(monkeypatch, tmp_path)
    human = _specs(monkeypatch, tmp_path, teacher="human")
    assert len(scripted) == len(human) == 6
    key = [(s.pair_key, s.method, s.position, s.quaternion) for s in scripted]
    assert key == [(s.pair_key, s.method, s.position, s.quaternion) for s in human]
    # the points were chosen with the scripted teacher's very demonstration
    ours = Demonstration.from_parquet(tmp_path / "extended" / "demos" / "glue-pen.parquet")
    points = Demonstration.from_parquet(
        tmp_path / "extended-human-typical" / "points" / "demos" / "glue-pen.parquet")
    assert (ours.arms["right"].positions == points.arms["right"].positions).all()
    taught = Demonstration.from_parquet(
        tmp_path / "extended-human-typical" / "demos" / "glue-pen.parquet")
    assert "human_teacher" in taught.metadata
