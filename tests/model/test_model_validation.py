"""Regression tests of issue 11 at the model boundary: plan and learn arguments validated
before anything runs, every plan size bounded before allocating (library and CLI)."""

from __future__ import annotations

import dataclasses
import io
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tooluse import _validate
from tooluse.errors import ModelError, ValidationError
from tooluse.frames import yaw_pose
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo


@pytest.fixture(scope="module")
def demo() -> Any:
    return synthetic_demo("drill").demo


@pytest.fixture(scope="module")
def model(demo: Any) -> ToolUseModel:
    return ToolUseModel.learn(demo)


def test_plan_sizes_are_bounded(model: ToolUseModel, demo: Any) -> None:
    ap = demo.action_point()
    with pytest.raises(ValidationError, match=r"dt must be a number in \[1e-05, 10\] s"):
        model.plan(ap, dt=1e-9)  # ~20 GiB before
    with pytest.raises(ValidationError, match="duration_scale must be a number in"):
        model.plan(ap, duration_scale=1e9)
    with pytest.raises(ValidationError, match="samples"):  # in range, but too many rows
        model.plan(ap, duration_scale=100.0, dt=2e-5)
    long = dataclasses.replace(model, segments=(
        dataclasses.replace(model.segments[0], duration=1e9), *model.segments[1:]))
    with pytest.raises(ModelError, match=r"segment mp0: .* 1e\+09 s, outside"):
        long.plan(ap)
    with pytest.raises(ValidationError, match=r"mp1\.during: duration"):
        dataclasses.replace(model.segments[2], duration=float("nan"))
    short = dataclasses.replace(model, segments=(
        dataclasses.replace(model.segments[0], duration=5e-4), *model.segments[1:]))
    with pytest.raises(ValidationError, match="shorter than"):
        short.plan(ap)


def test_plan_argument_types(model: ToolUseModel, demo: Any) -> None:
    ap = demo.action_point()
    with pytest.raises(ValidationError, match="start_poses must be a mapping"):
        model.plan(ap, start_poses="left")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="dt must be a number"):
        model.plan(ap, dt=None)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="duration_scale must be a number"):
        model.plan(ap, duration_scale="abc")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="action_point must be"):
        model.plan([0.7, 0.0, 0.0])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="start_poses"):
        model.plan(ap, start_poses={"left": "here"})  # type: ignore[dict-item]
    with pytest.raises(ValidationError, match="start_poses key"):
        model.plan(ap, start_poses={5: ap})  # type: ignore[dict-item]
    with pytest.raises(ValidationError, match="method must be one of"):
        model.plan(ap, method=np.array([1, 2]))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="return_rule must be one of"):
        model.plan(ap, return_rule=["base"])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"Pose\.position"):
        model.plan(yaw_pose([1e300, 0.0, 0.0]))


def test_model_parts_are_checked(model: ToolUseModel, demo: Any) -> None:
    with pytest.raises(ModelError, match="segments must be a sequence"):
        dataclasses.replace(model, segments="mp0")
    with pytest.raises(ValidationError, match="segment must be"):
        dataclasses.replace(model, segments=(model.segments[0], "mp1"))
    with pytest.raises(ValidationError, match="action_point must be"):
        dataclasses.replace(model, action_point=[0.7, 0.0, 0.0])
    with pytest.raises(ModelError, match="start_poses lacks"):
        dataclasses.replace(model, start_poses={"left": model.start_poses["left"]})
    with pytest.raises(ValidationError, match="initial_gripper"):
        dataclasses.replace(model, initial_gripper={"left": 2.0, "right": 0.0})
    with pytest.raises(ValidationError, match="gripper_command"):
        dataclasses.replace(model.segments[0], gripper_command=float("nan"))
    with pytest.raises(ValidationError, match="index must be"):
        model.goal_for(99, demo.action_point(), model.start_poses)
    with pytest.raises(ValidationError, match="start_poses must be"):
        model.goal_for(0, demo.action_point(), "left")  # type: ignore[arg-type]


def test_learn_arguments(demo: Any) -> None:
    with pytest.raises(ValidationError, match=r"n_basis must be an integer in \[1, 1000\]"):
        ToolUseModel.learn(demo, n_basis=10**7)
    with pytest.raises(ValidationError, match="n_basis"):
        ToolUseModel.learn(demo, n_basis="many")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="demo must be"):
        ToolUseModel.learn("demo.parquet")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="K must be a number in"):
        ToolUseModel.learn(demo, K=1e300)
    with pytest.raises(ValidationError, match="fit_tolerance"):
        ToolUseModel.learn(demo, fit_tolerance=0.1)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="return_tolerance"):
        ToolUseModel.learn(demo, return_tolerance=(float("nan"), 0.1))
    with pytest.raises(ValidationError, match="frames must be a mapping"):
        ToolUseModel.learn(demo, frames="action")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="release_clearance"):
        ToolUseModel.learn(demo, release_clearance=10**400)


def test_valid_plans_are_unchanged(model: ToolUseModel, demo: Any) -> None:
    """The bounds are far from ordinary plans: defaults, a slow replay and a fine dt pass."""
    ap = demo.action_point()
    for scale, dt in ((1.0, 0.01), (2.0, 0.001), (0.5, 0.05)):
        plan = model.plan(ap, duration_scale=scale, dt=dt)
        assert len(plan.times) <= _validate.MAX_PLAN_SAMPLES
        assert np.all(np.isfinite(plan.arms["left"].positions))


def _cli(argv: list[str]) -> tuple[int, str]:
    from tooluse.cli import main

    err = io.StringIO()
    with redirect_stdout(io.StringIO()), redirect_stderr(err):
        try:
            main(argv)
        except SystemExit as exc:
            return int(exc.code or 0), err.getvalue()
    return 0, err.getvalue()


def test_cli_bounds(tmp_path: Path, demo: Any, model: ToolUseModel) -> None:
    """tooluse plan --dt 1e-9 was killed by the kernel; --n-basis 10000000 the same."""
    demo_path, model_path = tmp_path / "demo.parquet", tmp_path / "model.json"
    demo.to_parquet(demo_path)
    model.save(model_path)
    out = tmp_path / "p.parquet"
    code, err = _cli(["plan", str(model_path), "--action-point", "0.72", "0", "-0.05",
                      "--dt", "1e-9", "-o", str(out)])
    assert code == 2 and err.count("\n") == 1 and "dt must be" in err
    code, err = _cli(["plan", str(model_path), "--action-point", "0.72", "0", "-0.05",
                      "--duration-scale", "1e9", "-o", str(out)])
    assert code == 2 and "duration_scale" in err
    assert not out.exists()
    code, err = _cli(["learn", str(demo_path), "--n-basis", "10000000", "-o",
                      str(tmp_path / "m.json")])
    assert code == 2 and err.count("\n") == 1 and "n_basis" in err
    assert not (tmp_path / "m.json").exists()
