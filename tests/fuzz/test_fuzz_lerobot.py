"""Fuzz the LeRobot dataset reader (issue 26): ``meta/info.json`` and ``meta/tooluse.json``
mutated field by field, the ``meta/episodes`` and data Parquet files cut, bit-flipped or
given columns of other types and widths, mapping tables mutated key by key (and as TOML
files), and the arguments of the library functions; through ``read_episode`` and
``tooluse import-dataset``. A read either gives a Demonstration with no NaN in it or a
ToolUseError with one line (exit 2 and one line from the CLI), and leaves the dataset as
it was."""

from __future__ import annotations

import copy
import datetime
import json
import math
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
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
    run_cli,
    snapshot,
    weird_ints,
)
from fuzz_json import _apply, _paths, field_values
from hypothesis import given
from hypothesis import strategies as st

INFO = "meta/info.json"
META = "meta/tooluse.json"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"
DATA = "data/chunk-000/file-000.parquet"

#: A mapping of the exported dataset's features by name (the pose state).
MAPPING: dict[str, Any] = {
    "tool": "tacker",
    "tool_arm": "right",
    "quaternion": "xyzw",
    "left": {
        "pose": {"feature": "observation.ee_pose",
                 "columns": [f"left_{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]},
        "gripper": {"feature": "observation.state", "columns": ["left_gripper"]},
        "gripper_command": {"feature": "action", "columns": ["left_gripper"]},
        "activation": {"feature": "observation.activation", "columns": ["left"]},
    },
    "right": {
        "pose": {"feature": "observation.ee_pose", "columns": [7, 8, 9, 10, 11, 12, 13]},
        "gripper": {"feature": "observation.state", "columns": [15]},
        "activation": {"feature": "observation.activation", "columns": [1]},
    },
    "action_point": {"feature": "observation.action_point"},
    "gripper": {"scale": 1.0, "offset": 0.0},
    "activation": {"rule": "feature", "moving_speed": 0.01},
    "metadata": {"release_clearance": 0.04},
}


def _json_safe(value: Any) -> bool:
    """Values ``json`` writes and reads back (huge integers and very deep nesting are the
    JSON parser's own cases, fuzzed with the parsers)."""
    try:
        text = json.dumps(value, default=lambda o: o.decode("latin-1"))
        json.loads(text)
    except (ValueError, RecursionError, TypeError):
        return False
    return True


json_values = st.one_of(
    field_values,
    st.sampled_from([0, 1, 2, -1, 20, 1e12, "v3.0", "v2.1", "/etc/passwd", "../x",
                     "data/{episode_index}.parquet", "{chunk_index!r}", "{chunk_index:>99}",
                     "{chunk_index:03d}/{file_index:03d}.parquet", "pose", "joints",
                     "lerobot-dataset", [14], [0], ["x"], {"dtype": "float64"}]),
).filter(_json_safe)


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One exported dataset (a synthetic tacker demonstration at 20 Hz, pose state)."""
    from tooluse.io.lerobot import export_dataset
    from tooluse.synthetic import synthetic_demo

    root = tmp_path_factory.mktemp("fuzz-lerobot")
    synthetic_demo("tacker", rate=20.0).demo.to_parquet(root / "demo.parquet")
    return export_dataset([root / "demo.parquet"], root / "ds", dtype="float64")


@contextmanager
def _copy(written: Path, *, foreign: bool = False) -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(shutil.copytree(written, Path(tmp) / "ds"))
        if foreign:
            (ds / META).unlink()
        yield ds


def _read(ds: Path, mapping: Any = None) -> None:
    from tooluse.io.lerobot import dataset_summary, read_episode

    demo, err = library_call(lambda: read_episode(ds, 0, mapping))
    if err is None:
        assert_finite("demo", demo)
        _, err = library_call(lambda: dataset_summary(ds))
        assert err is None, err  # what read_episode took, the summary takes


# ---------------------------------------------------------------------- JSON metadata
@st.composite
def mutated_doc(draw: Any, doc: Any) -> Any:
    paths = _paths(doc)
    for _ in range(draw(st.integers(1, 3))):
        doc = _apply(doc, draw(st.sampled_from(paths)),
                     draw(st.sampled_from(["set", "set", "set", "delete", "extra"])),
                     draw(json_values))
    return doc


@fuzz_settings(100)
@given(data=st.data())
def test_info_json(written: Path, data: Any) -> None:
    count("lerobot info.json")
    doc = json.loads((written / INFO).read_text())
    mutated = data.draw(mutated_doc(doc))
    with _copy(written) as ds:
        (ds / INFO).write_text(json.dumps(mutated, default=lambda o: o.decode("latin-1")))
        _read(ds)


@fuzz_settings(60)
@given(data=st.data())
def test_tooluse_json(written: Path, data: Any) -> None:
    count("lerobot tooluse.json")
    doc = json.loads((written / META).read_text())
    mutated = data.draw(mutated_doc(doc))
    with _copy(written) as ds:
        (ds / META).write_text(json.dumps(mutated, default=lambda o: o.decode("latin-1")))
        _read(ds)


# ---------------------------------------------------------------------- Parquet bytes
@st.composite
def damaged_bytes(draw: Any, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["flip", "flip", "cut", "zero", "junk", "append"]))
    if kind == "cut":
        return data[: draw(st.integers(0, len(data) - 1))]
    if kind == "junk":
        return draw(st.binary(max_size=64))
    if kind == "append":
        return data + draw(st.binary(min_size=1, max_size=64))
    out = bytearray(data)
    if kind == "zero":
        start = draw(st.integers(0, len(out) - 1))
        end = min(len(out), start + draw(st.integers(1, 256)))
        out[start:end] = bytes(end - start)
        return bytes(out)
    for _ in range(draw(st.integers(1, 8))):
        i = draw(st.integers(0, len(out) - 1))
        out[i] ^= 1 << draw(st.integers(0, 7))
    return bytes(out)


@fuzz_settings(80)
@given(data=st.data(), which=st.sampled_from([EPISODES, DATA]))
def test_parquet_bytes(written: Path, data: Any, which: str) -> None:
    count("lerobot parquet bytes")
    damaged = data.draw(damaged_bytes((written / which).read_bytes()))
    with _copy(written) as ds:
        (ds / which).write_bytes(damaged)
        _read(ds)


# ---------------------------------------------------------------------- Parquet columns
def _column_variant(draw: Any, column: Any) -> Any:
    """``column`` with values of another type, width or finiteness."""
    n = len(column)
    typ = column.type
    width = typ.list_size if pa.types.is_fixed_size_list(typ) else 1
    rows = column.to_pylist()
    kind = draw(st.sampled_from(["nan", "inf", "huge", "null-row", "null-value", "strings",
                                 "width", "ragged", "nested", "scalar", "bool", "int",
                                 "negative", "repeat", "struct", "big-int"]))
    k = draw(st.integers(0, n - 1))
    if kind in ("nan", "inf", "huge", "null-value"):
        value = {"nan": math.nan, "inf": -math.inf, "huge": 1e300, "null-value": None}[kind]
        if width > 1 or isinstance(rows[k], list):
            rows[k] = list(rows[k])
            rows[k][draw(st.integers(0, len(rows[k]) - 1))] = value
        elif pa.types.is_string(typ):
            rows[k] = None
        else:
            rows[k] = value
        return pa.array(rows)
    if kind == "null-row":
        rows[k] = None
        return pa.array(rows, type=typ)
    if kind == "strings":
        return pa.array([str(r) for r in rows])
    if kind == "width":
        w = draw(st.sampled_from([0, 1, max(width - 1, 0), width + 1, 100]))
        return pa.array([[0.5] * w] * n, type=pa.list_(pa.float64()))
    if kind == "ragged":
        return pa.array([[0.1] * (width + (i % 2)) for i in range(n)])
    if kind == "nested":
        return pa.array([[[0.1]] * width] * n)
    if kind == "scalar":
        return pa.array(np.full(n, 0.5))
    if kind == "bool":
        return pa.array([bool(i % 2) for i in range(n)])
    if kind == "int":
        return pa.array(np.arange(n, dtype=np.int64) * draw(st.sampled_from([0, 1, -1, 7])))
    if kind == "negative":
        return pa.array(-np.arange(n, dtype=np.int64))
    if kind == "repeat":
        return pa.array(np.zeros(n, dtype=np.int64))
    if kind == "big-int":
        return pa.array(np.full(n, 2**63 - 1, dtype=np.int64))
    return pa.array([{"v": 1.0}] * n)


@st.composite
def mutated_table(draw: Any, table: Any) -> Any:
    kind = draw(st.sampled_from(["column", "column", "column", "drop", "rows", "double"]))
    if kind == "drop":
        return table.drop_columns([draw(st.sampled_from(table.column_names))])
    if kind == "rows":
        start = draw(st.integers(0, table.num_rows - 1))
        return table.slice(start, draw(st.integers(0, table.num_rows - start)))
    if kind == "double":
        return pa.concat_tables([table, table])
    name = draw(st.sampled_from(table.column_names))
    new = _column_variant(draw, table.column(name))
    return table.set_column(table.column_names.index(name), name, new)


@fuzz_settings(100)
@given(data=st.data(), which=st.sampled_from([EPISODES, DATA, DATA]),
       foreign=mostly(st.just(False), st.just(True), 0.6))
def test_parquet_columns(written: Path, data: Any, which: str, foreign: bool) -> None:
    count("lerobot parquet columns")
    from tooluse.io.lerobot import DatasetMapping

    table = pq.read_table(written / which)
    if which == EPISODES:  # the columns the reader uses, and a few others
        table = table.select([c for c in table.column_names if not c.startswith("stats/")])
    mutated = data.draw(mutated_table(table))
    with _copy(written, foreign=foreign) as ds:
        pq.write_table(mutated, ds / which)
        _read(ds, DatasetMapping.from_dict(MAPPING) if foreign else None)


# ---------------------------------------------------------------------- mappings
mapping_values = st.one_of(
    junk,
    st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e300, True, "", "fk", "moving", "wxyz",
                     "observation.state", "left_x", [0, 1, 2, 3, 4, 5, 6], [True], [-1],
                     [0.7, 0, 0, 0, 0, 0, 0], [0.7, 0, 0, 0, 0, 0, 1], {"feature": "action"},
                     datetime.date(2026, 1, 1), datetime.time(1, 2)]),
    weird_ints,
)


@st.composite
def mutated_mapping(draw: Any) -> dict[str, Any]:
    doc: Any = copy.deepcopy(MAPPING)
    paths = _paths(doc)
    for _ in range(draw(st.integers(1, 3))):
        doc = _apply(doc, draw(st.sampled_from(paths)),
                     draw(st.sampled_from(["set", "set", "delete", "extra"])),
                     draw(mapping_values))
    return doc


@fuzz_settings(120)
@given(data=st.data(), read=mostly(st.just(True), st.just(False), 0.5))
def test_mapping_tables(written: Path, data: Any, read: bool) -> None:
    count("lerobot mapping table")
    from tooluse.io.lerobot import DatasetMapping

    doc = data.draw(mutated_mapping())
    mapping, err = library_call(lambda: DatasetMapping.from_dict(doc))
    if err is None and read:
        assert_finite("mapping", mapping)
        with _copy(written, foreign=True) as ds:
            _read(ds, mapping)


def _toml(value: Any) -> str:
    """A TOML literal of ``value`` (the few types the mutations use)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, datetime.date | datetime.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + " }"
    return json.dumps(str(value))


def _toml_doc(doc: dict[str, Any]) -> str:
    top = [f"{json.dumps(k)} = {_toml(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    tables = [f"[{json.dumps(k)}]\n" + "\n".join(f"{json.dumps(kk)} = {_toml(vv)}"
                                                for kk, vv in v.items())
              for k, v in doc.items() if isinstance(v, dict)]
    return "\n".join(top) + "\n" + "\n".join(tables) + "\n"


toml_values = st.one_of(
    st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e300, True, "", "fk", "moving", "wxyz",
                     "x" * 300, "observation.state", [0, 1, 2, 3, 4, 5, 6], [True], [-1],
                     [0.7, 0, 0, 0, 0, 0, 0], {"feature": "action"}, {"pose": [1, 2]},
                     datetime.date(2026, 1, 1), datetime.time(1, 2), [], {}]),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
)


