"""Issue 26: ExecutorOptions' one range table (``OPTION_RANGES``), checked in one place;
``teach_many`` and ``tooluse sim teach --demos`` bounded before any teaching."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tooluse.errors import ValidationError
from tooluse.sim.executor import (
    EXECUTIONS,
    OPTION_RANGES,
    ExecutorOptions,
    check_option,
    parse_overrides,
)
from tooluse.sim.teach_many import MAX_DEMOS, teach_many, teach_many_to, teach_one
from tooluse.sim.teacher import TEACHER_JOINT_LIMIT_MARGIN, TEACHER_MARGINS

sys.path.insert(0, str(Path(__file__).parents[1] / "fuzz"))
from fuzz_helpers import run_cli


def test_the_table_has_one_row_per_field() -> None:
    assert set(OPTION_RANGES) == {f.name for f in dataclasses.fields(ExecutorOptions)}
    for name, r in OPTION_RANGES.items():
        assert r.describe(), name


def test_every_preset_and_the_teachers_options_stay_valid_and_unchanged() -> None:
    defaults = {f.name: f.default for f in dataclasses.fields(ExecutorOptions)}
    for execution in EXECUTIONS:
        opt = ExecutorOptions.for_execution(execution)
        for name, value in dataclasses.asdict(opt).items():
            assert check_option(name, name, value) == value
    assert dataclasses.asdict(ExecutorOptions()) == defaults
    teacher = ExecutorOptions.noreplan(check_plan=False, margins=TEACHER_MARGINS,
                                       joint_limit_margin=TEACHER_JOINT_LIMIT_MARGIN)
    assert teacher.margins == TEACHER_MARGINS
    assert teacher.joint_limit_margin == TEACHER_JOINT_LIMIT_MARGIN
    # values the tests and docs use
    for kw in ({"initial_joint_noise": 0.002}, {"ik_iterations": 2}, {"settle_time": 2.5},
               {"settle_time": 0.5}, {"hold_settled": True}, {"stop_at_collision": False},
               {"control_rate": 500.0}, {"control_rate": 50}, {"settle_time": 0}):
        ExecutorOptions(**kw)  # type: ignore[arg-type]


@pytest.mark.parametrize(("name", "value", "match"), [
    ("control_rate", 0, r"control_rate must be a number in \[1, 500\] Hz, got 0"),
    ("control_rate", -100.0, "control_rate"),
    ("control_rate", 99.0, r"divides the physics rate 500 Hz.*got 99.0"),
    ("control_rate", 1e9, "control_rate"),
    ("control_rate", math.inf, "control_rate"),
    ("control_rate", True, "control_rate"),
    ("control_rate", "100", "control_rate"),
    ("control_rate", 10**400, "an integer of 401 digits"),
    ("settle_time", -1, r"settle_time must be a number in \[0, 60\] s, got -1"),
    ("settle_time", math.nan, "settle_time"),
    ("settle_time", 1e9, "settle_time"),
    ("ik_iterations", 0, r"ik_iterations must be an integer in \[1, 100\], got 0"),
    ("ik_iterations", 1.0, "ik_iterations"),
    ("ik_iterations", True, "ik_iterations"),
    ("ik_iterations", 10**30, "ik_iterations"),
    ("reach_position_tolerance", -5e-3, r"\(0, 0.1\] m"),
    ("reach_position_tolerance", 0.0, "reach_position_tolerance"),
    ("reach_orientation_tolerance", -0.1, "reach_orientation_tolerance"),
    ("settle_position_tolerance", -1.0, "settle_position_tolerance"),
    ("settle_orientation_tolerance", 4.0, "settle_orientation_tolerance"),
    ("settle_joint_speed", 0.0, "settle_joint_speed"),
    ("initial_joint_noise", -0.01, "initial_joint_noise"),
    ("joint_limit_margin", 0.5, "joint_limit_margin"),
    ("collision_avoidance", 1, "collision_avoidance must be true or false, got 1"),
    ("check_plan", "false", "check_plan"),
    ("posture", 3, "posture must be one of"),
    ("transit", None, "transit must be one of"),
    ("margins", (("body", 0.5),), r"margins 'body' must be a number in \[-0.01, 0.2\] m"),
    ("margins", (("elbow", 0.01),), "names the margin 'elbow'"),
    ("margins", (("body", 0.01), ("body", 0.02)), "twice"),
    ("margins", 0.01, "margins must be"),
    ("margins", (("body",),), "margins must be"),
    ("margins", (("body", math.nan),), "margins 'body'"),
])
def test_out_of_range_values_are_one_line_errors(name: str, value: Any, match: str) -> None:
    with pytest.raises(ValidationError, match=match) as err:
        ExecutorOptions(**{name: value})
    text = str(err.value)
    assert "\n" not in text and f"ExecutorOptions.{name}" in text


def test_numbers_are_stored_as_their_fields_type() -> None:
    opt = ExecutorOptions(control_rate=250, settle_time=np.float64(2.0), ik_iterations=np.int64(3),
                          collision_avoidance=np.bool_(False), margins={"body": 0.02})
    assert type(opt.control_rate) is float and opt.control_rate == 250.0
    assert type(opt.settle_time) is float and type(opt.ik_iterations) is int
    assert opt.collision_avoidance is False and opt.margins == (("body", 0.02),)


def test_unknown_fields_are_refused_by_every_constructor() -> None:
    for make in (ExecutorOptions.paper, ExecutorOptions.noreplan):
        with pytest.raises(ValidationError, match="not ExecutorOptions fields"):
            make(control_rat=100.0)
    with pytest.raises(ValidationError, match="not ExecutorOptions fields"):
        ExecutorOptions.for_execution("aware", bogus=1)


@pytest.mark.parametrize(("items", "match"), [
    (["control_rate=0"], r"executor option control_rate must be a number in \[1, 500\] Hz"),
    (["ik_iterations=0"], "executor option ik_iterations must be an integer"),
    (["settle_time=-1"], "executor option settle_time must be"),
    (["reach_position_tolerance=-1"], "executor option reach_position_tolerance"),
    (["settle_time=1e400"], "settle_time"),
    (["ik_iterations=" + "9" * 5000], "ik_iterations='99"),
    (["x" * 5000 + "=1"], "is not an ExecutorOptions field"),
    ("control_rate=100", "must be a list of NAME=VALUE"),
    ([3], "must be a NAME=VALUE string"),
])
def test_parse_overrides_checks_the_ranges(items: Any, match: str) -> None:
    with pytest.raises(ValidationError, match=match) as err:
        parse_overrides(items)
    assert "\n" not in str(err.value) and len(str(err.value)) < 800


# ------------------------------------------------------------------ several demonstrations
@pytest.mark.parametrize(("n", "match"), [
    (0, r"n \(demonstrations\) must be an integer in \[1, 50\]"),
    (MAX_DEMOS + 1, r"\[1, 50\]"),
    (10**9, r"\[1, 50\]"),
    (True, "n"),
    (2.0, "n"),
])
def test_teach_many_bounds_the_count(tmp_path: Path, n: Any, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        teach_many("drill", n)
    with pytest.raises(ValidationError, match=match):
        teach_many_to(tmp_path / "d", "drill", n)
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"seed": -1}, "seed"),
    ({"seed": 2**70}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"execution": "careful"}, "execution must be one of"),
    ({"tool_arm": "middle"}, "tool_arm"),
    ({"seen": (0.7, 0.0, 0.0)}, "seen must be a tooluse.frames.Pose"),
])
def test_teaching_arguments_are_checked_before_teaching(
    tmp_path: Path, kwargs: dict[str, Any], match: str
) -> None:
    with pytest.raises(ValidationError, match=match):
        teach_many_to(tmp_path / "d", "drill", 2, **kwargs)
    with pytest.raises(ValidationError, match=match):
        teach_one("drill", 1, **kwargs)
    assert not (tmp_path / "d").exists()


def test_teach_many_to_refuses_unknown_tools_and_indices(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="not a built-in tool"):
        teach_many_to(tmp_path / "d", "hammer", 2)
    with pytest.raises(ValidationError, match="tool must be"):
        teach_many_to(tmp_path / "d", 3, 2)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="demonstration index"):
        teach_one("drill", -1)
    with pytest.raises(ValidationError, match="demonstration index"):
        teach_one("drill", MAX_DEMOS)
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize(("extra", "match"), [
    (["--demos", "1000000000"], r"--demos must be an integer in \[1, 50\]"),
    (["--demos", "0"], "--demos"),
    (["--demos", "-3"], "--demos"),
    (["--demos", "3", "--seed", "-1"], "--seed"),
    (["--demos", "3", "--execution", "careful"], "execution must be one of"),
])
def test_sim_teach_demos_is_refused_before_teaching(
    tmp_path: Path, extra: list[str], match: str
) -> None:
    import re

    code, _, err = run_cli(["sim", "teach", "--tool", "drill", "-o", str(tmp_path / "d"),
                            *extra])
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and re.search(match, lines[0]), err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("output", ["afile", "afile/d", "x" * 300, "d.parquet"])
def test_sim_teach_demos_refuses_outputs_that_are_no_folder(tmp_path: Path, output: str) -> None:
    (tmp_path / "afile").write_text("mine\n")
    code, _, err = run_cli(["sim", "teach", "--tool", "drill", "--demos", "2",
                            "-o", str(tmp_path / output)])
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and "-o" in lines[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]
    assert (tmp_path / "afile").read_text() == "mine\n"
