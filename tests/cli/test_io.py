"""``tooluse import`` and ``tooluse export`` on real files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from tooluse.cli import app, main
from tooluse.demo import ArmRecording, Demonstration
from tooluse.frames import Pose
from tooluse.io.export import export_demonstration
from tooluse.plan import ArmPlan, Plan

runner = CliRunner()


def _demo() -> Demonstration:
    n = 200
    t = np.arange(n) * 0.01
    arms = {}
    for arm, s in (("left", 1.0), ("right", -1.0)):
        pos = np.column_stack([0.6 + 0.05 * np.sin(t), s * 0.3 + 0 * t, 0.2 + 0 * t])
        act = (t >= 0.2) & (t < 1.0) if arm == "right" else (t >= 1.1) & (t < 1.8)
        grip = np.where((t > 1.3) & (t < 1.5), 0.0, 1.0) if arm == "left" else np.zeros(n)
        arms[arm] = ArmRecording(pos, np.tile([0.0, 1.0, 0.0, 0.0], (n, 1)), grip, grip, act)
    return Demonstration(times=t, arms=arms, action_point_positions=np.array([0.7, 0.0, 0.0]),
                         action_point_quaternions=np.array([0.0, 0.0, 0.0, 1.0]),
                         tool="glue-pen", tool_arm="right")


def test_import_then_load(tmp_path: Path) -> None:
    demo = _demo()
    bag = export_demonstration(demo, tmp_path / "rec.bag", marker_id=4)
    out = tmp_path / "demo.parquet"
    res = runner.invoke(app, ["import", str(bag), "-o", str(out), "--tool", "glue-pen",
                              "--tool-arm", "right", "--marker-id", "4", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "200 samples" in res.output
    back = Demonstration.from_parquet(out)
    np.testing.assert_array_equal(back.arms["right"].activation, demo.arms["right"].activation)
    np.testing.assert_array_equal(back.arms["left"].positions, demo.arms["left"].positions)
    assert back.metadata["marker_id"] == 4


def test_import_with_topic_map_and_fixed_action_point(tmp_path: Path) -> None:
    bag = export_demonstration(_demo(), tmp_path / "rec", ros2=True, storage="mcap")
    tm = tmp_path / "map.json"
    tm.write_text(json.dumps({"markers": "/not/recorded"}))
    out = tmp_path / "demo.parquet"
    res = runner.invoke(app, ["import", str(bag), "-o", str(out), "--tool", "glue-pen",
                              "--tool-arm", "right", "--topic-map", str(tm),
                              "--action-point", "0.8,0.1,0,0,0,0,1"])
    assert res.exit_code == 0, res.output
    np.testing.assert_array_equal(Demonstration.from_parquet(out).action_point().position,
                                  [0.8, 0.1, 0.0])


def test_import_errors_are_one_line(tmp_path: Path, capsys: object) -> None:
    bag = export_demonstration(_demo(), tmp_path / "rec.bag")
    tm = tmp_path / "map.toml"
    tm.write_text('endpoint_state = "/elsewhere/{arm}"\n')
    try:
        main(["import", str(bag), "-o", str(tmp_path / "d.parquet"), "--tool", "glue-pen",
              "--tool-arm", "right", "--topic-map", str(tm), "--no-progress"])
    except SystemExit as exc:
        assert exc.code == 2
    else:  # pragma: no cover - must fail
        raise AssertionError("import of a bag without the mapped topic succeeded")
    err = capsys.readouterr().err  # type: ignore[attr-defined]
    assert "/elsewhere/left" in err and "Traceback" not in err


def test_export_poses_and_csv(tmp_path: Path) -> None:
    m = 20
    t = np.arange(m) * 0.1
    arms = {arm: ArmPlan(np.tile([0.6, s, 0.2], (m, 1)), np.tile([0.0, 1.0, 0.0, 0.0], (m, 1)),
                         np.zeros((m, 3)), np.zeros((m, 3)), np.ones(m))
            for arm, s in (("left", 0.3), ("right", -0.3))}
    plan = Plan(times=t, arms=arms, steps=(), action_point=Pose.identity(), tool="drill",
                tool_arm="right")
    plan_file = plan.to_parquet(tmp_path / "plan.parquet")
    res = runner.invoke(app, ["export", str(plan_file), "-o", str(tmp_path / "p.bag"),
                              "--poses-only", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "p.bag").stat().st_size > 0
    res = runner.invoke(app, ["export", str(plan_file), "-o", str(tmp_path / "p2"), "--ros2",
                              "--poses-only", "--storage", "mcap"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "p2" / "metadata.yaml").exists()
    res = runner.invoke(app, ["export", str(plan_file), "-o", str(tmp_path / "p.csv"),
                              "--poses-only"])
    assert res.exit_code != 0
