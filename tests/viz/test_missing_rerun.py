"""Without rerun-sdk the viewer says which extra to install; the core does not need it."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tooluse.cli import app
from tooluse.errors import MissingDependencyError


@pytest.fixture
def no_rerun(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun -> ImportError


def test_import_rerun_names_the_extra(no_rerun: None) -> None:
    from tooluse.viz import import_rerun, rerun_available

    assert not rerun_available()
    with pytest.raises(MissingDependencyError, match=r"tooluse\[viz\]"):
        import_rerun()


def test_view_without_rerun_is_a_one_line_error(no_rerun: None, tmp_path: Path) -> None:
    from tooluse.synthetic import synthetic_demo

    demo = tmp_path / "demo.parquet"
    synthetic_demo("drill", rate=20.0).demo.to_parquet(demo)
    res = CliRunner().invoke(app, ["view", str(demo), "-o", str(tmp_path / "x.rrd")])
    assert res.exit_code != 0
    assert isinstance(res.exception, MissingDependencyError)
    assert not (tmp_path / "x.rrd").exists()


def test_the_experiment_notes_a_missing_sdk_and_writes_no_recording(
        no_rerun: None, tmp_path: Path) -> None:
    from tooluse.experiment import _recordings
    from tooluse.experiment.trial import TrialSetup

    notes: list[str] = []
    assert _recordings([], tmp_path, TrialSetup(), notes) == {}
    assert any("rerun-sdk is not installed" in n for n in notes)
