"""The ``tooluse experiment`` command."""

from __future__ import annotations

from pathlib import Path

import typer
from typer.testing import CliRunner

from tooluse.cli.experiment import register


def make_app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def main() -> None:
        """Test app (a group, as in tooluse.cli)."""

    register(app)
    return app


def test_cli_paper_reduced(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        make_app(),
        ["experiment", "--results", str(tmp_path), "--tools", "drill", "--configs", "c09",
         "--trial", "synthetic", "--workers", "1", "--no-progress"],
    )
    assert result.exit_code == 0, result.output
    assert "Table I" in result.output and "drill" in result.output
    assert "2 runs (synthetic trial)" in result.output
    assert (tmp_path / "paper" / "summary.json").is_file()


def test_cli_rejects_unknown_protocol(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        make_app(), ["experiment", "--protocol", "x", "--results", str(tmp_path)]
    )
    assert result.exit_code != 0
    assert "protocol" in str(result.exception)
