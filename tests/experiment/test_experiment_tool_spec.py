"""``run_protocol`` / ``tooluse experiment`` with a tool known only from its spec file."""

from __future__ import annotations

from pathlib import Path

import pytest

from tooluse.errors import ValidationError
from tooluse.experiment import run_protocol
from tooluse.sim.toolspec import load_tool_spec

STAPLER = Path(__file__).parents[1] / "sim" / "data" / "stapler.toml"


def test_a_spec_tool_runs_through_the_harness(tmp_path: Path) -> None:
    spec = load_tool_spec(STAPLER)
    res = run_protocol("paper", tmp_path, tools=["stapler"], tool_specs=[spec],
                       trial="synthetic", progress=False, configs=["c01", "c02"])
    assert {r["tool"] for r in res.rows} == {"stapler"} and len(res.rows) == 4
    table = res.files["table"].read_text()
    assert "| stapler | - |" in table  # no paper figure for a tool of one's own


def test_a_tool_without_a_spec_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="pass a tool spec for it"):
        run_protocol("paper", tmp_path, tools=["screwdriver"], trial="synthetic",
                     progress=False)
    with pytest.raises(ValidationError, match="a built-in tool"):
        run_protocol("paper", tmp_path, tools=["drill"],
                     tool_specs=[load_tool_spec(Path(__file__).parents[2] / "src" / "tooluse"
                                                / "sim" / "tool_specs" / "drill.toml")],
                     trial="synthetic", progress=False)


@pytest.mark.slow
def test_the_simulated_experiment_teaches_and_runs_a_spec_tool(tmp_path: Path) -> None:
    spec = load_tool_spec(STAPLER)
    res = run_protocol("paper", tmp_path, tools=["stapler"], tool_specs=[spec], trial="sim",
                       progress=False, configs=["c06"], workers=1, timelines=False,
                       video=False)
    assert res.trial == "sim"
    assert (tmp_path / "paper" / "demos" / "stapler.parquet").is_file()
    verdict = res.rows[0]
    assert {r["method"] for r in res.rows} == {"dmp", "sequential-joint"}
    assert all(r["failure_reason"] != "error" for r in res.rows), verdict
