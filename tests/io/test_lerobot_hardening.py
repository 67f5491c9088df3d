"""The LeRobot reader does not trust a dataset's metadata (issue 26): every defect of
``meta/info.json``, ``meta/tooluse.json``, ``meta/episodes`` and the data files, every
mapping value of the wrong type and every argument of the wrong type is a one-line
FileFormatError or ValidationError naming the file, the key and the value, and
``tooluse import-dataset`` ends with exit code 2 and one line."""

from __future__ import annotations

import datetime
import json
import math
import shutil
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from test_lerobot import MAPPING

from tooluse.cli import main
from tooluse.errors import FileFormatError, ToolUseError, ValidationError
from tooluse.io.lerobot import (
    DatasetMapping,
    dataset_info,
    dataset_summary,
    export_dataset,
    read_episode,
)
from tooluse.synthetic import synthetic_demo

INFO = "meta/info.json"
META = "meta/tooluse.json"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"
DATA = "data/chunk-000/file-000.parquet"


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small dataset (one synthetic tacker demonstration, pose state, 20 Hz) written by
    the exporter; each test corrupts a copy of it."""
    root = tmp_path_factory.mktemp("lerobot")
    synthetic_demo("tacker", rate=20.0).demo.to_parquet(root / "demo.parquet")
    return export_dataset([root / "demo.parquet"], root / "ds", dtype="float64")


@pytest.fixture
def ds(written: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(written, tmp_path / "ds"))


NULL = object()  #: an edit that returns it makes the file JSON ``null``


def _edit_json(path: Path, edit: Callable[[Any], Any]) -> None:
    """Apply ``edit`` to the decoded file: it changes the document in place (returns
    None) or returns the new document."""
    doc = json.loads(path.read_text())
    new = edit(doc)
    path.write_text(json.dumps(None if new is NULL else doc if new is None else new))


def _edit_table(path: Path, edit: Callable[[Any], Any]) -> None:
    pq.write_table(edit(pq.read_table(path)), path)


def _set_column(name: str, make: Callable[[int], Any]) -> Callable[[Any], Any]:
    def edit(t: Any) -> Any:
        return t.set_column(t.column_names.index(name), name, make(t.num_rows))
    return edit


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text.strip() and "\n" not in text, text
    return text


def _refused(fn: Callable[[], Any], kind: type[ToolUseError], *named: str) -> str:
    with pytest.raises(kind) as exc:
        fn()
    text = _one_line(exc.value)
    for part in named:
        assert part in text, (part, text)
    return text


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    code = exc.value.code
    return (code if isinstance(code, int) else 1), err


def _cli_refuses(ds: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                 *extra: str) -> str:
    out = tmp_path / "back.parquet"
    code, err = _cli(["import-dataset", str(ds), "-o", str(out), *extra], capsys)
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert not out.exists()
    return lines[0]


# ---------------------------------------------------------------------- meta/info.json
def _info_set(key: str, value: Any) -> Callable[[Any], Any]:
    def edit(doc: Any) -> None:
        doc[key] = value
    return edit


def _info_del(key: str) -> Callable[[Any], Any]:
    def edit(doc: Any) -> None:
        del doc[key]
    return edit


def _feature_set(feature: str, key: str, value: Any) -> Callable[[Any], Any]:
    def edit(doc: Any) -> None:
        doc["features"][feature][key] = value
    return edit


INFO_CASES: list[tuple[str, Callable[[Any], Any], tuple[str, ...]]] = [
    ("a list", lambda d: [d], ("must hold a JSON object", "list")),
    ("a string", lambda d: "v3.0", ("must hold a JSON object", "str")),
    ("a number", lambda d: 3, ("must hold a JSON object", "int")),
    ("null", lambda d: NULL, ("must hold a JSON object",)),
    ("fps missing", _info_del("fps"), ("fps is missing",)),
    ("fps abc", _info_set("fps", "abc"), ("fps must be an integer", "'abc'")),
    ("fps 0", _info_set("fps", 0), ("fps must be an integer in [1, 10000]", "got 0")),
    ("fps negative", _info_set("fps", -30), ("fps", "-30")),
    ("fps inf", _info_set("fps", math.inf), ("fps", "inf")),
    ("fps bool", _info_set("fps", True), ("fps", "True")),
    ("fps huge", _info_set("fps", 10**12), ("fps", "1000000000000")),
    ("fps 400 digits", _info_set("fps", 10**400), ("fps", "401 digits")),
    ("fps fraction", _info_set("fps", 29.97), ("fps", "29.97")),
    ("total_episodes text", _info_set("total_episodes", "1"), ("total_episodes", "'1'")),
    ("total_episodes negative", _info_set("total_episodes", -1), ("total_episodes", "-1")),
    ("total_episodes float", _info_set("total_episodes", 1.0), ("total_episodes", "1.0")),
    ("total_episodes missing", _info_del("total_episodes"), ("total_episodes is missing",)),
    ("total_frames text", _info_set("total_frames", "many"), ("total_frames", "'many'")),
    ("codebase_version number", _info_set("codebase_version", 3.0),
     ("codebase_version must be a string", "3.0")),
    ("codebase_version missing", _info_del("codebase_version"), ("codebase_version",)),
    ("features a list", _info_set("features", []), ("features must be an object", "[]")),
    ("features missing", _info_del("features"), ("features is missing",)),
    ("a feature a string", _info_set("features", {"observation.state": "float32"}),
     ("features['observation.state'] must be an object", "'float32'")),
    ("names a number", _feature_set("observation.ee_pose", "names", 14),
     ("features['observation.ee_pose'].names must be a list", "14")),
    ("names of numbers", _feature_set("observation.ee_pose", "names", list(range(14))),
     ("features['observation.ee_pose'].names[0] must be a column name", "0")),
    ("shape a string", _feature_set("observation.ee_pose", "shape", "14"),
     ("features['observation.ee_pose'].shape must be a list", "'14'")),
    ("shape of strings", _feature_set("observation.ee_pose", "shape", ["14"]),
     ("shape[0]", "'14'")),
    ("shape negative", _feature_set("observation.ee_pose", "shape", [-14]), ("shape[0]",)),
    ("dtype a number", _feature_set("observation.ee_pose", "dtype", 32),
     ("features['observation.ee_pose'].dtype must be a string", "32")),
    ("dtype missing", lambda d: d["features"]["action"].pop("dtype") and None,
     ("features['action'].dtype is missing",)),
    ("data_path missing", _info_del("data_path"), ("data_path is missing",)),
    ("data_path a number", _info_set("data_path", 7), ("data_path must be a string", "7")),
    ("data_path an unknown field", _info_set("data_path", "data/{episode_index}.parquet"),
     ("data_path", "{episode_index}", "only {chunk_index} and {file_index}")),
    ("data_path a positional field", _info_set("data_path", "data/{}.parquet"),
     ("data_path", "has the field {}")),
    ("data_path an attribute", _info_set("data_path", "data/{chunk_index.real}.parquet"),
     ("data_path", "{chunk_index.real}")),
    ("data_path a conversion", _info_set("data_path", "data/{chunk_index!r}.parquet"),
     ("data_path", "'!r'", "only integer widths")),
    ("data_path a huge width", _info_set("data_path", "data/{chunk_index:>999999999}.p"),
     ("data_path", "'>999999999'")),
    ("data_path a nested spec", _info_set("data_path", "data/{chunk_index:{file_index}}.p"),
     ("data_path", "only integer widths")),
    ("data_path not a template", _info_set("data_path", "data/{chunk_index"),
     ("data_path is not a path template",)),
    ("data_path absolute", _info_set("data_path", "/etc/passwd"),
     ("data_path gives the path '/etc/passwd', outside the dataset folder",)),
    ("data_path up", _info_set("data_path", "../../../../etc/passwd"),
     ("data_path", "outside the dataset folder")),
    ("data_path up inside", _info_set("data_path", "data/../../x/{file_index}.parquet"),
     ("data_path", "outside the dataset folder")),
    ("data_path empty", _info_set("data_path", ""), ("data_path gives the path ''",)),
    ("video_path a number", _info_set("video_path", 1), ("video_path must be a string",)),
    ("video_path an unknown field", _info_set("video_path", "videos/{episode}.mp4"),
     ("video_path", "{episode}")),
    ("version 2.1", _info_set("codebase_version", "v2.1"), ("'v2.1'", "convert_dataset_v21")),
]


@pytest.mark.parametrize(("edit", "named"), [c[1:] for c in INFO_CASES],
                         ids=[c[0] for c in INFO_CASES])
def test_info_json_defects_are_named(ds: Path, edit: Callable[[Any], Any],
                                     named: tuple[str, ...]) -> None:
    _edit_json(ds / INFO, edit)
    for fn in (lambda: dataset_info(ds), lambda: dataset_summary(ds),
               lambda: read_episode(ds, 0)):
        text = _refused(fn, FileFormatError, *named)
        if "v2.1" not in text:
            assert str(ds / INFO) in text, text


def test_a_data_path_to_etc_passwd_is_never_opened(
    ds: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    opened: list[str] = []
    real = pq.ParquetFile

    def spy(path: Any, *args: Any, **kwargs: Any) -> Any:
        opened.append(str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(pq, "ParquetFile", spy)
    for template in ("/etc/passwd", "../../../../../../etc/passwd",
                     "/etc/{chunk_index}passwd"):
        _edit_json(ds / INFO, _info_set("data_path", template))
        _refused(lambda: read_episode(ds, 0), FileFormatError, "outside the dataset folder")
    assert not any("passwd" in p for p in opened), opened


def test_a_data_file_linked_out_of_the_dataset_is_refused(ds: Path, tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere.parquet"
    shutil.move(ds / DATA, outside)
    (ds / DATA).symlink_to(outside)
    _refused(lambda: read_episode(ds, 0), FileFormatError, str(ds / DATA),
             "outside the dataset folder")
    # a folder of the path linked out, too
    (ds / DATA).unlink()
    shutil.move(outside, ds / DATA)
    shutil.move(ds / "data", tmp_path / "data")
    (ds / "data").symlink_to(tmp_path / "data")
    _refused(lambda: read_episode(ds, 0), FileFormatError, "outside the dataset folder")


def test_an_episodes_file_linked_out_of_the_dataset_is_refused(ds: Path, tmp_path: Path) -> None:
    shutil.move(ds / EPISODES, tmp_path / "e.parquet")
    (ds / EPISODES).symlink_to(tmp_path / "e.parquet")
    _refused(lambda: read_episode(ds, 0), FileFormatError, "outside the dataset folder")


def test_links_inside_the_dataset_are_followed(ds: Path) -> None:
    (ds / "data/chunk-000/real.parquet").write_bytes((ds / DATA).read_bytes())
    (ds / DATA).unlink()
    (ds / DATA).symlink_to("real.parquet")
    assert read_episode(ds, 0).n_samples > 2


def test_a_whole_number_fps_written_as_a_float_is_read(ds: Path) -> None:
    _edit_json(ds / INFO, _info_set("fps", 20.0))
    assert dataset_info(ds)["fps"] == 20 and isinstance(dataset_info(ds)["fps"], int)
    np.testing.assert_allclose(np.diff(read_episode(ds, 0).times), 0.05)


def test_a_zero_padded_template_of_our_own_is_accepted(ds: Path) -> None:
    info = dataset_info(ds)
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    (ds / "data/c0-f0.parquet").write_bytes((ds / DATA).read_bytes())
    _edit_json(ds / INFO, _info_set("data_path", "data/c{chunk_index}-f{file_index:d}.parquet"))
    assert read_episode(ds, 0).n_samples > 2


# ---------------------------------------------------------------------- Parquet files
def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    for k in range(8, len(data) - 8, max(1, len(data) // 40)):
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))


BYTE_CASES: list[tuple[str, Callable[[Path], None]]] = [
    ("truncated", _truncate),
    ("bit-flipped", _flip),
    ("not Parquet", lambda p: p.write_text("episode_index,length\n0,10\n")),
    ("empty", lambda p: p.write_bytes(b"")),
    ("footer only", lambda p: p.write_bytes(b"PAR1" + b"\0" * 8 + b"PAR1")),
    ("a folder", lambda p: (p.unlink(), p.mkdir())),  # type: ignore[func-returns-value]
]


@pytest.mark.parametrize("which", [EPISODES, DATA])
@pytest.mark.parametrize("damage", [c[1] for c in BYTE_CASES], ids=[c[0] for c in BYTE_CASES])
def test_damaged_parquet_files_are_named(ds: Path, which: str,
                                         damage: Callable[[Path], None]) -> None:
    damage(ds / which)
    with pytest.raises(FileFormatError) as exc:
        read_episode(ds, 0)
    text = _one_line(exc.value)
    assert str(ds / which) in text or "meta/episodes" in text or "missing" in text, text


def _table_of_rows(t: Any, rows: list[int]) -> Any:
    return t.take(pa.array(rows))


EPISODE_CASES: list[tuple[str, Callable[[Any], Any], tuple[str, ...]]] = [
    ("no episode_index", lambda t: t.drop_columns(["episode_index"]),
     ("no column 'episode_index'",)),
    ("no length", lambda t: t.drop_columns(["length"]), ("no column 'length'",)),
    ("no data/chunk_index", lambda t: t.drop_columns(["data/chunk_index"]),
     ("no column 'data/chunk_index'",)),
    ("no data/file_index", lambda t: t.drop_columns(["data/file_index"]),
     ("no column 'data/file_index'",)),
    ("episode_index strings", _set_column("episode_index", lambda n: pa.array(["0"] * n)),
     ("column 'episode_index' must hold integers", "string")),
    ("length floats", _set_column("length", lambda n: pa.array([261.0] * n)),
     ("column 'length' must hold integers", "double")),
    ("length null", _set_column("length", lambda n: pa.nulls(n, pa.int64())),
     ("column 'length' is null at row 0",)),
    ("file_index strings", _set_column("data/file_index", lambda n: pa.array(["000"] * n)),
     ("column 'data/file_index' must hold integers",)),
    ("duplicated episode", lambda t: pa.concat_tables([t, t]),
     ("lists episode_index 0 more than once",)),
    ("length wrong", _set_column("length", lambda n: pa.array([5] * n)),
     ("has 261 frames", "says 5")),
    ("length negative", _set_column("length", lambda n: pa.array([-1] * n)),
     ("length of episode 0 is -1",)),
    ("length huge", _set_column("length", lambda n: pa.array([2**62] * n)),
     ("length of episode 0 is",)),
    ("chunk negative", _set_column("data/chunk_index", lambda n: pa.array([-1] * n)),
     ("data/chunk_index of episode 0 is -1",)),
    ("file index huge", _set_column("data/file_index", lambda n: pa.array([10**15] * n)),
     ("data/file_index of episode 0 is 1000000000000000",)),
    ("file index of another file", _set_column("data/file_index", lambda n: pa.array([7] * n)),
     ("file-007.parquet", "is missing")),
    ("no row for the episode", _set_column("episode_index", lambda n: pa.array([5] * n)),
     ("episode 0 is not in meta/episodes",)),
]


@pytest.mark.parametrize(("edit", "named"), [c[1:] for c in EPISODE_CASES],
                         ids=[c[0] for c in EPISODE_CASES])
def test_episode_rows_of_the_wrong_kind_are_named(ds: Path, edit: Callable[[Any], Any],
                                                  named: tuple[str, ...]) -> None:
    _edit_table(ds / EPISODES, edit)
    _refused(lambda: read_episode(ds, 0), FileFormatError, *named)


def test_an_episode_listed_in_two_episodes_files_is_refused(ds: Path) -> None:
    (ds / "meta/episodes/chunk-001").mkdir()
    shutil.copy(ds / EPISODES, ds / "meta/episodes/chunk-001/file-000.parquet")
    _refused(lambda: read_episode(ds, 0), FileFormatError, "chunk-001",
             "more than once")


def _pose_lists(width: int) -> Callable[[int], Any]:
    return lambda n: pa.array([[0.1] * width] * n, type=pa.list_(pa.float64(), width))


def _one_bad_row(value: Any, k: int = 3) -> Callable[[Any], Any]:
    def edit(t: Any) -> Any:
        rows = t["observation.ee_pose"].to_pylist()
        rows[k] = value
        return t.set_column(t.column_names.index("observation.ee_pose"),
                            "observation.ee_pose", pa.array(rows))
    return edit


def _one_bad_value(value: float, k: int = 3, j: int = 8) -> Callable[[Any], Any]:
    def edit(t: Any) -> Any:
        rows = t["observation.ee_pose"].to_pylist()
        rows[k][j] = value
        return t.set_column(t.column_names.index("observation.ee_pose"),
                            "observation.ee_pose", pa.array(rows))
    return edit


DATA_CASES: list[tuple[str, Callable[[Any], Any], type[ToolUseError], tuple[str, ...]]] = [
    ("no frame_index", lambda t: t.drop_columns(["frame_index"]), FileFormatError,
     ("no column 'frame_index'",)),
    ("no episode_index", lambda t: t.drop_columns(["episode_index"]), FileFormatError,
     ("no column 'episode_index'",)),
    ("frame_index strings", _set_column("frame_index", lambda n: pa.array(["0"] * n)),
     FileFormatError, ("column 'frame_index' must hold integers",)),
    ("frame_index floats", _set_column("frame_index", lambda n: pa.array(np.arange(n) * 1.0)),
     FileFormatError, ("column 'frame_index' must hold integers",)),
    ("frame_index null", _set_column("frame_index", lambda n: pa.array(
        [None, *range(1, n)], type=pa.int64())), FileFormatError,
     ("column 'frame_index' is null at row 0",)),
    ("frame_index repeated", _set_column("frame_index", lambda n: pa.array([0] * n)),
     FileFormatError, ("frame_index 0 appears more than once",)),
    ("frame_index negative", _set_column("frame_index", lambda n: pa.array(
        np.arange(n) - 5)), FileFormatError, ("frame_index is -5",)),
    ("episode_index strings", _set_column("episode_index", lambda n: pa.array(["0"] * n)),
     FileFormatError, ("column 'episode_index' must hold integers",)),
    ("ee_pose too narrow", _set_column("observation.ee_pose", _pose_lists(13)),
     FileFormatError, ("'observation.ee_pose' has rows of 13 values", "shape [14]")),
    ("ee_pose too wide", _set_column("observation.ee_pose", _pose_lists(15)),
     FileFormatError, ("'observation.ee_pose' has rows of 15 values",)),
    ("ee_pose a number", _set_column("observation.ee_pose", lambda n: pa.array([0.5] * n)),
     FileFormatError, ("'observation.ee_pose' has rows of 1 values",)),
    ("ee_pose strings", _set_column("observation.ee_pose", lambda n: pa.array(
        [["0.1"] * 14] * n)), FileFormatError, ("holds lists of string",)),
    ("ee_pose a string", _set_column("observation.ee_pose", lambda n: pa.array(["x"] * n)),
     FileFormatError, ("'observation.ee_pose' holds string",)),
    ("ee_pose nested", _set_column("observation.ee_pose", lambda n: pa.array(
        [[[0.1, 0.2]] * 7] * n)), FileFormatError, ("holds lists of list",)),
    ("ee_pose ragged", _one_bad_row([0.1] * 12), FileFormatError,
     ("rows of different lengths", "12 at row 3")),
    ("ee_pose a null row", _one_bad_row(None), FileFormatError,
     ("'observation.ee_pose' is null at row 3",)),
    ("ee_pose a null value", _one_bad_value(None), FileFormatError,  # type: ignore[arg-type]
     ("'observation.ee_pose' has a null value in row 3",)),
    ("ee_pose NaN", _one_bad_value(math.nan), FileFormatError,
     ("column 'right_y' is nan at frame 3",)),
    ("ee_pose inf", _one_bad_value(math.inf), FileFormatError,
     ("column 'right_y' is inf at frame 3",)),
    ("ee_pose huge", _one_bad_value(1e300), FileFormatError,
     ("column 'right_y' is 1e+300 at frame 3",)),
    ("ee_pose structs", _set_column("observation.ee_pose", lambda n: pa.array(
        [{"x": 1.0}] * n)), FileFormatError, ("holds struct",)),
    ("ee_pose dropped", lambda t: t.drop_columns(["observation.ee_pose"]), FileFormatError,
     ("has no column 'observation.ee_pose', which meta/info.json declares",)),
    ("activation NaN", _set_column("observation.activation", lambda n: pa.array(
        [[math.nan, 1.0]] * n, type=pa.list_(pa.float64(), 2))), FileFormatError,
     ("column '0' is nan at frame 0",)),
    ("gripper strings", _set_column("observation.state", lambda n: pa.array(
        [["a"] * 16] * n)), FileFormatError, ("'observation.state' holds lists of string",)),
    ("one frame", lambda t: t.slice(0, 1), FileFormatError, ("has 1 frames",)),
]


@pytest.mark.parametrize(("edit", "kind", "named"), [c[1:] for c in DATA_CASES],
                         ids=[c[0] for c in DATA_CASES])
def test_data_columns_of_the_wrong_kind_are_named(
    ds: Path, edit: Callable[[Any], Any], kind: type[ToolUseError], named: tuple[str, ...]
) -> None:
    _edit_table(ds / DATA, edit)
    _refused(lambda: read_episode(ds, 0), kind, *named)


def test_a_declared_width_that_the_names_do_not_cover(ds: Path) -> None:
    def edit(doc: Any) -> None:
        doc["features"]["observation.ee_pose"]["shape"] = [7]
    _edit_json(ds / INFO, edit)
    _edit_table(ds / DATA, _set_column("observation.ee_pose", lambda n: pa.array(
        [[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]] * n, type=pa.list_(pa.float64(), 7))))
    _refused(lambda: read_episode(ds, 0), FileFormatError, "names 'right_x' as column 7",
             "rows have 7 values")


def test_one_frame_and_integer_and_boolean_columns(ds: Path) -> None:
    """Integers and booleans are numbers; an episode of one frame is too short."""
    _edit_table(ds / DATA, _set_column("observation.activation", lambda n: pa.array(
        [[True, False]] * n, type=pa.list_(pa.bool_(), 2))))
    demo = read_episode(ds, 0)
    assert demo.arms["left"].activation.all() and not demo.arms["right"].activation.any()


# ---------------------------------------------------------------------- meta/tooluse.json
def _meta_set(*path_value: Any) -> Callable[[Any], Any]:
    *path, value = path_value

    def edit(doc: Any) -> None:
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return edit


META_CASES: list[tuple[str, Callable[[Any], Any], tuple[str, ...]]] = [
    ("a list", lambda d: [d], ("tooluse.json must be an object",)),
    ("a string", lambda d: "lerobot-dataset", ("tooluse.json must be an object",)),
    ("schema_version text", _meta_set("schema_version", "1"), ("schema_version '1'",)),
    ("schema_version true", _meta_set("schema_version", True), ("schema_version True",)),
    ("schema_version 2", _meta_set("schema_version", 2), ("schema_version 2",)),
    ("kind", _meta_set("kind", "model"), ("'model' record",)),
    ("state unknown", _meta_set("state", "velocity"), ("state must be one of", "'velocity'")),
    ("state missing", lambda d: d.pop("state") and None, ("state is missing",)),
    ("episodes a string", _meta_set("episodes", "all"), ("episodes must be a list", "'all'")),
    ("episodes an object", _meta_set("episodes", {"0": {}}), ("episodes must be a list",)),
    ("episodes empty", _meta_set("episodes", []), ("lists 0 episodes",)),
    ("an entry a string", _meta_set("episodes", 0, "tacker"),
     ("episodes[0] must be an object",)),
    ("tool a number", _meta_set("episodes", 0, "tool", 5), ("episodes[0].tool must be a str",)),
    ("tool not a name", _meta_set("episodes", 0, "tool", "Big Tool"),
     ("episodes[0].tool must be a tool name", "'Big Tool'")),
    ("tool missing", lambda d: d["episodes"][0].pop("tool") and None,
     ("episodes[0].tool is missing",)),
    ("tool_arm", _meta_set("episodes", 0, "tool_arm", "middle"),
     ("episodes[0].tool_arm must be one of", "'middle'")),
    ("source", _meta_set("episodes", 0, "source", ["x"]), ("episodes[0].source",)),
    ("metadata a list", _meta_set("episodes", 0, "metadata", [1]),
     ("episodes[0].metadata must be an object",)),
    ("metadata NaN", _meta_set("episodes", 0, "metadata", {"release_clearance": math.nan}),
     ("episodes[0].metadata.release_clearance must be a finite number",)),
]


@pytest.mark.parametrize(("edit", "named"), [c[1:] for c in META_CASES],
                         ids=[c[0] for c in META_CASES])
def test_tooluse_json_defects_are_named(ds: Path, edit: Callable[[Any], Any],
                                        named: tuple[str, ...]) -> None:
    _edit_json(ds / META, edit)
    text = _refused(lambda: read_episode(ds, 0), ToolUseError, *named)
    assert str(ds / META) in text, text


# ---------------------------------------------------------------------- mapping values
@pytest.fixture
def foreign(ds: Path) -> Path:
    (ds / META).unlink()
    return ds


def _mapping() -> dict[str, Any]:
    return tomllib.loads(MAPPING)


def _at(*path_value: Any) -> Callable[[dict[str, Any]], None]:
    *path, value = path_value

    def edit(d: dict[str, Any]) -> None:
        node = d
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = value
    return edit


MAPPING_CASES: list[tuple[str, Callable[[dict[str, Any]], None], tuple[str, ...]]] = [
    ("tool a number", _at("tool", 5), ("mapping.tool must be a tool name", "got 5")),
    ("tool_arm a list", _at("tool_arm", ["right"]), ("mapping.tool_arm", "['right']")),
    ("tool_arm true", _at("tool_arm", True), ("mapping.tool_arm", "True")),
    ("quaternion zyxw", _at("quaternion", "zyxw"), ("mapping.quaternion", "'zyxw'")),
    ("quaternion a list", _at("quaternion", ["x"]), ("mapping.quaternion", "['x']")),
    ("pose_from a number", _at("pose_from", 1), ("mapping.pose_from", "got 1")),
    ("columns of booleans", _at("right", "gripper", {"feature": "observation.state",
                                                      "columns": [True]}),
     ("mapping.right.gripper.columns[0] must be a column name", "True")),
    ("columns of floats", _at("right", "gripper", {"feature": "observation.state",
                                                    "columns": [15.0]}),
     ("mapping.right.gripper.columns[0]", "15.0")),
    ("columns negative", _at("right", "gripper", {"feature": "observation.state",
                                                   "columns": [-1]}),
     ("mapping.right.gripper.columns[0]", "-1")),
    ("columns a table", _at("right", "gripper", {"feature": "observation.state",
                                                  "columns": {"a": 1}}),
     ("mapping.right.gripper.columns must be a list",)),
    ("columns empty name", _at("right", "gripper", {"feature": "observation.state",
                                                     "columns": [""]}),
     ("mapping.right.gripper.columns[0]",)),
    ("feature a number", _at("left", "gripper", {"feature": 3}),
     ("mapping.left.gripper.feature must be a feature name", "3")),
    ("signal a string", _at("left", "gripper", "observation.state"),
     ("mapping.left.gripper must be a table",)),
    ("arm a list", _at("left", ["pose"]), ("mapping needs a [left] table", "['pose']")),
    ("scale inf", _at("gripper", "scale", math.inf), ("mapping.gripper.scale", "inf")),
    ("scale NaN", _at("gripper", "scale", math.nan), ("mapping.gripper.scale", "nan")),
    ("scale text", _at("gripper", "scale", "0.01"), ("mapping.gripper.scale", "'0.01'")),
    ("scale true", _at("gripper", "scale", True), ("mapping.gripper.scale", "True")),
    ("scale zero", _at("gripper", "scale", 0.0), ("mapping.gripper.scale must not be 0",)),
    ("offset NaN", _at("gripper", "offset", math.nan), ("mapping.gripper.offset", "nan")),
    ("gripper a number", _at("gripper", 0.01), ("mapping.gripper must be a table", "0.01")),
    ("moving_speed 0", _at("activation", "moving_speed", 0.0),
     ("mapping.activation.moving_speed must be a number in (0, 100] m/s", "0.0")),
    ("moving_speed negative", _at("activation", "moving_speed", -1),
     ("mapping.activation.moving_speed",)),
    ("moving_speed inf", _at("activation", "moving_speed", math.inf),
     ("mapping.activation.moving_speed", "inf")),
    ("moving_speed text", _at("activation", "moving_speed", "fast"),
     ("mapping.activation.moving_speed", "'fast'")),
    ("activation a string", _at("activation", "moving"),
     ("mapping.activation must be a table", "'moving'")),
    ("rule a number", _at("activation", "rule", 1), ("mapping.activation.rule", "got 1")),
    ("fixed pose too short", _at("action_point", {"pose": [0.7, 0, 0, 0, 0, 1]}),
     ("mapping.action_point.pose must be a list of 7 numbers",)),
    ("fixed pose of strings", _at("action_point", {"pose": ["0.7", 0, 0, 0, 0, 0, 1]}),
     ("mapping.action_point.pose[0] must be a number", "'0.7'")),
    ("fixed pose of booleans", _at("action_point", {"pose": [True, 0, 0, 0, 0, 0, 1]}),
     ("mapping.action_point.pose[0] must be a number", "True")),
    ("fixed pose NaN", _at("action_point", {"pose": [0.7, 0, math.nan, 0, 0, 0, 1]}),
     ("mapping.action_point.pose[2]", "nan")),
    ("fixed pose zero quaternion", _at("action_point", {"pose": [0.7, 0, 0, 0, 0, 0, 0]}),
     ("mapping.action_point.pose has the quaternion", "cannot be made a unit quaternion")),
    ("fixed pose a string", _at("action_point", {"pose": "0.7 0 0 0 0 0 1"}),
     ("mapping.action_point.pose must be a list of 7 numbers",)),
    ("action point a number", _at("action_point", 7), ("mapping.action_point must be a table",)),
    ("metadata a list", _at("metadata", [1]), ("mapping.metadata must be a table",)),
    ("metadata a date", _at("metadata", "when", datetime.date(2026, 1, 1)),
     ("mapping.metadata.when must be a string, number, boolean, list or table", "date")),
    ("metadata NaN", _at("metadata", "release_clearance", math.nan),
     ("mapping.metadata.release_clearance must be a finite number",)),
    # unknown keys, at every level, with their full path
    ("unknown top key", _at("tool_arms", "right"), ("mapping.tool_arms: unknown key",)),
    ("unknown arm key", _at("left", "gripperr", {"feature": "observation.state"}),
     ("mapping.left.gripperr: unknown key", "known in mapping.left: pose, joints")),
    ("unknown signal key", _at("right", "gripper", "colums", [15]),
     ("mapping.right.gripper.colums: unknown key",)),
    ("unknown gripper key", _at("gripper", "scal", 0.01), ("mapping.gripper.scal: unknown key",)),
    ("unknown activation key", _at("activation", "speed", 0.01),
     ("mapping.activation.speed: unknown key",)),
    ("unknown action point key", _at("action_point", "colums", [0, 1, 2, 3, 4, 5, 6]),
     ("mapping.action_point.colums: unknown key",)),
    ("pose and feature", _at("action_point", "pose", [0.7, 0, 0, 0, 0, 0, 1]),
     ("mapping.action_point.feature: unknown key", "known in mapping.action_point: pose")),
]


@pytest.mark.parametrize(("edit", "named"), [c[1:] for c in MAPPING_CASES],
                         ids=[c[0] for c in MAPPING_CASES])
def test_mapping_values_of_the_wrong_type_are_named(edit: Callable[[dict[str, Any]], None],
                                                    named: tuple[str, ...]) -> None:
    data = _mapping()
    edit(data)
    _refused(lambda: DatasetMapping.from_dict(data), ValidationError, *named)


def test_mapping_file_errors_name_the_file_and_key(foreign: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    mfile = tmp_path / "map.toml"
    mfile.write_text(MAPPING.replace("[right]", "[right]\ngripper_cmd = 1"))
    _refused(lambda: DatasetMapping.from_file(mfile), ValidationError,
             f"{mfile}.right.gripper_cmd: unknown key")
    line = _cli_refuses(foreign, tmp_path, capsys, "--mapping", str(mfile))
    assert "gripper_cmd" in line


def test_a_fixed_action_point_is_normalised_and_used(foreign: Path) -> None:
    data = _mapping()
    data["action_point"] = {"pose": [0.7, -0.1, -0.15, 0, 0, 0, 2]}
    demo = read_episode(foreign, 0, DatasetMapping.from_dict(data))
    np.testing.assert_allclose(demo.action_point_quaternions[0], [0, 0, 0, 1])


def test_a_hand_built_mapping_is_checked_too() -> None:
    good = DatasetMapping.from_dict(_mapping())
    import dataclasses

    for change, named in [({"tool": 5}, "DatasetMapping.tool"),
                          ({"quaternion": "zyxw"}, "DatasetMapping.quaternion"),
                          ({"gripper_scale": math.nan}, "DatasetMapping.gripper_scale"),
                          ({"moving_speed": -1.0}, "DatasetMapping.moving_speed"),
                          ({"arms": {"left": good.arms["left"]}}, "DatasetMapping.arms"),
                          ({"action_point": None}, "exactly one of action_point"),
                          ({"metadata": {"t": datetime.time(1)}}, "DatasetMapping.metadata.t")]:
        _refused(lambda c=change: dataclasses.replace(good, **c), ValidationError, named)


def test_columns_built_by_hand_are_checked_and_numpy_positions_kept(foreign: Path) -> None:
    from tooluse.io.lerobot import Columns

    assert Columns("observation.state", [np.int64(15)]).columns == (15,)
    assert type(Columns("observation.state", (np.int64(15),)).columns[0]) is int
    for bad in [("", (0,)), (5, (0,)), ("observation.state", ()),
                ("observation.state", (True,)), ("observation.state", (-1,)),
                ("observation.state", "left_x")]:
        _refused(lambda b=bad: Columns(*b), ValidationError, "Columns.")
    _refused(lambda: Columns.parse("m.x", {"feature": "a"}, "7"), ValidationError, "width")


def test_a_non_unit_action_point_feature_is_refused(foreign: Path) -> None:
    def edit(t: Any) -> Any:
        rows = t["observation.action_point"].to_pylist()
        rows[4] = [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        return t.set_column(t.column_names.index("observation.action_point"),
                            "observation.action_point", pa.array(rows))
    _edit_table(foreign / DATA, edit)
    _refused(lambda: read_episode(foreign, 0, DatasetMapping.from_dict(_mapping())),
             ToolUseError, "action point quaternion at frame 4 has norm 0")


# ---------------------------------------------------------------------- arguments
@pytest.mark.parametrize("root", [5, None, 1.5, ["ds"], b"\0x"])
def test_a_root_that_is_not_a_path(root: Any) -> None:
    for fn in (lambda: read_episode(root, 0), lambda: dataset_info(root),
               lambda: dataset_summary(root)):
        with pytest.raises((ValidationError, FileFormatError)) as exc:
            fn()
        _one_line(exc.value)


@pytest.mark.parametrize("episode", ["0", 0.0, True, None, -1, 10**100, [0], 1])
def test_an_episode_that_is_not_an_index_of_the_dataset(ds: Path, episode: Any) -> None:
    text = _refused(lambda: read_episode(ds, episode), ValidationError, "episode")
    assert len(text) < 400


def test_a_numpy_integer_episode_is_an_index(ds: Path) -> None:
    assert read_episode(ds, np.int64(0)).n_samples > 2


@pytest.mark.parametrize("mapping", ["map.toml", {}, 5, Path("map.toml")])
def test_a_mapping_that_is_not_a_dataset_mapping(ds: Path, mapping: Any) -> None:
    _refused(lambda: read_episode(ds, 0, mapping), ValidationError, "mapping must be a")


@pytest.mark.parametrize("data", [5, None, "tool = 'drill'", [("tool", "drill")]])
def test_mapping_data_that_is_not_a_table(data: Any) -> None:
    _refused(lambda: DatasetMapping.from_dict(data), ValidationError, "mapping must be a table")
    _refused(lambda: DatasetMapping.from_dict(_mapping(), where=5),  # type: ignore[arg-type]
             ValidationError, "where must be a string")


@pytest.mark.parametrize("path", [5, None, 2.0, ["map.toml"]])
def test_a_mapping_file_that_is_not_a_path(path: Any) -> None:
    _refused(lambda: DatasetMapping.from_file(path), ValidationError, "mapping file must be a")


# ---------------------------------------------------------------------- the command
CLI_CASES: list[tuple[str, Callable[[Path], None]]] = [
    ("info.json a list", lambda d: _edit_json(d / INFO, lambda doc: [doc])),
    ("fps abc", lambda d: _edit_json(d / INFO, _info_set("fps", "abc"))),
    ("data_path /etc/passwd", lambda d: _edit_json(d / INFO, _info_set("data_path",
                                                                      "/etc/passwd"))),
    ("data_path unknown field", lambda d: _edit_json(d / INFO, _info_set(
        "data_path", "{episode_index}"))),
    ("features a list", lambda d: _edit_json(d / INFO, _info_set("features", [1]))),
    ("episodes truncated", lambda d: _truncate(d / EPISODES)),
    ("data bit-flipped", lambda d: _flip(d / DATA)),
    ("data not Parquet", lambda d: (d / DATA).write_text("x")),
    ("no frame_index", lambda d: _edit_table(d / DATA, lambda t: t.drop_columns(
        ["frame_index"]))),
    ("ee_pose narrow", lambda d: _edit_table(d / DATA, _set_column(
        "observation.ee_pose", _pose_lists(13)))),
    ("ee_pose NaN", lambda d: _edit_table(d / DATA, _one_bad_value(math.nan))),
    ("tooluse.json state", lambda d: _edit_json(d / META, _meta_set("state", 3))),
    ("tooluse.json episodes", lambda d: _edit_json(d / META, _meta_set("episodes", "x"))),
]


@pytest.mark.parametrize("damage", [c[1] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_import_dataset_exits_2_with_one_line(ds: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str],
                                              damage: Callable[[Path], None]) -> None:
    damage(ds)
    _cli_refuses(ds, tmp_path, capsys)


@pytest.mark.parametrize("episode", ["-1", "5", "9" * 30])
def test_import_dataset_episode_out_of_range(ds: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str],
                                             episode: str) -> None:
    line = _cli_refuses(ds, tmp_path, capsys, "--episode", episode)
    assert "episode" in line


def test_the_untouched_dataset_still_reads(ds: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(["import-dataset", str(ds), "-o", str(tmp_path / "back.parquet")], capsys)
    assert code == 0, err
    s = dataset_summary(ds)
    assert s["fps"] == 20 and s["episodes"] == 1 and "observation.ee_pose" in s["features"]
