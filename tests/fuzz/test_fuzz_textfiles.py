"""Fuzz the shared reader of users' text files (tooluse._textfile) and the readers built on it
(LeRobot mapping files, ``tooluse view`` inputs): any bytes give either the document the
standard parser gives, or one FileFormatError naming the file; any path argument that is not
a str or os.PathLike is a ValidationError."""

from __future__ import annotations

import json
import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

from fuzz_helpers import count, deep_list, fuzz_settings, junk, library_call
from fuzz_json import _dumps
from hypothesis import given
from hypothesis import strategies as st

from tooluse import _textfile as tf
from tooluse.errors import FileFormatError, ValidationError

#: pieces JSON and TOML texts are made of, the awkward ones included
_PIECES = st.sampled_from([
    "[", "]", "{", "}", ",", ":", " = ", "\n", '"', "'", '"""', "'''", "#", "\\", "a", "1",
    "1e999", "NaN", "-Infinity", "nan", "inf", "true", "null", "9" * 5000, "é", "\udc80",
    "[[t]]", "a.b.c", '"[["', "0x1f", "1_000", "\t", " ",
])
texts = st.one_of(
    st.lists(_PIECES, max_size=40).map("".join),
    st.text(max_size=60),
    st.builds(lambda n, o, c: o * n + c * n, st.sampled_from([99, 100, 101, 1000, 100_000]),
              st.sampled_from(["[", "{\"a\": ", "a = [", "x = {b = "]),
              st.sampled_from(["]", "}"])),
    junk.map(_dumps),
    st.sampled_from([deep_list(50), deep_list(150)]).map(json.dumps),
)


def _depth(doc: Any) -> int:
    """The nesting depth (iterative: a deep document does not recurse here)."""
    deepest, stack = 0, [(doc, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, d)
            stack.extend((c, d + 1) for c in (node.values() if isinstance(node, dict) else node))
    return deepest


def _plain_json(text: str) -> tuple[bool, Any]:
    """What ``json.loads`` makes of ``text``, strictly (no NaN tokens): (ok, document)."""
    def no_constants(name: str) -> float:
        raise ValueError(name)

    try:
        return True, json.loads(text, parse_constant=no_constants)
    except (ValueError, RecursionError):
        return False, None


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


@fuzz_settings(200)
@given(text=texts)
def test_json_is_what_json_gives_or_one_error(text: str) -> None:
    count("textfile JSON")
    data = text.encode("utf-8", errors="surrogatepass")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.json"
        path.write_bytes(data)
        doc, err = library_call(lambda: tf.read_json(path, "JSON file"))
    if err is not None:
        assert isinstance(err, FileFormatError) and str(path) in str(err)
    try:
        decoded = data.decode("utf-8")
    except UnicodeDecodeError:
        assert err is not None and "not UTF-8 text" in str(err)
        return
    ok, plain = _plain_json(decoded)
    if err is None:
        assert ok and _same(doc, plain) and _depth(doc) <= tf.MAX_NESTING
    elif ok and _depth(plain) <= tf.MAX_NESTING:
        raise AssertionError(f"refused a good JSON file: {err}")


@fuzz_settings(200)
@given(text=texts)
def test_toml_is_what_tomllib_gives_or_one_error(text: str) -> None:
    count("textfile TOML")
    data = text.encode("utf-8", errors="surrogatepass")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.toml"
        path.write_bytes(data)
        doc, err = library_call(lambda: tf.read_toml(path, "TOML file"))
    if err is not None:
        assert isinstance(err, FileFormatError) and str(path) in str(err)
        try:
            plain = tomllib.loads(data.decode("utf-8"))
        except (ValueError, RecursionError):  # TOMLDecodeError, bad UTF-8, huge integers
            return
        # a [[table]] header counts 2 while the scan reads it
        assert _depth(plain) > tf.MAX_NESTING - 2, f"refused a good TOML file: {err}"
        return
    plain = tomllib.loads(data.decode("utf-8"))
    assert _same(doc, plain) and _depth(doc) <= tf.MAX_NESTING


@fuzz_settings(60)
@given(bad=st.one_of(junk, st.sampled_from([b"f.json", None, 10**5000, deep_list(200)])))
def test_paths_of_any_type(bad: Any) -> None:
    count("textfile paths")
    from tooluse.io.lerobot import DatasetMapping
    from tooluse.viz.sources import detect_kind

    for fn in (tf.read_json, tf.read_toml, tf.read_text, DatasetMapping.from_file, detect_kind):
        _, err = library_call(lambda fn=fn: fn(bad))  # type: ignore[misc]
        assert err is not None
        if not isinstance(bad, str):
            assert isinstance(err, ValidationError), err


@fuzz_settings(100)
@given(text=texts)
def test_mapping_files_and_view_inputs(text: str) -> None:
    count("mapping files, view inputs")
    from tooluse.io.lerobot import DatasetMapping
    from tooluse.viz.sources import detect_kind

    data = text.encode("utf-8", errors="surrogatepass")
    with tempfile.TemporaryDirectory() as tmp:
        mapping = Path(tmp) / "map.toml"
        mapping.write_bytes(data)
        library_call(lambda: DatasetMapping.from_file(mapping))
        shown = Path(tmp) / "model.json"
        shown.write_bytes(data)
        library_call(lambda: detect_kind(shown))
