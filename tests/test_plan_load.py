"""Plan files are checked field by field (issue 11): steps of the wrong type, a missing key,
an action point that is not a pose, columns that are not numbers -> FileFormatError."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tooluse.cli import main
from tooluse.errors import FileFormatError, ToolUseError
from tooluse.model import ToolUseModel
from tooluse.plan import Plan, PlanStep
from tooluse.synthetic import synthetic_demo


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = synthetic_demo("drill").demo
    path = tmp_path_factory.mktemp("plans") / "plan.parquet"
    ToolUseModel.learn(d).plan(d.action_point(), dt=0.05).to_parquet(path)
    return path


def _rewrite(src: Path, dst: Path, header_edit: Any = None,
             column: tuple[str, pa.Array] | None = None) -> Path:
    table = pq.read_table(src)
    header = json.loads(table.schema.metadata[b"tooluse"])
    if header_edit is not None:
        header_edit(header)
    if column is not None:
        name, values = column
        table = table.set_column(table.column_names.index(name), name, values)
    table = table.replace_schema_metadata({b"tooluse": json.dumps(header)})
    pq.write_table(table, dst)
    return dst


def _edit(key: str, value: Any) -> Any:
    def edit(h: dict[str, Any]) -> None:
        node, *rest = key.split(".")
        if not rest:
            h[node] = value
            return
        target = h[node]
        for k in rest[:-1]:
            target = target[int(k)] if k.isdigit() else target[k]
        last = rest[-1]
        if value is KeyError:
            del target[int(last) if last.isdigit() else last]
        else:
            target[int(last) if last.isdigit() else last] = value
    return edit


@pytest.mark.parametrize(
    ("key", "value", "named"),
    [
        ("steps", "mp0", "steps"),
        ("steps", {"arm": "left"}, "steps"),
        ("steps.0", 5, "steps[0]"),
        ("steps.1.arm", KeyError, "steps[1].arm is missing"),
        ("steps.1.t_end", "soon", "steps[1].t_end"),
        ("steps.1.t_start", float("nan"), "steps[1].t_start"),
        ("steps.2.gripper_command", 7, "steps[2].gripper_command"),
        ("steps.2.kind", "dance", "steps[2].kind"),
        ("steps.0.extra", 1, "unknown keys"),
        ("action_point", [0.7, 0.0, 0.0], "action_point"),
        ("action_point", "here", "action_point"),
        ("action_point.position", [0.7, 0.0], "action_point.position"),
        ("action_point.quaternion_xyzw", [0, 0, 0, 0], "action_point.quaternion_xyzw"),
        ("tool", 3, "tool"),
        ("tool_arm", ["left"], "tool_arm"),
        ("metadata", [1, 2], "metadata"),
        ("method", None, "method"),
    ],
)
def test_a_bad_header_field_is_named(
    plan_file: Path, tmp_path: Path, key: str, value: Any, named: str
) -> None:
    bad = _rewrite(plan_file, tmp_path / "bad.parquet", _edit(key, value))
    with pytest.raises(FileFormatError) as exc:
        Plan.from_parquet(bad)
    assert named in str(exc.value) and str(bad) in str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "values",
    [pa.array(["a"] * 1), pa.array([[1.0]] * 1), pa.array([{"x": 1.0}] * 1)],
    ids=["strings", "lists", "structs"],
)
def test_a_column_of_the_wrong_type_is_named(
    plan_file: Path, tmp_path: Path, values: pa.Array
) -> None:
    n = pq.read_metadata(plan_file).num_rows
    column = pa.concat_arrays([values] * n)
    bad = _rewrite(plan_file, tmp_path / "bad.parquet", column=("left_x", column))
    with pytest.raises(FileFormatError, match="left_x"):
        Plan.from_parquet(bad)


def test_a_nan_column_is_refused(plan_file: Path, tmp_path: Path) -> None:
    n = pq.read_metadata(plan_file).num_rows
    values = np.zeros(n)
    values[3] = np.nan
    bad = _rewrite(plan_file, tmp_path / "bad.parquet", column=("right_qw", pa.array(values)))
    with pytest.raises(ToolUseError, match="right"):
        Plan.from_parquet(bad)


def test_a_valid_plan_reads_back_the_same(plan_file: Path) -> None:
    p = Plan.from_parquet(plan_file)
    assert [PlanStep.from_dict(s.to_dict()) for s in p.steps] == list(p.steps)


def test_plan_step_from_dict_checks_types() -> None:
    with pytest.raises(FileFormatError, match=r"step\.t_start"):
        PlanStep.from_dict({"arm": "left", "kind": "motion", "label": "mp0", "t_start": "x",
                            "t_end": 1.0, "gripper_command": 1.0})


def test_inspect_on_a_bad_plan_is_exit_2(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for i, edit in enumerate((_edit("steps", 3), _edit("steps.0.label", KeyError),
                              _edit("action_point", "nowhere"))):
        bad = _rewrite(plan_file, tmp_path / f"bad{i}.parquet", edit)
        with pytest.raises(SystemExit) as exc:
            main(["inspect", str(bad)])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and len(err.strip().splitlines()) == 1, err


def test_deep_or_huge_header_json_is_a_file_format_error(plan_file: Path, tmp_path: Path) -> None:
    table = pq.read_table(plan_file)
    for i, raw in enumerate(("[" * 100_000 + "]" * 100_000, '{"kind": ' + "7" * 5000 + "}")):
        bad = tmp_path / f"deep{i}.parquet"
        pq.write_table(table.replace_schema_metadata({b"tooluse": raw}), bad)
        with pytest.raises(FileFormatError, match="corrupt tooluse metadata"):
            Plan.from_parquet(bad)


def test_the_constructor_checks_types(plan_file: Path) -> None:
    from dataclasses import replace

    from tooluse.errors import ValidationError

    p = Plan.from_parquet(plan_file)
    for kwargs in ({"steps": "abc"}, {"steps": 5}, {"steps": [1, 2]}, {"arms": "left"},
                   {"arms": {"left": p.arms["left"], "right": 3}}, {"action_point": (1, 2, 3)},
                   {"method": None}, {"metadata": [1]}):
        with pytest.raises(ValidationError):
            replace(p, **kwargs)
