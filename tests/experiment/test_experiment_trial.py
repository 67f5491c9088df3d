"""The real trial's pieces: the moving-action-point plan, and (with the sim) one run."""

from __future__ import annotations

import numpy as np
import pytest

from tooluse.experiment.trial import moved, moving_plan, sim_available
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo

P0 = Pose(np.array([0.65, -0.25, -0.1]), np.array([0.0, 0.0, 0.0, 1.0]))
P1 = moved(P0, (0.03, 0.0, 0.0))


def _demo():  # type: ignore[no-untyped-def]
    made = synthetic_demo("glue-pen", action_point=P0)
    return made.demo if hasattr(made, "demo") else made


@pytest.mark.parametrize("method", ["dmp", "sequential-cartesian", "sequential-joint"])
def test_moving_plan_follows_p0_then_p1(method: str) -> None:
    model = ToolUseModel.learn(_demo(), method=method)
    starts = dict(model.start_poses)
    plan = moving_plan(model, P0, P1, start_poses=starts)
    plan0 = model.plan(P0, starts)
    plan1 = model.plan(P1, starts)
    arm = plan.tool_arm
    first = next(s for s in plan0.steps if s.arm == arm and s.kind == "motion")
    t_switch = plan.metadata["moving_action_point"]["t_switch"]
    assert first.t_start < t_switch < first.t_end
    before = plan.times < t_switch
    assert np.array_equal(plan.arms[arm].positions[before], plan0.arms[arm].positions[before])
    # the tool arm ends its first motion at the goal for P1 (DMP: converging to it)
    k_end = int(np.searchsorted(plan.times, first.t_end))
    goal1 = model.goal_for(first.segment_index, P1, starts)
    err = np.linalg.norm(plan.arms[arm].positions[k_end] - goal1.position)
    assert err < (0.01 if method == "dmp" else 1e-9)
    # the path stays continuous (no jump larger than a normal step)
    jumps = np.linalg.norm(np.diff(plan.arms[arm].positions, axis=0), axis=1)
    assert jumps.max() < 0.01
    # the button arm follows the plan for P1 after the switch
    other = "left" if arm == "right" else "right"
    after = plan.times > first.t_end
    assert np.allclose(plan.arms[other].positions[after], plan1.arms[other].positions[after])
    if method == "sequential-joint":
        assert [s.label for s in plan.steps][:2] == [first.label, first.label + ".replanned"]
    else:
        assert len(plan.steps) == len(plan1.steps)


HAVE_SIM, MISSING = sim_available()
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_reduced_paper_protocol_on_the_sim(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """1 tool x 3 configurations x 2 methods on the simulated Baxter: table, files, plots
    agree; a rerun of one run in another process layout gives the identical row."""
    import json

    from tooluse.experiment import run_protocol
    from tooluse.experiment.report import table_i
    from tooluse.experiment.runner import NONDETERMINISTIC_COLUMNS, run_experiment
    from tooluse.experiment.scenarios import RunSpec
    from tooluse.experiment.trial import TrialSetup, sim_trial

    result = run_protocol("paper", tmp_path, tools=["glue-pen"], configs=["c08", "c09", "c10"],
                          workers=2, progress=False, video=False)
    out = tmp_path / "paper"
    assert result.trial == "sim" and len(result.rows) == 6
    assert {r["trial"] for r in result.rows} == {"sim"}
    seen_key = "paper__glue-pen__nominal__c09__dmp"
    for name in ("summary.json", "table_i.md", "top_view.png", "timeline_glue-pen.png",
                 "demos/glue-pen.parquet", f"artifacts/{seen_key}.episode.parquet",
                 f"artifacts/{seen_key}.plan.parquet"):
        assert (out / name).is_file(), name
    assert (out / "timeline_glue-pen.png").read_bytes()[:8] == PNG
    summary = json.loads((out / "summary.json").read_text())
    row = table_i(result.rows)[0]
    cell = summary["tools"]["glue-pen"]["methods"]["dmp"]
    assert (cell["successes"], cell["trials"]) == row["ours_dmp"]
    for r in result.rows:
        stages = [r[f"stage_{s}"] for s in ("positioned", "pressed", "released", "neutral")]
        # success needs every stage; a run can pass all stages and still fail (collision)
        assert not r["success"] or all(stages)
        assert r["success"] or r["failure_reason"]
    # same seed, other worker layout (in-process): the same row, bit for bit
    one = next(r for r in result.rows if r["region"] == "seen" and r["method"] == "dmp")
    spec = RunSpec.from_row(one)
    again = run_experiment([spec], tmp_path / "again", trial=sim_trial,
                           setup=TrialSetup(demo_dir=str(out / "demos")), workers=1,
                           progress=False)
    keep = [k for k in one if k not in NONDETERMINISTIC_COLUMNS]
    assert {k: again[0][k] for k in keep} == {k: one[k] for k in keep}
