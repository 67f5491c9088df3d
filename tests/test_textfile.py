"""The shared reader of users' text files (tooluse._textfile): every way a JSON or TOML file
can be bad is one FileFormatError naming the file; paths of the wrong type are refused."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tooluse import _textfile as tf
from tooluse.errors import FileFormatError, ValidationError


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content, encoding="utf-8")
    return p


def _one_line(exc: pytest.ExceptionInfo[BaseException]) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


def test_good_files_parse(tmp_path: Path) -> None:
    j = _write(tmp_path, "a.json", '{"a": [1, 2.5, {"b": "[[[[ {{ "}], "c": "\\" ["}')
    assert tf.read_json(j) == {"a": [1, 2.5, {"b": "[[[[ {{ "}], "c": '" ['}
    t = _write(tmp_path, "a.toml", 'a = "[[[["\nb = """\n[[[[ \\"""\n"""\nc = \'[[\'\n'
               "d = '''[[[['''\n# [[[[[[[[\n[[t]]\nx = [[1, 2], [3]]\n")
    assert tf.read_toml(t) == {"a": "[[[[", "b": '[[[[ """\n', "c": "[[", "d": "[[[[",
                               "t": [{"x": [[1, 2], [3]]}]}
    # nesting up to the limit is fine
    deep = _write(tmp_path, "deep.json", "[" * tf.MAX_NESTING + "]" * tf.MAX_NESTING)
    tf.read_json(deep)


@pytest.mark.parametrize("name, content, pattern", [
    ("deep.json", "[" * 100_000 + "]" * 100_000, r"nests its arrays and objects 100000 levels"),
    ("deep.json", "[" * 101 + "]" * 101, r"101 levels deep; a tooluse file nests at most 100"),
    ("deep.toml", "a = " + "[" * 600 + "]" * 600, r"nests its arrays and tables 600 levels"),
    ("deep.toml", "a = " + "{b = " * 600 + "1" + "}" * 600, r"nests its arrays and tables"),
    ("dotted.toml", "a" + ".a" * 500 + " = 1", r"nests its arrays and tables more than 100"),
    ("int.json", '{"a": 1' + "0" * 5000 + "}", r"integer of more than 4300 digits at line 1, "
     r"column 7"),
    ("int.toml", "x = 1\na = 1" + "0" * 5000, r"integer of more than 4300 digits at line 2, "
     r"column 5"),
    ("nan.json", '{"a": [1, NaN]}', r"NaN at line 1, column 11 is not a JSON number"),
    ("inf.json", '{"a": -Infinity}', r"-Infinity at line 1, column 7"),
    ("syntax.json", '{"a": 1,\n "b": }', r"not valid JSON: Expecting value at line 2, column 7"),
    ("syntax.toml", "a = [unclosed", r"not valid TOML: .*line 1, column"),
    ("bytes.json", b'{"a": "\xff"}', r"not UTF-8 text: byte 0xff at offset 7 \(line 1\)"),
    ("bytes.toml", b'a = 1\nb = "\xc3\x28"', r"byte 0xc3 at offset 11 \(line 2\)"),
])
def test_bad_files_are_one_file_format_error(tmp_path: Path, name: str, content: str | bytes,
                                             pattern: str) -> None:
    p = _write(tmp_path, name, content)
    read = tf.read_json if name.endswith(".json") else tf.read_toml
    with pytest.raises(FileFormatError, match=pattern) as exc:
        read(p, "spec")
    assert f"spec {str(p)!r}" in _one_line(exc)


def test_nan_may_be_allowed(tmp_path: Path) -> None:
    p = _write(tmp_path, "nan.json", '{"a": NaN}')
    doc = tf.read_json(p, allow_nan=True)
    assert doc["a"] != doc["a"]


def test_size_is_capped_before_reading(tmp_path: Path) -> None:
    p = _write(tmp_path, "big.json", "[" + "0," * 100 + "0]")
    with pytest.raises(FileFormatError, match="larger than 64 bytes"):
        tf.read_json(p, limit=64)
    if os.path.exists("/dev/zero"):  # a file that never ends is refused, not read
        with pytest.raises(FileFormatError, match="is not a regular file"):
            tf.read_text("/dev/zero")


def test_a_pipe_is_refused_not_read(tmp_path: Path) -> None:
    fifo = tmp_path / "spec.toml"
    os.mkfifo(fifo)  # reading it would block for ever
    with pytest.raises(FileFormatError, match="is not a regular file"):
        tf.read_toml(fifo)


@pytest.mark.parametrize("bad", [1, None, 2.5, b"a.json", ["a.json"], {"a": 1}, object()])
def test_paths_of_the_wrong_type_are_validation_errors(bad: object) -> None:
    with pytest.raises(ValidationError, match=r"must be a path \(str or os.PathLike\)"):
        tf.read_json(bad)
    with pytest.raises(ValidationError, match=r"must be a path"):
        tf.read_toml(bad)


def test_missing_folder_and_odd_paths(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match="does not exist"):
        tf.read_json(tmp_path / "missing.json")
    with pytest.raises(FileFormatError, match="is a folder"):
        tf.read_json(tmp_path)
    with pytest.raises(FileFormatError, match="NUL byte"):
        tf.read_json("a\0b.json")
    with pytest.raises(FileFormatError, match=r"cannot be read \(File name too long\)"):
        tf.read_json(tmp_path / ("x" * 300 + ".json"))


def test_nesting_depth_ignores_strings_and_comments() -> None:
    assert tf.nesting_depth('["[[[[", "\\"[[[", [[]]]') == 3
    assert tf.nesting_depth("a = '[[[' # [[[[[[\nb = [[1]]\n", tf._TOML_SKIP) == 2
    # unterminated strings are linear, never catastrophic
    assert tf.nesting_depth('"' + "\\x" * 200_000) == 0


# -------------------------------------------------------------------------- the readers on it
_BAD_JSON: list[tuple[str | bytes, str]] = [
    ("[" * 100_000 + "]" * 100_000, "nests its arrays and objects 100000 levels"),
    ('{"kind": "model", "schema_version": 1' + "0" * 5000 + "}", "more than 4300 digits"),
    (b'{"kind": "\xff"}', "byte 0xff at offset 10"),
]


@pytest.mark.parametrize("content, pattern", _BAD_JSON)
def test_view_inputs(tmp_path: Path, content: str | bytes, pattern: str) -> None:
    from tooluse.viz.sources import detect_kind

    p = _write(tmp_path, "model.json", content)
    with pytest.raises(FileFormatError, match=pattern):
        detect_kind(p)
    with pytest.raises(ValidationError, match="must be a path"):
        detect_kind(3)  # type: ignore[arg-type]


@pytest.mark.parametrize("content, pattern", _BAD_JSON)
def test_lerobot_info_json(tmp_path: Path, content: str | bytes, pattern: str) -> None:
    from tooluse.io.lerobot import dataset_info

    (tmp_path / "meta").mkdir()
    _write(tmp_path / "meta", "info.json", content)
    with pytest.raises(FileFormatError, match=pattern):
        dataset_info(tmp_path)


@pytest.mark.parametrize("content, pattern", [
    ("tool = " + "[" * 1000 + "]" * 1000, "nests its arrays and tables 1000 levels"),
    ("tool = 1" + "0" * 5000, "integer of more than 4300 digits at line 1, column 8"),
    (b'tool = "\xff"', "byte 0xff at offset 8"),
    ("tool = [", "not valid TOML"),
])
def test_lerobot_mapping_files(tmp_path: Path, content: str | bytes, pattern: str) -> None:
    from tooluse.io.lerobot import DatasetMapping

    p = _write(tmp_path, "map.toml", content)
    with pytest.raises(FileFormatError, match=pattern) as exc:
        DatasetMapping.from_file(p)
    assert str(p) in _one_line(exc)
    with pytest.raises(FileFormatError, match="does not exist"):
        DatasetMapping.from_file(tmp_path / "missing.toml")
    for bad in (None, 1, b"map.toml"):
        with pytest.raises(ValidationError, match="must be a path"):
            DatasetMapping.from_file(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("content, pattern", [
    *_BAD_JSON, ("[1, 2]", "must hold a JSON object, got list")])
def test_experiment_manifest(tmp_path: Path, content: str | bytes, pattern: str) -> None:
    from tooluse.experiment.runner import _check_manifest

    _write(tmp_path, "manifest.json", content)
    with pytest.raises(FileFormatError, match=pattern):
        _check_manifest(tmp_path, [], lambda spec, setup: None)  # type: ignore[arg-type]
