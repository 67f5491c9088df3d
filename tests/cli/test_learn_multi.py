"""``tooluse learn a.parquet b.parquet c.parquet``: one model from several demonstrations."""

import json

import pytest
from typer.testing import CliRunner

from tooluse.cli import app, main
from tooluse.frames import yaw_pose
from tooluse.plan import Plan
from tooluse.synthetic import synthetic_demo

runner = CliRunner()


def test_learn_from_several_files_and_plan_with_confidence(tmp_path, capsys) -> None:
    aps = [yaw_pose((0.72, 0.0, -0.06), 0.0), yaw_pose((0.80, 0.08, -0.04), 0.3),
           yaw_pose((0.68, -0.08, -0.08), -0.25)]
    paths = []
    for k, ap in enumerate(aps):
        p = tmp_path / f"d{k}.parquet"
        synthetic_demo("drill", action_point=ap, seed=k).demo.to_parquet(p)
        paths.append(str(p))
    model = tmp_path / "model.json"
    r = runner.invoke(app, ["learn", *paths, "-o", str(model)])
    assert r.exit_code == 0, r.output
    assert "frames from 3 demonstrations" in r.output and "no (rule)" in r.output
    assert len(json.loads(model.read_text())["demonstrations"]) == 3
    plan = tmp_path / "plan.parquet"
    r = runner.invoke(app, ["plan", str(model), "--action-point", "0.9", "0.2", "-0.05",
                            "-o", str(plan)])
    assert r.exit_code == 0, r.output
    assert "confidence: P' is" in r.output and "goal spread" in r.output
    assert Plan.from_parquet(plan).metadata["confidence"]["n_demos"] == 3
    # a demonstration with another structure is refused in one line naming it
    odd = tmp_path / "odd.parquet"
    synthetic_demo("drill", press_cycles=2).demo.to_parquet(odd)
    with pytest.raises(SystemExit) as exc:
        main(["learn", paths[0], str(odd), "-o", str(tmp_path / "m2.json")])
    assert exc.value.code == 2 and "demonstration 1" in capsys.readouterr().err
