"""Reading a text file a user hands over (a tool spec, a mapping, metadata), safely.

Every reader of a user's JSON or TOML file goes through here, so that each way such a file
can be bad ends in one :class:`~tooluse.errors.FileFormatError` that names the file and,
where the parser knows it, the line and column -- never a ``RecursionError``,
``UnicodeDecodeError``, ``MemoryError`` or the ``ValueError`` of an integer too long to
convert:

* only a regular file is read (a pipe or a device could block or never end), and at most
  :data:`MAX_TEXT_BYTES` bytes of it, *before* anything is decoded (a larger file is refused);
* the bytes must be UTF-8; the error gives the offset (and line) of the first bad byte;
* containers may nest at most :data:`MAX_NESTING` deep: a cheap scan of the text (strings
  and comments left out) refuses deeper files before the parser recurses, and the parsed
  document is checked again (TOML's dotted keys nest without brackets);
* JSON must be standard JSON: ``NaN`` and ``Infinity`` are refused unless asked for;
* an integer of more digits than Python converts (``sys.get_int_max_str_digits()``, 4300)
  is refused with its line and column.

A path must be a ``str`` or an ``os.PathLike``; anything else is a
:class:`~tooluse.errors.ValidationError`.
"""

from __future__ import annotations

import json
import os
import re
import stat
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tooluse._paths import input_path
from tooluse.errors import FileFormatError, ValidationError

#: Largest text file read (bytes): 16 MiB, far above any spec, mapping or metadata file.
MAX_TEXT_BYTES = 16 * 1024 * 1024
#: Deepest nesting of arrays/objects/tables accepted in a JSON or TOML file (a tool spec
#: nests 3 deep, a LeRobot ``info.json`` 4).
MAX_NESTING = 100

# the scan for the nesting depth leaves out strings and comments (possessive quantifiers:
# linear time on any input)
_JSON_SKIP = re.compile(r'"(?:[^"\\]++|\\.)*+"', re.S)
_TOML_SKIP = re.compile(
    r'"""(?:[^"\\]++|\\.|"(?!""))*+"""'
    r"|'''(?:[^']++|'(?!''))*+'''"
    r'|"(?:[^"\\\n]++|\\.)*+"'
    r"|'[^'\n]*+'"
    r"|#[^\n]*+",
    re.S,
)
_INT_DIGITS = sys.get_int_max_str_digits() or 10**9
_DIGITS = re.compile(r"\d{" + str(_INT_DIGITS + 1) + ",}")


def check_path(path: object, what: str = "file") -> Path:
    """``path`` (a str or os.PathLike of str) as a Path, else a ValidationError naming
    ``what`` (bytes are refused too: a path is text)."""
    if isinstance(path, bytes | bytearray) or (
        isinstance(path, os.PathLike) and not isinstance(path, Path)
        and isinstance(_fspath(path), bytes)
    ):
        raise ValidationError(f"{what} must be a path (str or os.PathLike), got "
                              f"{type(path).__name__}")
    return input_path(path, what)


def _fspath(path: os.PathLike[Any]) -> object:
    try:
        return os.fspath(path)
    except TypeError:
        return None


def read_bytes(path: object, what: str = "file", limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the file ``path`` (at most ``limit``; larger is a FileFormatError)."""
    p = check_path(path, what)
    source = f"{what} {str(p)!r}"
    try:
        # a FIFO, a socket or a terminal would block the read: only regular files are read
        if p.exists() and not p.is_dir() and not stat.S_ISREG(p.stat().st_mode):
            raise FileFormatError(f"{source} is not a regular file (a pipe, socket or "
                                  "device); pass a file")
        with p.open("rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError as exc:
        raise FileFormatError(f"{source} does not exist; check the path") from exc
    except IsADirectoryError as exc:
        raise FileFormatError(f"{source} is a folder; pass a file") from exc
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or type(exc).__name__
        raise FileFormatError(f"{source} cannot be read ({reason}); check the path and its "
                              "permissions") from exc
    if len(data) > limit:
        raise FileFormatError(f"{source} is larger than {limit} bytes, more than a "
                              f"{what} holds; is it the right file?")
    return data


def decode(data: bytes, source: str) -> str:
    """``data`` decoded as UTF-8; a bad byte is a FileFormatError giving its offset."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise FileFormatError(
            f"{source} is not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start} "
            f"(line {line}) cannot be decoded; save the file as UTF-8"
        ) from exc


def read_text(path: object, what: str = "file", limit: int = MAX_TEXT_BYTES) -> str:
    """The text of the file ``path`` (UTF-8, at most ``limit`` bytes)."""
    p = check_path(path, what)
    return decode(read_bytes(p, what, limit), f"{what} {str(p)!r}")


def _line_col(text: str, pos: int) -> str:
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return f"line {line}, column {col}"


def nesting_depth(text: str, skip: re.Pattern[str] = _JSON_SKIP) -> int:
    """Deepest bracket nesting of ``text`` outside the strings (and comments) ``skip``
    matches: an upper bound of the parsed document's depth (linear time)."""
    bare = skip.sub("", text)
    only = re.sub(r"[^\[\]{}]+", "", bare)
    if not only:
        return 0
    codes = np.frombuffer(only.encode("ascii"), dtype=np.uint8)
    steps = np.where((codes == ord("[")) | (codes == ord("{")), 1, -1)
    return int(np.max(np.cumsum(steps)))


