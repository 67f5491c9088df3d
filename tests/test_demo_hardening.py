"""Demonstration files with columns or headers of the wrong type (issue 11): each is a
FileFormatError naming the column and the type found; timestamp columns are read by type."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tooluse.cli import main
from tooluse.demo import Demonstration, load_demonstration
from tooluse.errors import FileFormatError, ToolUseError
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo


@pytest.fixture(scope="module")
def demo() -> Demonstration:
    return synthetic_demo("drill").demo


@pytest.fixture(scope="module")
def demo_file(demo: Demonstration, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demo.parquet"
    demo.to_parquet(path)
    return path


def _rewrite(src: Path, dst: Path, *, column: tuple[str, Any] | None = None,
             header: dict[str, Any] | None = None) -> Path:
    table = pq.read_table(src)
    meta = json.loads(table.schema.metadata[b"tooluse"])
    if header:
        meta.update(header)
    if column is not None:
        name, values = column
        table = table.set_column(table.column_names.index(name), name, values)
    pq.write_table(table.replace_schema_metadata({b"tooluse": json.dumps(meta)}), dst)
    return dst


@pytest.mark.parametrize(
    ("name", "make", "found"),
    [
        ("left_active", lambda n: pa.array(["yes"] * n), "strings"),
        ("right_active", lambda n: pa.array([[1.0]] * n), "lists"),
        ("left_x", lambda n: pa.array([{"a": 1.0}] * n), "structs"),
        ("right_gripper", lambda n: pa.array(["0.5"] * n), "strings"),
        ("action_qw", lambda n: pa.array([True] * n), "booleans"),
        ("time", lambda n: pa.array(["t"] * n), "strings"),
    ],
)
def test_a_column_of_the_wrong_type_is_named(
    demo_file: Path, tmp_path: Path, name: str, make: Any, found: str
) -> None:
    n = pq.read_metadata(demo_file).num_rows
    bad = _rewrite(demo_file, tmp_path / "bad.parquet", column=(name, make(n)))
    with pytest.raises(FileFormatError) as exc:
        Demonstration.from_parquet(bad)
    message = str(exc.value)
    assert name in message and found in message and str(bad) in message, message


@pytest.mark.parametrize(
    ("header", "named"),
    [({"units": "SI"}, "units"), ({"units": ["m"]}, "units"), ({"metadata": "x"}, "metadata"),
     ({"metadata": [1]}, "metadata"), ({"tool": 5}, "tool"), ({"tool_arm": None}, "tool_arm"),
     ({"source": {"a": 1}}, "source")],
)
def test_a_header_field_of_the_wrong_type_is_named(
    demo_file: Path, tmp_path: Path, header: dict[str, Any], named: str
) -> None:
    bad = _rewrite(demo_file, tmp_path / "bad.parquet", header=header)
    with pytest.raises(FileFormatError, match=f"'{named}'"):
        Demonstration.from_parquet(bad)


@pytest.mark.parametrize("unit", ["ms", "us", "ns"])
def test_a_timestamp_time_column_is_read_as_seconds(
    demo: Demonstration, demo_file: Path, tmp_path: Path, unit: str
) -> None:
    start = np.datetime64("2026-03-01T10:00:00", "ns")
    scale = {"ms": 10**3, "us": 10**6, "ns": 10**9}[unit]
    ticks = np.round(demo.times * scale).astype(np.int64)
    stamps = pa.array(start.astype(f"datetime64[{unit}]") + ticks.astype(f"timedelta64[{unit}]"))
    bad = _rewrite(demo_file, tmp_path / "ts.parquet", column=("time", stamps))
    d = Demonstration.from_parquet(bad)
    np.testing.assert_allclose(d.times, ticks / scale, atol=0, rtol=0)
    assert d.duration == pytest.approx(demo.duration, abs=1.0 / scale)
    # learn and plan stay bounded: the durations are seconds, not nanoseconds
    plan = ToolUseModel.learn(d).plan(d.action_point())
    assert plan.duration == pytest.approx(
        ToolUseModel.learn(demo).plan(demo.action_point()).duration, rel=1e-3)


def test_a_duration_time_column_is_read_as_seconds(
    demo: Demonstration, demo_file: Path, tmp_path: Path
) -> None:
    ticks = np.round(demo.times * 1e6).astype(np.int64)
    bad = _rewrite(demo_file, tmp_path / "dur.parquet",
                   column=("time", pa.array(ticks.astype("timedelta64[us]"))))
    np.testing.assert_array_equal(Demonstration.from_parquet(bad).times, ticks / 1e6)


@pytest.mark.parametrize(
    ("text", "needle"),
    [("", "is empty"), ("\n\n", "is empty"), ("time,left_x\n", "no samples"),
     ("time,left_x\n0,1\n1,abc\n", "'left_x' holds 'abc'"), ("time,left_x\n0,1\n1,\n", "empty"),
     ("time,left_x\n0,1\n1,2,3\n", "line 3 has 3 values"), ("time,time\n0,1\n", "repeated"),
     ("time,left_x\n0,1\n", "'left_y' is missing")],
)
def test_a_bad_csv_is_a_file_format_error(tmp_path: Path, text: str, needle: str) -> None:
    f = tmp_path / "demo.csv"
    f.write_text(text)
    with pytest.raises(FileFormatError, match=needle):
        Demonstration.from_csv(f, tool="drill", tool_arm="right")


def test_csv_strings_in_the_activation_column(demo: Demonstration, tmp_path: Path) -> None:
    f = tmp_path / "demo.csv"
    demo.to_csv(f)
    lines = f.read_text().splitlines()
    col = lines[0].split(",").index("left_active")
    row = lines[5].split(",")
    row[col] = "on"
    lines[5] = ",".join(row)
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match="column 'left_active' holds 'on'"):
        Demonstration.from_csv(f, tool="drill", tool_arm="right")


def test_csv_round_trip_is_unchanged(demo: Demonstration, tmp_path: Path) -> None:
    f = tmp_path / "demo.csv"
    demo.to_csv(f)
    back = load_demonstration(f, tool="drill", tool_arm="right")
    np.testing.assert_array_equal(back.times, demo.times)
    for arm in ("left", "right"):
        np.testing.assert_array_equal(back.arms[arm].positions, demo.arms[arm].positions)
        np.testing.assert_array_equal(back.arms[arm].activation, demo.arms[arm].activation)


def test_from_columns_checks_its_inputs(demo: Demonstration) -> None:
    cols = demo.to_columns()
    with pytest.raises(FileFormatError, match="mapping"):
        Demonstration.from_columns([1, 2], tool="drill", tool_arm="right")  # type: ignore[arg-type]
    ragged = {**cols, "left_y": [[1.0], [2.0, 3.0]]}
    with pytest.raises(FileFormatError, match="left_y"):
        Demonstration.from_columns(ragged, tool="drill", tool_arm="right")
    short = {**cols, "right_z": cols["right_z"][:-1]}
    with pytest.raises(FileFormatError, match="'right_z' has"):
        Demonstration.from_columns(short, tool="drill", tool_arm="right")
    with pytest.raises(ToolUseError, match="metadata"):
        Demonstration.from_columns(cols, tool="drill", tool_arm="right",
                                   metadata="x")  # type: ignore[arg-type]


def test_learn_and_inspect_on_a_bad_demo_are_exit_2(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    n = pq.read_metadata(demo_file).num_rows
    bad = _rewrite(demo_file, tmp_path / "bad.parquet",
                   column=("left_active", pa.array(["x"] * n)))
    for args in (["inspect", str(bad)], ["learn", str(bad), "-o", str(tmp_path / "m.json")],
                 ["plot-demo", str(bad), "-o", str(tmp_path / "d.png")]):
        with pytest.raises(SystemExit) as exc:
            main(args)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "left_active" in err, err
        assert len(err.strip().splitlines()) == 1
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(SystemExit) as exc:
        main(["learn", str(empty), "--tool", "drill", "--tool-arm", "right", "-o",
              str(tmp_path / "m.json")])
    assert exc.value.code == 2


def test_the_constructor_checks_types(demo: Demonstration) -> None:
    from dataclasses import replace

    from tooluse.errors import DemonstrationError

    rec = demo.arms["left"]
    bad_arms: list[Any] = [
        "left", {"left": rec, "right": "x"},
        {"left": replace(rec, activation=np.array(["on"] * demo.n_samples)), "right": rec},
        {"left": replace(rec, positions=[[0.1, 0.2]] * 3), "right": rec},
        {"left": replace(rec, gripper="open"), "right": rec},
    ]
    for arms in bad_arms:
        with pytest.raises(DemonstrationError):
            replace(demo, arms=arms)
    for kwargs in ({"metadata": "x"}, {"source": 5}, {"joint_names": "ab"},
                   {"times": ["a"] * demo.n_samples}):
        with pytest.raises(DemonstrationError):
            replace(demo, **kwargs)


@pytest.mark.parametrize("path", [5, None, ["demo.parquet"]])
def test_a_path_of_the_wrong_type_is_a_validation_error(path: object) -> None:
    from tooluse.errors import ValidationError
    from tooluse.io.rosbag import read_bag
    from tooluse.plan import Plan

    for read in (Demonstration.from_parquet, load_demonstration, Plan.from_parquet,
                 ToolUseModel.load, lambda p: read_bag(p, tool="drill", tool_arm="right")):
        with pytest.raises(ValidationError, match="must be a path"):
            read(path)  # type: ignore[arg-type]


def test_a_parquet_error_is_one_line(demo_file: Path, tmp_path: Path) -> None:
    table = pq.read_table(demo_file)
    bad = tmp_path / "dup.parquet"
    dup = table.append_column("left_x", table.column("left_x"))
    pq.write_table(dup.replace_schema_metadata(table.schema.metadata), bad)
    with pytest.raises(FileFormatError) as exc:
        Demonstration.from_parquet(bad)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("name", ["x" * 300, "a\0b"])
def test_an_impossible_input_path_is_a_file_format_error(
    tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from tooluse.plan import Plan

    path = str(tmp_path / name)
    for read in (Demonstration.from_parquet, Plan.from_parquet, ToolUseModel.load):
        with pytest.raises(FileFormatError, match="does not exist"):
            read(path)
    with pytest.raises(SystemExit) as exc:
        main(["inspect", path])
    assert exc.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("joint_names", [0.0, None, 5, {"a": 1}, b"left_s0"])
def test_joint_names_that_are_not_a_sequence_of_strings_are_named(
    demo: Demonstration, joint_names: Any
) -> None:
    """Fuzz finding F4: a non-iterable joint_names was a TypeError inside the constructor."""
    import dataclasses

    from tooluse.errors import DemonstrationError

    with pytest.raises(DemonstrationError, match="joint_names must be a sequence of strings"):
        dataclasses.replace(demo, joint_names=joint_names)


def test_a_folder_given_as_a_demonstration_is_named_a_folder(tmp_path: Path) -> None:
    """`tooluse learn ds` (a LeRobot dataset folder) said the file 'does not exist'."""
    for read in (Demonstration.from_parquet, load_demonstration,
                 lambda p: Demonstration.from_csv(p, tool="drill", tool_arm="right")):
        with pytest.raises(FileFormatError, match="is a folder"):
            read(tmp_path)
