"""ROS 2 trajectory export hardening (issue 26): the bag and its goal YAML files are written
together or not at all, no output may be an input, and every argument is checked before
the IK (templates, tolerances, names, controllers, types)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_ros2_trajectory import START, LinearSolver, _plan

from tooluse.cli import main
from tooluse.errors import BagError, OutputPathError, ToolUseError, ValidationError
from tooluse.io.ros2_trajectory import (
    MAX_BAG_NAME,
    ArmTrajectory,
    JointLimits,
    export_trajectory,
    plan_trajectories,
    read_trajectories,
    write_trajectory_bag,
)

FAST = {"joint_solver": LinearSolver(), "plan_tolerance": None, "start_time": START}


class CountingSolver(LinearSolver):
    """Counts IK calls: a refused argument must be refused before the first."""

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def __call__(self, arm: str, pose: Any, seed: np.ndarray | None) -> np.ndarray:
        self.calls += 1
        return super().__call__(arm, pose, seed)


def _state(root: Path) -> dict[str, bytes | str]:
    out: dict[str, bytes | str] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = ("-> " + os.readlink(p) if p.is_symlink() else "dir" if p.is_dir()
                    else p.read_bytes())
    return out


@pytest.fixture
def plan_file(tmp_path: Path) -> Path:
    path = tmp_path / "plan.parquet"
    _plan().to_parquet(path)
    return path


def _cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exc:
        main(args)
    err = capsys.readouterr().err
    return int(exc.value.code or 0), err


def _export_cli(plan_file: Path, out: Path, *extra: str) -> list[str]:
    return ["export", str(plan_file), "-o", str(out), "--ros2", "--trajectory", "--no-progress",
            "--start-time", str(START), *extra]


# ------------------------------------------------------------------ all or nothing
@pytest.mark.parametrize("blocker", ["folder", "dangling"])
def test_a_blocked_goal_yaml_leaves_the_old_bag(tmp_path: Path, plan_file: Path,
                                                capsys: pytest.CaptureFixture[str],
                                                blocker: str) -> None:
    out = tmp_path / "t"
    assert _cli(_export_cli(plan_file, out), capsys)[0] == 0
    yaml = tmp_path / "t.right.goal.yaml"
    yaml.unlink()
    if blocker == "folder":
        yaml.mkdir()
    else:
        yaml.symlink_to(tmp_path / "nowhere" / "x.yaml")
    before = _state(tmp_path)
    code, err = _cli(_export_cli(plan_file, out, "--storage", "mcap"), capsys)
    assert code == 2 and "t.right.goal.yaml" in err and len(err.strip().splitlines()) == 1
    assert _state(tmp_path) == before


def test_a_yaml_write_that_fails_leaves_the_old_bag(tmp_path: Path, plan_file: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "t"
    export_trajectory(_plan(), out, **FAST)
    before = _state(tmp_path)
    real = Path.write_text

    def full(self: Path, *args: Any, **kwargs: Any) -> int:
        if self.name.endswith(".right.goal.yaml"):
            raise OSError(28, "No space left on device", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OutputPathError, match=r"No space left on device.*nothing was changed"):
        export_trajectory(_plan(), out, storage="mcap", **FAST)
    monkeypatch.setattr(Path, "write_text", real)
    assert _state(tmp_path) == before


@pytest.mark.parametrize("fail_at", [2, 4, 6])
def test_a_rename_that_fails_restores_the_old_outputs(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch,
                                                      fail_at: int) -> None:
    out = tmp_path / "t"
    export_trajectory(_plan(), out, **FAST)
    before = _state(tmp_path)
    real = os.replace
    calls = {"n": 0}

    def flaky(src: Any, dst: Any) -> None:
        calls["n"] += 1
        if calls["n"] == fail_at:
            raise OSError(28, "No space left on device", str(dst))
        real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OutputPathError, match="nothing was changed"):
        export_trajectory(_plan(), out, storage="mcap", **FAST)
    monkeypatch.setattr(os, "replace", real)
    assert _state(tmp_path) == before


def test_ctrl_c_while_writing_leaves_everything(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "t"
    export_trajectory(_plan(), out, **FAST)
    before = _state(tmp_path)
    real = Path.write_text

    def interrupted(self: Path, *args: Any, **kwargs: Any) -> int:
        if self.name.endswith(".left.goal.yaml"):
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", interrupted)
    with pytest.raises(KeyboardInterrupt):
        export_trajectory(_plan(), out, storage="mcap", **FAST)
    monkeypatch.setattr(Path, "write_text", real)
    assert _state(tmp_path) == before


def test_an_input_named_like_a_goal_yaml_is_not_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan_file = tmp_path / "t.left.goal.yaml"
    _plan().to_parquet(plan_file)
    data = plan_file.read_bytes()
    code, err = _cli(_export_cli(plan_file, tmp_path / "t"), capsys)
    assert code == 2 and "is the input" in err
    assert plan_file.read_bytes() == data and not (tmp_path / "t").exists()
    solver = CountingSolver()
    with pytest.raises(OutputPathError, match="is the input"):
        export_trajectory(_plan(), tmp_path / "t", joint_solver=solver, plan_tolerance=None,
                          inputs=[plan_file])
    assert solver.calls == 0


def test_a_bag_folder_holding_the_input_is_refused(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t"
    export_trajectory(_plan(), out, **FAST)
    inner = out / "plan.parquet"
    _plan().to_parquet(inner)
    code, err = _cli(_export_cli(inner, out), capsys)
    assert code == 2 and "contains the input" in err and inner.is_file()


# ------------------------------------------------------------------ bounds before the IK
@pytest.mark.parametrize("template", ["{arm}_{x}", "{arm!r}_a", "{arm:>9}_a", "{arm}_{}",
                                      "{arm}_{0}", "{arm.upper}_a", "{arm}_{", "{arm[0]}_a"])
def test_joint_name_templates_with_unknown_fields(tmp_path: Path, template: str) -> None:
    names = [f"{{arm}}_j{k}" for k in range(6)] + [template]
    solver = CountingSolver()
    with pytest.raises(ValidationError, match="template"):
        export_trajectory(_plan(), tmp_path / "t", joint_solver=solver, joint_names=names)
    assert solver.calls == 0


def test_cli_joint_names_with_unknown_fields_are_refused_before_the_ik(
    tmp_path: Path, plan_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = ",".join([f"{{arm}}_j{k}" for k in range(6)] + ["{arm}_{x}"])
    code, err = _cli(_export_cli(plan_file, tmp_path / "t", "--joint-names", names), capsys)
    assert code == 2 and "'{x}'" in err
    assert not (tmp_path / "t").exists()


def test_braces_escaped_in_templates_are_kept(tmp_path: Path) -> None:
    names = [f"{{arm}}_{{{{j{k}}}}}" for k in range(7)]
    bag, _ = export_trajectory(_plan(), tmp_path / "t", joint_names=names, **FAST)
    traj = read_trajectories(bag)["/left_arm_controller/joint_trajectory"]
    assert traj.joint_names[0] == "left_{j0}"


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e30, -1.0, 0.0, 3601.0,
                                   "0.5", None, True, [0.5]])
def test_goal_time_tolerance_is_bounded(tmp_path: Path, value: Any) -> None:
    solver = CountingSolver()
    with pytest.raises(ValidationError, match="goal_time_tolerance"):
        export_trajectory(_plan(), tmp_path / "t", joint_solver=solver, plan_tolerance=None,
                          goal_time_tolerance=value)
    assert solver.calls == 0 and not (tmp_path / "t").exists()


def test_goal_time_tolerance_in_range_is_written(tmp_path: Path) -> None:
    _, yamls = export_trajectory(_plan(), tmp_path / "t", goal_time_tolerance=3600.0, **FAST)
    assert "goal_time_tolerance: {sec: 3600, nanosec: 0}" in yamls["left"].read_text()


def test_a_long_bag_name_is_refused_before_the_ik(tmp_path: Path, plan_file: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(_export_cli(plan_file, tmp_path / ("x" * 230)), capsys)
    assert code == 2 and "230 bytes" in err and len(err.strip().splitlines()) == 1
    solver = CountingSolver()
    with pytest.raises(OutputPathError, match=f"at most {MAX_BAG_NAME}"):
        export_trajectory(_plan(), tmp_path / ("x" * (MAX_BAG_NAME + 1)), joint_solver=solver,
                          plan_tolerance=None)
    assert solver.calls == 0


def test_the_longest_bag_name_is_written(tmp_path: Path) -> None:
    # sqlite3 needs the whole path short: write in a short folder
    out = tmp_path / ("y" * MAX_BAG_NAME)
    storage = "sqlite3" if len(str(tmp_path)) < 60 else "mcap"
    bag, yamls = export_trajectory(_plan(), out, storage=storage, **FAST)
    assert "/left_arm_controller/joint_trajectory" in read_trajectories(bag)
    assert all(y.is_file() for y in yamls.values())


@pytest.mark.parametrize("name", ["a?b", "a#b", "50%"])
def test_sqlite_uri_characters_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputPathError, match="SQLite"):
        export_trajectory(_plan(), tmp_path / name, **FAST)
    assert list(tmp_path.iterdir()) == []
    bag, _ = export_trajectory(_plan(), tmp_path / name, storage="mcap", **FAST)
    assert bag.is_dir()


def test_a_sqlite_path_too_long_is_refused(tmp_path: Path) -> None:
    deep = tmp_path / ("d" * 150) / ("e" * 150)
    with pytest.raises(OutputPathError, match="too long for sqlite3"):
        export_trajectory(_plan(), deep / ("f" * 100), **FAST)


@pytest.mark.parametrize("controller", ["", "/left", "left/", "a//b", "1left", "left arm",
                                        "left-arm", "x" * 201, "ünï", "a/2b", 7, None])
def test_controllers_must_be_ros2_names(tmp_path: Path, controller: Any) -> None:
    solver = CountingSolver()
    with pytest.raises(ValidationError, match="controller of the left arm"):
        export_trajectory(_plan(), tmp_path / "t", joint_solver=solver, plan_tolerance=None,
                          controllers={"left": controller})
    assert solver.calls == 0 and not (tmp_path / "t").exists()


def test_namespaced_controllers_are_written(tmp_path: Path) -> None:
    bag, yamls = export_trajectory(_plan(), tmp_path / "t",
                                   controllers={"left": "robot1/_left_2"}, **FAST)
    topics = read_trajectories(bag)
    assert "/robot1/_left_2/joint_trajectory" in topics
    assert "/right_arm_controller/joint_trajectory" in topics
    assert "/robot1/_left_2/follow_joint_trajectory" in yamls["left"].read_text()


@pytest.mark.parametrize("controllers", [{"middle": "c"}, ["left"], "left", {1: "c"}])
def test_controllers_of_unknown_arms(tmp_path: Path, controllers: Any) -> None:
    with pytest.raises(ValidationError, match="controllers"):
        export_trajectory(_plan(), tmp_path / "t", controllers=controllers, **FAST)


# ------------------------------------------------------------------ wrong types
@pytest.mark.parametrize("kwargs", [
    {"plan": "plan.parquet"}, {"plan": None}, {"rate": "50"}, {"rate": math.nan},
    {"rate": -1.0}, {"rate": 1e9}, {"rate": True}, {"storage": "zip"}, {"storage": None},
    {"storage": ["mcap"]}, {"joint_names": "left_s0"}, {"joint_names": ["a"] * 6},
    {"joint_names": [1, 2, 3, 4, 5, 6, 7]}, {"joint_names": {"left": ["a"] * 7}},
    {"joint_names": {"left": [f"a{k}" for k in range(7)], "right": "abcdefg"}},
    {"joint_names": {"left": [f"a{k}" for k in range(7)], "right": [f"b{k}" for k in range(7)],
                     "head": []}},
    {"joint_names": 7}, {"joint_names": [f"{{arm}}_\n{k}" for k in range(7)]},
    {"joint_names": ["", "a", "b", "c", "d", "e", "f"]},
    {"limits": "baxter"}, {"limits": 20.0}, {"plan_tolerance": (0.05,)},
    {"plan_tolerance": (math.nan, 0.3)}, {"plan_tolerance": "0.05"}, {"joint_solver": "ik"},
    {"progress": 3}, {"start_time": "now"}, {"start_time": -1.0}, {"start_time": math.inf},
    {"inputs": 3}, {"path": None}, {"path": 3.5}, {"path": ""}, {"controllers": 3},
])
def test_export_trajectory_with_wrong_arguments(tmp_path: Path, kwargs: dict[str, Any]) -> None:
    solver = CountingSolver()
    args: dict[str, Any] = {"plan": _plan(), "path": tmp_path / "t", "joint_solver": solver,
                            "plan_tolerance": None}
    args.update(kwargs)
    plan, path = args.pop("plan"), args.pop("path")
    with pytest.raises((ValidationError, OutputPathError)) as exc:
        export_trajectory(plan, path, **args)
    assert "\n" not in str(exc.value)
    assert solver.calls == 0 and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("acceleration", [math.nan, math.inf, 0.0, -1.0, 1e30, "20", [1.0] * 6,
                                          [1.0] * 6 + [math.nan]])
def test_acceleration_limits_are_bounded(acceleration: Any) -> None:
    with pytest.raises(ValidationError, match="acceleration"):
        JointLimits.baxter(acceleration)


def test_joint_limits_of_the_wrong_shape() -> None:
    good = JointLimits.baxter()
    with pytest.raises(ValidationError, match="shape"):
        JointLimits(good.lower[:6], good.upper, good.velocity, good.acceleration)
    with pytest.raises(ValidationError, match="below"):
        JointLimits(good.upper, good.lower, good.velocity, good.acceleration)
    with pytest.raises(ValidationError, match="velocity"):
        JointLimits(good.lower, good.upper, -good.velocity, good.acceleration)


@pytest.mark.parametrize("value", ["nan", "inf", "1e30", "-1", "0"])
def test_cli_max_acceleration_is_bounded(tmp_path: Path, plan_file: Path, value: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(_export_cli(plan_file, tmp_path / "t", "--max-acceleration", value),
                     capsys)
    assert code == 2 and "--max-acceleration" in err
    assert not (tmp_path / "t").exists()


def _trajectories() -> dict[str, ArmTrajectory]:
    return plan_trajectories(_plan(), LinearSolver())


@pytest.mark.parametrize("bad", [
    None, [], {"left": None, "right": None}, "trajectories", {"left": 1},
    "nan-positions", "short-names", "times-backwards",
])
def test_write_trajectory_bag_with_wrong_trajectories(tmp_path: Path, bad: Any) -> None:
    trajs: Any = bad
    if bad == "nan-positions":
        trajs = _trajectories()
        p = trajs["left"].positions.copy()
        p[3, 2] = math.nan
        trajs["left"] = ArmTrajectory("left", trajs["left"].joint_names, trajs["left"].times, p,
                                      trajs["left"].velocities, trajs["left"].accelerations)
    elif bad == "short-names":
        trajs = _trajectories()
        t = trajs["right"]
        trajs["right"] = ArmTrajectory("right", t.joint_names[:6], t.times, t.positions,
                                       t.velocities, t.accelerations)
    elif bad == "times-backwards":
        trajs = _trajectories()
        t = trajs["right"]
        trajs["right"] = ArmTrajectory("right", t.joint_names, t.times[::-1].copy(),
                                       t.positions, t.velocities, t.accelerations)
    with pytest.raises(ValidationError):
        write_trajectory_bag(trajs, tmp_path / "t")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs", [{"storage": 3}, {"custom": {"a": 1}}, {"custom": "x"},
                                    {"goal_time_tolerance": math.nan},
                                    {"controllers": {"left": ""}}, {"start_time": "x"}])
def test_write_trajectory_bag_with_wrong_arguments(tmp_path: Path,
                                                   kwargs: dict[str, Any]) -> None:
    with pytest.raises(ValidationError):
        write_trajectory_bag(_trajectories(), tmp_path / "t", **kwargs)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("what", ["missing", "file", "empty-folder", "junk-folder", 3, None])
def test_read_trajectories_of_what_is_not_a_bag(tmp_path: Path, what: Any) -> None:
    path: Any = what
    if what == "missing":
        path = tmp_path / "nope"
    elif what == "file":
        path = tmp_path / "f"
        path.write_text("x")
    elif what == "empty-folder":
        path = tmp_path / "d"
        path.mkdir()
    elif what == "junk-folder":
        path = tmp_path / "j"
        path.mkdir()
        (path / "metadata.yaml").write_bytes(b"\xff\xfe: [")
    with pytest.raises(ToolUseError) as exc:
        read_trajectories(path)
    assert isinstance(exc.value, BagError | ValidationError)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("name", ["t\nfoo: bar", "t\tx", "t\x1b[31m"])
def test_control_characters_in_the_bag_name_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputPathError, match="control character"):
        export_trajectory(_plan(), tmp_path / name, **FAST)
    assert list(tmp_path.iterdir()) == []


def test_the_goal_files_command_line_quotes_the_file_name(tmp_path: Path) -> None:
    yaml = pytest.importorskip("yaml")
    _, yamls = export_trajectory(_plan(), tmp_path / "my plan $(x)", storage="mcap", **FAST)
    first = yamls["left"].read_text().splitlines()[0]
    assert "cat 'my plan $(x).left.goal.yaml'" in first
    assert yaml.safe_load(yamls["left"].read_text())["trajectory"]["points"]