def _document_depth(doc: Any, limit: int) -> int:
    """Depth of a parsed document (iterative; stops counting beyond ``limit``)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(doc, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict):
            children: Any = node.values()
        elif isinstance(node, list):
            children = node
        else:
            continue
        deepest = max(deepest, depth)
        if deepest > limit:
            return deepest
        stack.extend((c, depth + 1) for c in children)
    return deepest


def _too_deep(source: str, depth: int | None, fmt: str) -> FileFormatError:
    levels = f"{depth} levels" if depth is not None else f"more than {MAX_NESTING} levels"
    return FileFormatError(
        f"{source} nests its {fmt} {levels} deep; a tooluse file nests at most "
        f"{MAX_NESTING}; is it the right file?"
    )


def _huge_integer(text: str, source: str, fmt: str, exc: Exception) -> FileFormatError:
    m = _DIGITS.search(text)
    where = f" at {_line_col(text, m.start())}" if m else ""
    return FileFormatError(
        f"{source} is not valid {fmt}: an integer of more than "
        f"{_INT_DIGITS} digits{where}; write a number of sensible size"
    )


class _NonFinite(ValueError):
    pass


def _refuse_constant(name: str) -> float:
    raise _NonFinite(name)


def parse_json(text: str | bytes, source: str, *, allow_nan: bool = False) -> Any:
    """The JSON document ``text`` (bytes: UTF-8); every failure is a FileFormatError
    naming ``source`` (with line and column for a syntax error)."""
    if isinstance(text, bytes | bytearray):
        text = decode(bytes(text), source)
    depth = nesting_depth(text, _JSON_SKIP)
    if depth > MAX_NESTING:
        raise _too_deep(source, depth, "arrays and objects")
    kw: dict[str, Callable[[str], float]] = {} if allow_nan else {
        "parse_constant": _refuse_constant}
    try:
        doc = json.loads(text, **kw)  # type: ignore[arg-type]
    except json.JSONDecodeError as exc:
        raise FileFormatError(f"{source} is not valid JSON: {exc.msg} at line {exc.lineno}, "
                              f"column {exc.colno}; fix the syntax") from exc
    except _NonFinite as exc:
        m = re.search(re.escape(str(exc)), _JSON_SKIP.sub(lambda s: " " * len(s[0]), text))
        where = f" at {_line_col(text, m.start())}" if m else ""
        raise FileFormatError(f"{source} is not valid JSON: {exc}{where} is not a JSON "
                              "number; write a finite number") from exc
    except RecursionError as exc:
        raise _too_deep(source, None, "arrays and objects") from exc
    except ValueError as exc:  # an integer longer than int() converts
        raise _huge_integer(text, source, "JSON", exc) from exc
    if _document_depth(doc, MAX_NESTING) > MAX_NESTING:  # pragma: no cover - the scan bounds it
        raise _too_deep(source, None, "arrays and objects")
    return doc


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The TOML document ``text``; every failure is a FileFormatError naming ``source``
    (tomllib's messages give the line and column)."""
    depth = nesting_depth(text, _TOML_SKIP)
    if depth > MAX_NESTING + 2:  # a [[table]] header adds 2 while it is read
        raise _too_deep(source, depth, "arrays and tables")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        reason = " ".join(str(exc).split())
        raise FileFormatError(f"{source} is not valid TOML: {reason}; fix the syntax") \
            from exc
    except RecursionError as exc:
        raise _too_deep(source, None, "arrays and tables") from exc
    except ValueError as exc:  # an integer longer than int() converts
        raise _huge_integer(text, source, "TOML", exc) from exc
    if _document_depth(doc, MAX_NESTING) > MAX_NESTING:  # dotted keys nest without brackets
        raise _too_deep(source, None, "arrays and tables")
    return doc


def read_json(path: object, what: str = "JSON file", *, allow_nan: bool = False,
              limit: int = MAX_TEXT_BYTES) -> Any:
    """The JSON document in the file ``path`` (any JSON value; check its type)."""
    p = check_path(path, what)
    source = f"{what} {str(p)!r}"
    return parse_json(decode(read_bytes(p, what, limit), source), source, allow_nan=allow_nan)


def read_toml(path: object, what: str = "TOML file", *, limit: int = MAX_TEXT_BYTES
              ) -> dict[str, Any]:
    """The TOML document in the file ``path`` (a table)."""
    p = check_path(path, what)
    source = f"{what} {str(p)!r}"
    return parse_toml(decode(read_bytes(p, what, limit), source), source)


def exists(path: object, what: str = "file") -> bool:
    """Whether ``path`` (checked to be a path) is an existing file."""
    p = check_path(path, what)
    try:
        return p.is_file()
    except (OSError, ValueError):  # a name too long, ...
        return False


__all__ = [
    "MAX_NESTING",
    "MAX_TEXT_BYTES",
    "check_path",
    "decode",
    "exists",
    "nesting_depth",
    "parse_json",
    "parse_toml",
    "read_bytes",
    "read_json",
    "read_text",
    "read_toml",
]
