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


def _overrides_trial(spec, setup):  # type: ignore[no-untyped-def]
    # the synthetic trial, telling which executor overrides reached the run
    from tooluse.experiment.trial import executor_overrides, synthetic_trial

    result = synthetic_trial(spec, setup)
    result.details["overrides"] = json.dumps(executor_overrides(setup), sort_keys=True)
    return result


def _details(row):  # type: ignore[no-untyped-def]
    return row["details"] if isinstance(row["details"], dict) else json.loads(row["details"])


def test_executor_options_reach_the_runs_and_name_their_results(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    result = run_protocol("paper", tmp_path, tools=["drill"], configs=["c00", "c01"],
                          trial=_overrides_trial, workers=1, progress=False,
                          executor_options={"transit_close": "fingers",
                                            "time_scaling": "none"})
    assert result.out_dir == tmp_path / "paper-time_scaling-none-transit_close-fingers"
    assert len(result.rows) == 4
    for row in result.rows:
        assert json.loads(_details(row)["overrides"]) == {"time_scaling": "none",
                                                          "transit_close": "fingers"}
    summary = json.loads((result.out_dir / "summary.json").read_text())
    assert summary["executor_options"] == {"time_scaling": "none",
                                           "transit_close": "fingers"}
    with pytest.raises(ValidationError, match="time_scaling"):  # checked before any run
        run_protocol("paper", tmp_path / "bad", trial="synthetic", progress=False,
                     executor_options={"time_scaling": "fast"})
    assert not (tmp_path / "bad").exists()
    plain = run_protocol("paper", tmp_path, tools=["drill"], configs=["c00"],
                         trial=_overrides_trial, workers=1, progress=False,
                         execution="aware-noreplan")
    assert plain.out_dir == tmp_path / "paper-aware-noreplan-execution"
    assert all(json.loads(_details(r)["overrides"]) == {} for r in plain.rows)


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
