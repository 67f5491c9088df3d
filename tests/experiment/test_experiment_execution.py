"""The two executions of the experiment: the paper-faithful one reproduces the Table I
recorded before the collision-aware execution existed, run for run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tooluse.errors import ValidationError
from tooluse.experiment import run_protocol
from tooluse.experiment.trial import EXECUTIONS, sim_available

HAVE_SIM, MISSING = sim_available()

#: `tooluse experiment --protocol paper` (master seed 0) at commit efac2c8, before the
#: collision-aware execution: success and failure reason of every one of the 72 runs.
RECORDED = Path(__file__).parent / "data" / "paper_table_i_efac2c8.json"


def test_the_experiment_names_the_executors_executions() -> None:
    pytest.importorskip("mujoco")
    from tooluse.sim.executor import EXECUTIONS as SIM_EXECUTIONS

    assert EXECUTIONS == SIM_EXECUTIONS


def test_run_protocol_rejects_an_unknown_execution(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="execution"):
        run_protocol("paper", tmp_path, execution="careful", trial="synthetic", progress=False)


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_paper_execution_reproduces_the_recorded_table_i(tmp_path: Path) -> None:
    """Glue pen, 4 of its 12 configurations x 2 methods, with successes and three kinds
    of failure among them: every run ends as it did before the change."""
    recorded = json.loads(RECORDED.read_text())["runs"]
    result = run_protocol("paper", tmp_path, tools=["glue-pen"],
                          configs=["c00", "c01", "c02", "c06"], execution="paper",
                          workers=2, progress=False, video=False, timelines=False)
    assert result.out_dir.name == "paper-paper-execution"
    assert len(result.rows) == 8
    for row in result.rows:
        want = recorded[row["key"]]
        assert (bool(row["success"]), row["failure_reason"]) == (
            want["success"], want["failure_reason"]), row["key"]
