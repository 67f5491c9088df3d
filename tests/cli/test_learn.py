import json

import numpy as np
import pytest
from typer.testing import CliRunner

from tooluse.cli import app, main
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.plan import Plan
from tooluse.synthetic import synthetic_demo

runner = CliRunner()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    demo = synthetic_demo("tacker").demo
    demo.to_parquet(root / "demo.parquet")
    demo.to_csv(root / "demo.csv")
    return root


def test_learn_plan_inspect(files) -> None:
    model = files / "model.json"
    r = runner.invoke(app, ["learn", str(files / "demo.parquet"), "-o", str(model)])
    assert r.exit_code == 0, r.output
    for label in ("mp0", "mp1", "mp2.before", "mp2.during", "mp2.after"):
        assert label in r.output
    assert json.loads(model.read_text())["kind"] == "model"
    plan = files / "plan.parquet"
    r = runner.invoke(app, ["plan", str(model), "--action-point", "0.75", "0.0", "-0.05",
                            "--yaw", "20", "-o", str(plan)])
    assert r.exit_code == 0, r.output
    p = Plan.from_parquet(plan)
    expect = ToolUseModel.load(model).plan(
        Pose.from_xyz_rpy((0.75, 0.0, -0.05), (0.0, 0.0, np.radians(20.0))))
    assert np.array_equal(p.arms["left"].positions, expect.arms["left"].positions)
    for f in (files / "demo.parquet", model, plan):
        r = runner.invoke(app, ["inspect", str(f)])
        assert r.exit_code == 0, r.output
    assert "mp2.during" in runner.invoke(app, ["inspect", str(plan)]).output
    assert "frame" in runner.invoke(app, ["inspect", str(model)]).output


@pytest.mark.parametrize("method", ["sequential-cartesian", "sequential-joint"])
def test_learn_baselines_and_csv(files, method) -> None:
    out = files / f"{method}.json"
    r = runner.invoke(app, ["learn", str(files / "demo.csv"), "--tool", "tacker",
                            "--tool-arm", "right", "-o", str(out), "--method", method])
    assert r.exit_code == 0, r.output
    assert ToolUseModel.load(out).method == method


def test_plot_demo(files) -> None:
    png = files / "demo.png"
    r = runner.invoke(app, ["plot-demo", str(files / "demo.parquet"), "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["learn", "{root}/missing.parquet", "-o", "{root}/m.json"], "does not exist"),
        (["learn", "{root}/demo.parquet", "-o", "{root}/m.json", "--method", "gmm"], "method"),
        (["learn", "{root}/demo.csv", "-o", "{root}/m.json"], "--tool"),
        (["plan", "{root}/demo.parquet", "--action-point", "1", "0", "0", "-o",
          "{root}/p.parquet"], "JSON"),
        (["inspect", "{root}/nothing.json"], "does not exist"),
        (["plan", "{root}/model.json", "--action-point", "1", "0", "0", "-o",
          "{root}/p.parquet", "--duration-scale", "0"], "duration_scale"),
    ],
)
def test_user_errors_are_one_line(files, capsys, args, message) -> None:
    if not (files / "model.json").exists():
        runner.invoke(app, ["learn", str(files / "demo.parquet"), "-o", str(files / "model.json")])
    with pytest.raises(SystemExit) as exc:
        main([a.format(root=files) for a in args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
