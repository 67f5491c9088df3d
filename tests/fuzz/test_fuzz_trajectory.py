"""Fuzz the ROS 2 trajectory export: ``tooluse export --ros2 --trajectory`` with junk option
values and awkward outputs (an earlier bag, an input named like a goal file, folders,
dangling links, long names), and the library's ``export_trajectory`` /
``write_trajectory_bag`` / name checks with junk arguments. The contract: success (the bag
and both goal files read back with no NaN), or exit 2 / a ToolUseError with one line,
and every file that existed before unchanged."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fuzz_helpers import (
    assert_cli_contract,
    assert_finite,
    assert_unchanged,
    count,
    fuzz_settings,
    junk,
    library_call,
    mostly,
    run_cli_in,
    snapshot,
    weird_floats,
)
from hypothesis import event, given
from hypothesis import strategies as st

numbers = st.sampled_from(["10", "5", "50", "nan", "inf", "-inf", "-1", "0", "abc", "", "1e400",
                           "1e9", "1e30", "0x10", "1,2", "2000"])
templates = st.sampled_from([
    "{arm}_s0,{arm}_s1,{arm}_e0,{arm}_e1,{arm}_w0,{arm}_w1,{arm}_w2",
    "{arm}_j1,{arm}_j2,{arm}_j3,{arm}_j4,{arm}_j5,{arm}_j6,{arm}_j7",
    "{arm}_a,{arm}_b,{arm}_c,{arm}_d,{arm}_e,{arm}_f,{arm}_{x}",
    "{arm}_a,{arm}_b,{arm}_c,{arm}_d,{arm}_e,{arm}_f,{arm!r}",
    "{arm}_a,{arm}_b,{arm}_c,{arm}_d,{arm}_e,{arm}_f,{arm:>40}",
    "{arm}_a,{arm}_b,{arm}_c,{arm}_d,{arm}_e,{arm}_f,{arm}_{",
    "{arm}_a,{arm}_a,{arm}_c,{arm}_d,{arm}_e,{arm}_f,{arm}_g", "a,b,c,d,e,f,g", "", ",,,",
    "{arm}_{0},{arm}_b,{arm}_c,{arm}_d,{arm}_e,{arm}_f,{arm}_g",
])
#: -o values: fresh, an earlier bag, the plan, an input named like a goal file, a folder
#: that is not a bag, under a file, dangling links at the bag or a goal file, too long,
#: empty, '.', SQLite URI characters
outputs = st.sampled_from([
    "t", "t", "oldbag", "oldbag", "plan.parquet", "g", "adir", "afile/t", "dangling",
    "blocked", "x" * 230, "y" * 200, "", ".", "a?b", "sub/t", "link",
])


@st.composite
def argv(draw: Any) -> list[str]:
    plan = draw(mostly(st.just("plan.parquet"),
                       st.sampled_from(["g.left.goal.yaml", "missing.parquet", "afile", ""]),
                       0.85))
    args = ["export", plan, "-o", draw(outputs), "--ros2", "--trajectory", "--no-progress"]
    # the rate is always given (10 Hz: a quick IK; the plan's own 839 samples take seconds)
    args += ["--rate", draw(mostly(st.sampled_from(["10", "5"]), numbers, 0.6))]
    for option, values in (("--start-time", mostly(st.just("1700000000"), numbers, 0.5)),
                           ("--joint-names", templates),
                           ("--max-acceleration", mostly(st.just("20"), numbers, 0.5)),
                           ("--storage", st.sampled_from(["mcap", "sqlite3", "x", ""]))):
        if draw(st.integers(0, 2)) == 0:
            args += [option, draw(values)]
    if draw(st.integers(0, 19)) == 19:  # rare (hypothesis favours 0)
        args.append(draw(st.sampled_from(["--poses-only", "--no-ros2", "--nope", "-o"])))
    return args


@pytest.fixture(scope="module")
def old_bag(files: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An earlier export (bag + goal files) to be replaced or kept."""
    from tooluse.io.ros2_trajectory import export_trajectory
    from tooluse.plan import Plan

    root = tmp_path_factory.mktemp("fuzz-trajectory")
    export_trajectory(Plan.from_parquet(files["plan"]), root / "oldbag", rate=10.0,
                      storage="mcap", start_time=1.7e9)
    return root


def _sandbox(root: Path, files: dict[str, Path], old: Path) -> None:
    shutil.copyfile(files["plan"], root / "plan.parquet")
    shutil.copyfile(files["plan"], root / "g.left.goal.yaml")  # an input named like a goal
    shutil.copytree(old / "oldbag", root / "oldbag")
    for arm in ("left", "right"):
        shutil.copyfile(old / f"oldbag.{arm}.goal.yaml", root / f"oldbag.{arm}.goal.yaml")
    (root / "afile").write_text("not a folder\n")
    (root / "adir").mkdir()
    (root / "adir" / "notes.txt").write_text("mine\n")
    (root / "dangling").symlink_to(root / "nowhere" / "bag")
    (root / "blocked.right.goal.yaml").mkdir()  # a folder where a goal file goes
    (root / "link.left.goal.yaml").symlink_to(root / "plan.parquet")


def _check_outputs(bag: Path) -> None:
    from tooluse.io.ros2_trajectory import read_trajectories

    yaml = pytest.importorskip("yaml")
    msgs = read_trajectories(bag)
    for topic, msg in msgs.items():
        if topic.endswith("/joint_trajectory"):
            assert len(msg.joint_names) == 7
            for p in msg.points:
                assert_finite(topic, [p.positions, p.velocities, p.accelerations])
    for arm in ("left", "right"):
        doc = yaml.safe_load((bag.parent / f"{bag.name}.{arm}.goal.yaml").read_text())
        assert_finite(f"{arm} goal", np.array([p["positions"]
                                               for p in doc["trajectory"]["points"]]))