@fuzz_settings(40)
@given(data=st.data(), episode=mostly(st.just("0"), st.sampled_from(
    ["-1", "1", "x", "1e3", "9" * 25, "", "0.5"])))
def test_import_dataset_with_a_mapping_file(written: Path, data: Any, episode: str) -> None:
    count("lerobot import-dataset --mapping")
    doc: Any = copy.deepcopy(MAPPING)
    paths = [p for p in _paths(doc) if p]
    for _ in range(data.draw(st.integers(1, 2))):
        doc = _apply(doc, data.draw(st.sampled_from(paths)),
                     data.draw(st.sampled_from(["set", "set", "delete", "extra"])),
                     data.draw(toml_values))
    with _copy(written, foreign=True) as ds:
        mfile = ds.parent / "map.toml"
        mfile.write_text(_toml_doc(doc), encoding="utf-8", errors="surrogatepass")
        before = snapshot(ds.parent)
        out = ds.parent / "back.parquet"
        argv = ["import-dataset", str(ds), "-o", str(out), "--episode", episode,
                "--mapping", str(mfile)]
        code, _, err = run_cli(argv)
        assert_cli_contract(argv, code, err)
        if code != 0:
            assert_unchanged(before, snapshot(ds.parent))
            assert not out.exists()


# ---------------------------------------------------------------------- the command
@fuzz_settings(40)
@given(data=st.data(), part=st.sampled_from(["info", "meta", "bytes", "columns"]))
def test_import_dataset_of_a_damaged_dataset(written: Path, data: Any, part: str) -> None:
    count("lerobot import-dataset")
    with _copy(written) as ds:
        if part in ("info", "meta"):
            path = ds / (INFO if part == "info" else META)
            mutated = data.draw(mutated_doc(json.loads(path.read_text())))
            path.write_text(json.dumps(mutated, default=lambda o: o.decode("latin-1")))
        elif part == "bytes":
            which = ds / data.draw(st.sampled_from([EPISODES, DATA]))
            which.write_bytes(data.draw(damaged_bytes(which.read_bytes())))
        else:
            which = ds / data.draw(st.sampled_from([EPISODES, DATA]))
            pq.write_table(data.draw(mutated_table(pq.read_table(which))), which)
        before = snapshot(ds)
        out = ds.parent / "back.parquet"
        argv = ["import-dataset", str(ds), "-o", str(out)]
        code, _, err = run_cli(argv)
        assert_cli_contract(argv, code, err)
        assert_unchanged(before, snapshot(ds))
        if code != 0:
            assert not out.exists()


# ---------------------------------------------------------------------- arguments
@fuzz_settings(60)
@given(root=mostly(st.just("ds"), junk, 0.5), episode=mostly(st.just(0), junk, 0.5),
       mapping=mostly(st.just(None), junk, 0.7),
       fn=st.sampled_from(["read_episode", "dataset_info", "dataset_summary", "from_file"]))
def test_library_arguments(written: Path, root: Any, episode: Any, mapping: Any,
                           fn: str) -> None:
    count("lerobot arguments")
    from tooluse.io import lerobot

    with _copy(written) as ds:
        r = ds if root == "ds" else root
        calls = {
            "read_episode": lambda: lerobot.read_episode(r, episode, mapping),
            "dataset_info": lambda: lerobot.dataset_info(r),
            "dataset_summary": lambda: lerobot.dataset_summary(r),
            "from_file": lambda: lerobot.DatasetMapping.from_file(r),
        }
        out, err = library_call(calls[fn])
        if err is None and fn == "read_episode":
            assert_finite("demo", out)