@fuzz_settings(30)
@given(args=argv())
def test_cli_export_trajectory(files: dict[str, Path], old_bag: Path, args: list[str]) -> None:
    count("cli export --trajectory")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root, files, old_bag)
        before = snapshot(root)
        code, _, err = run_cli_in(root, args)
        assert_cli_contract(args, code, err)
        event(f"exit {code}" + (f": {err[7:47]}" if code else ""))
        after = snapshot(root)
        if code != 0:
            assert_unchanged(before, after)
            return
        out = root / args[args.index("-o") + 1]
        mine = {out.name, f"{out.name}.left.goal.yaml", f"{out.name}.right.goal.yaml"}
        kept = {k: v for k, v in before.items() if Path(k).parts[0] not in mine}
        assert_unchanged(kept, after)
        assert out.resolve() != (root / "plan.parquet").resolve()
        _check_outputs(out)


class _Solver:
    """A smooth, fast stand-in for the IK (q from the hand position)."""

    def __call__(self, arm: str, pose: Any, seed: Any) -> np.ndarray:
        p = pose.position
        return np.array([p[0] - 0.7, 0.3 * p[1], 0.1, 1.0 + 0.1 * p[2], 0.0, 0.5,
                         0.2 if arm == "left" else -0.2])


names_junk = st.one_of(
    junk, st.lists(st.sampled_from(["{arm}_a", "{arm}_b", "{x}", "{arm!s}", "", "a b", "\n",
                                    "{arm}_c", "{{arm}}", "{arm}_{arm}"]), max_size=8),
    st.dictionaries(st.sampled_from(["left", "right", "head", ""]),
                    st.lists(st.text(max_size=4), max_size=8), max_size=3),
)
controllers_junk = st.one_of(
    junk,
    st.dictionaries(st.sampled_from(["left", "right", "head"]),
                    st.one_of(st.sampled_from(["", "/", "a//b", "1a", "ns/ctrl", "left_ctrl",
                                               "a/", "/a", "x" * 300, "ünï", "a-b"]),
                              st.text(max_size=6), junk),
                    max_size=2),
)


@pytest.fixture(scope="module")
def plan(files: dict[str, Path]) -> Any:
    from tooluse.plan import Plan

    return Plan.from_parquet(files["plan"])


@fuzz_settings(60)
@given(data=st.data())
def test_export_trajectory_arguments(plan: Any, data: Any) -> None:
    """Junk arguments are refused before the IK with a ToolUseError; valid ones write."""
    count("export_trajectory arguments")
    from tooluse.io.ros2_trajectory import JointLimits, export_trajectory

    draw = data.draw
    kwargs: dict[str, Any] = {
        "rate": draw(mostly(st.sampled_from([10.0, 5.0]), st.one_of(weird_floats, junk))),
        "storage": draw(mostly(st.sampled_from(["mcap"] * 4 + ["sqlite3"]), junk)),
        "joint_names": draw(mostly(st.just(None), names_junk, 0.7)),
        "controllers": draw(mostly(st.just(None), controllers_junk, 0.7)),
        "start_time": draw(mostly(st.just(1.7e9), st.one_of(weird_floats, junk))),
        "goal_time_tolerance": draw(mostly(st.sampled_from([0.5, 3600.0]),
                                           st.one_of(weird_floats, junk))),
        "limits": draw(mostly(st.just(JointLimits.baxter(1e6)), junk, 0.9)),
        "plan_tolerance": draw(mostly(st.just(None), junk, 0.9)),
        "inputs": draw(mostly(st.just(()), junk, 0.9)),
    }
    calls = {"n": 0}
    solver = _Solver()

    def counted(arm: str, pose: Any, seed: Any) -> np.ndarray:
        calls["n"] += 1
        return solver(arm, pose, seed)

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        name = draw(mostly(st.just("t"), st.sampled_from(["", ".", "x" * 240, "a?b", "d/"]),
                           0.9))
        path: Any = root / name if name else name
        given_plan: Any = plan if draw(mostly(st.just(True), st.just(False), 0.95)) else "plan"
        out, err = library_call(lambda: export_trajectory(given_plan, path,
                                                          joint_solver=counted, **kwargs))
        if err is None:
            bag, _ = out
            _check_outputs(bag)
        elif not type(err).__name__ == "TrajectoryError":
            assert calls["n"] == 0, f"{err!r} raised after the IK"
            assert list(root.iterdir()) == [], "a refused export left files"


@fuzz_settings(300)
@given(template=st.one_of(st.text(max_size=12), junk,
                          st.sampled_from(["{arm}", "{arm}_{x}", "{", "}", "{{}}", "{arm!r}",
                                           "{arm:{arm}}", "{arm[0]}", "{arm.x}", "{0}"])),
       controller=st.one_of(st.text(max_size=12), junk))
def test_name_checks(template: Any, controller: Any) -> None:
    """The template and controller checks: a ValidationError or a name that formats and
    is a relative ROS 2 name."""
    count("joint template / controller name")
    import re

    from tooluse.io.ros2_trajectory import check_controller_name, check_joint_template

    out, err = library_call(lambda: check_joint_template(template))
    if err is None:
        assert isinstance(out.format(arm="left"), str)
    out, err = library_call(lambda: check_controller_name("left", controller))
    if err is None:
        assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*", out)
